"""One protocol trial, end to end: :func:`run_trial` (the result) and :func:`execute_trial`
(the result and the artefacts for recording).

The stages, each with the failure category its exception becomes (the trial is then recorded as
failed with the message, and the run goes on; a failure is never a success):

====================  ==========================================================  ==============
stage                 what                                                          category
====================  ==========================================================  ==============
recover               load the recovered scene file; the TRUE scene (trial jitter,  ``recover``
                      yaw, scale on the interaction object) and the METHOD's scene
                      (the true scene + recovery position/scale noise)
parse                 the instruction text -> TaskSpec on the method's scene        ``parse``
                      (offline parser); a task that differs from the scene file's
                      ground truth (action, objects, relation) is a parse failure
support               support-aware refinement of the method's scene                ``recover``
plan                  the object trajectory on the refined scene (PlanningError     ``plan``
                      reason in the message); skipped for methods that plan
synthesis             ``method.synthesize(scene, task, trajectory, seed=...)``;     ``synthesis``
                      also a sequence the replay rejects as malformed; a policy
                      method's ``make_policy`` (and a policy raising in an episode)
sim                   physics replay on the TRUE scene (mass factor, friction); a   ``sim_error``
                      policy method: its episode in the trial's TrialEnv
evaluate              TSR/SCR (metrics.task) and IV/ID/CR/SP (metrics.geometric)    the judge's
                                                                                     category, or
                                                                                     ``internal``
(any)                 exceeding the per-trial timeout                               ``timeout``
(any)                 anything else (a bug of the harness)                          ``internal``
====================  ==========================================================  ==============

How the conditions are applied: the scene file is the recovered scene of the protocol. The true
world moves the interaction object by ``object_position_jitter`` and ``object_yaw_jitter``
(about the vertical through its canonical origin) and multiplies its scale by ``scale_factor``;
the simulator replays on that TRUE scene with ``mass_factor`` and ``friction``. The method sees
the true scene with the recovery error on top: ``recovery_position_noise`` added to the
interaction object's position and its scale multiplied by ``recovery_scale_noise``; support
refinement then removes the vertical part of that error, as it would for a real recovery.
The judge (``evaluate_task``) sees the true scene, with the convex hulls the physics collides
(the object's canonical CoACD hulls, scaled); IV/ID/CR/SP are measured on the kinematic
sequence against the TRUE object (its true scale) at the sequence's planned object poses, with
the same prepared object (SDF grid) as the judge's penetration condition.

Determinism: every stage is deterministic for a spec (the planner's RRT is seeded with the
sampler seed and given a budget the per-trial timeout bounds, not a wall-clock one), so a trial
re-run alone gives the same result as in the run.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import signal
import threading
import time
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from photohoi_bench.core.types import (
    HOISequence, ObjectTrajectory, ReplayResult, Scene, TaskSpec, TrialConditions, TrialResult, TrialSpec,
)

if TYPE_CHECKING:  # annotations only: the CLI imports this module to build its parser
    import trimesh

logger = logging.getLogger(__name__)

__all__ = ["DEFAULT_TRIAL_TIMEOUT_S", "DEFAULT_VERDICT", "METRIC_COLUMNS", "STORED_VERDICT", "VERDICT_RULES", "TrialOutcome", "TrialTimeout", "execute_trial",
           "judge_sequence", "method_scene", "resolve_verdict", "run_trial", "true_scene"]

#: wall-clock limit of one trial (s); beyond it the trial fails with category ``timeout``
DEFAULT_TRIAL_TIMEOUT_S = 600.0
#: the physics backend of the protocol
PROTOCOL_BACKEND = "mujoco"
#: how a trial's verdict is reached: "single", the judged replay (or a policy's episode) alone;
#: "majority3", the per-field majority of it and two more with the interaction object's start
#: moved by protocol.flips.POSE_PERTURBATION_M (1 um) in random directions; "auto" (the default),
#: per method, "majority3" for a kind of method whose verdicts flip more often than
#: flips.FLIP_RATE_GOAL under the judge (closed-loop policies under judge-v2.1 and v2.2: 3.3 %) and
#: "single" for the others (kinematic sequences: 0.6 %, 0.4 %) (:func:`resolve_verdict`)
VERDICT_RULES = ("auto", "single", "majority3")
DEFAULT_VERDICT = "auto"
#: the rule of runs stored before there was a choice (their config has no "verdict")
STORED_VERDICT = "single"
#: the metrics every result carries (NaN when not measured)
METRIC_COLUMNS = ("iv_cm3", "id_mm", "cr_percent", "cr_coupled_percent", "sp_mm", "sim_displacement_cm")
#: the task fields that must match the ground truth for the parse to count as correct
TASK_FIELDS = ("action", "interaction_object", "goal_object", "relation")
MESSAGE_MAX_CHARS = 2000


class TrialTimeout(BaseException):
    """Raised inside a trial when it exceeds its timeout (a BaseException, so that no stage's
    ``except Exception`` mistakes it for that stage's failure)."""


class _StageFailure(Exception):
    def __init__(self, category: str, message: str) -> None:
        super().__init__(message)
        self.category = category
        self.message = message


@dataclass(frozen=True)
class TrialOutcome:
    """A trial's result and, where the stages got that far, its artefacts."""

    spec: TrialSpec
    result: TrialResult
    true_scene: Scene | None = None
    method_scene: Scene | None = None
    task: TaskSpec | None = None
    sequence: HOISequence | None = None
    replay: ReplayResult | None = None
    evaluation: object | None = None  # metrics.task.TaskEvaluation
    #: a policy method's policy (None for a kinematic method) and the planner's trajectory it
    #: was given: what a re-run of the episode on a perturbed scene needs (protocol.flips)
    policy: object | None = None
    trajectory: ObjectTrajectory | None = None


# ---- conditions ------------------------------------------------------------------------------


def _yaw(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _replace_object(scene: Scene, instance_id: str, pose) -> Scene:
    objs = tuple(dataclasses.replace(o, pose=pose) if o.instance_id == instance_id else o for o in scene.objects)
    return dataclasses.replace(scene, objects=objs)


def true_scene(scene: Scene, instance_id: str, conditions: TrialConditions) -> Scene:
    """The TRUE scene: the interaction object moved by the position jitter, turned by the yaw
    jitter (about the vertical through its canonical origin) and scaled by ``scale_factor``."""
    pose = scene.object(instance_id).pose
    new = dataclasses.replace(
        pose,
        rotation_matrix=_yaw(float(conditions.object_yaw_jitter)) @ pose.rotation_matrix,
        translation=pose.translation + np.asarray(conditions.object_position_jitter, dtype=np.float64),
        scale=float(pose.scale * conditions.scale_factor),
    )
    return _replace_object(scene, instance_id, new)


def method_scene(true: Scene, instance_id: str, conditions: TrialConditions) -> Scene:
    """What the method sees: the true scene with the recovery noise on the interaction object."""
    pose = true.object(instance_id).pose
    new = dataclasses.replace(
        pose,
        translation=pose.translation + np.asarray(conditions.recovery_position_noise, dtype=np.float64),
        scale=float(pose.scale * conditions.recovery_scale_noise),
    )
    return _replace_object(true, instance_id, new)


def _sim_conditions(conditions: TrialConditions) -> TrialConditions:
    """The conditions the simulator applies itself (the pose and scale are in the true scene)."""
    return TrialConditions(mass_factor=conditions.mass_factor, friction=conditions.friction,
                           sampler_seed=conditions.sampler_seed)


# ---- timeout ---------------------------------------------------------------------------------


@contextmanager
def _deadline(timeout_s: float | None) -> Iterator[None]:
    """SIGALRM-based timeout (main thread of a process only; elsewhere no timeout, logged)."""
    if not timeout_s or timeout_s <= 0:
        yield
        return
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        logger.debug("trial timeout unavailable off the main thread; running without one")
        yield
        return

    def handler(signum, frame):
        raise TrialTimeout(f"the trial exceeded its {timeout_s:.0f} s timeout")

    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, float(timeout_s))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)


# ---- the trial -------------------------------------------------------------------------------


def _message(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}"
    return text[:MESSAGE_MAX_CHARS]


@contextmanager
def _stage(category: str) -> Iterator[None]:
    try:
        yield
    except _StageFailure:
        raise
    except Exception as exc:  # noqa: BLE001 - every stage failure is recorded, never raised
        logger.debug("stage %s failed: %s", category, traceback.format_exc())
        raise _StageFailure(category, _message(exc)) from exc


def _nan_metrics() -> dict[str, float]:
    return {k: float("nan") for k in METRIC_COLUMNS}


def _events(replay: ReplayResult | None) -> dict[str, float]:
    out: dict[str, float] = {}
    for e in (replay.events if replay is not None else ()):
        out.setdefault(e.kind, float(e.time))
    return out


@functools.lru_cache(maxsize=64)
def _canonical_hulls(object_id: str, params_key: tuple) -> tuple[trimesh.Trimesh, ...]:
    """The CoACD hulls of a library object's canonical mesh with the physics' settings (the
    pieces the simulator collides, before scaling); cached on disk and in memory."""
    from photohoi_bench.geometry.convex import convex_decomposition
    from photohoi_bench.objects import object_geometry
    from photohoi_bench.sim.contract import SimConfig
    from photohoi_bench.sim.scene_model import MIN_HULL_VOLUME

    cfg = SimConfig()
    mesh = object_geometry(object_id, dict(params_key)).mesh
    hulls = convex_decomposition(mesh, threshold=cfg.coacd_threshold, max_convex_hull=cfg.coacd_max_hulls,
                                 resolution=cfg.coacd_resolution, cache_dir=cfg.cache_dir, name=object_id)
    return tuple(h for h in hulls if h.volume > MIN_HULL_VOLUME) or tuple(hulls)


def physics_hulls(scene: Scene):
    """A ``hull_fn(mesh, instance_id)`` for :class:`~photohoi_bench.metrics.task.SceneGeometry`:
    the canonical hulls scaled by the scene object's scale, i.e. exactly the pieces the physics
    collides (``sim.scene_model.body_spec``), without a CoACD run per distinct scale."""

    def hull_fn(mesh, instance_id: str) -> list:
        obj = scene.object(instance_id)
        return _scaled_hulls(obj.object_id, tuple(sorted((obj.params or {}).items())), float(obj.pose.scale))

    return hull_fn


def _scaled_hulls(object_id: str, params_key: tuple, scale: float) -> list[trimesh.Trimesh]:
    """Copies of the canonical physics hulls scaled by ``scale`` (the caller may move them)."""
    out = []
    for h in _canonical_hulls(object_id, params_key):
        h = h.copy()
        h.apply_scale(scale)
        out.append(h)
    return out


@functools.lru_cache(maxsize=256)
def _physics_convex_set(object_id: str, params_key: tuple, scale: float):
    from photohoi_bench.geometry.collision import ConvexSet

    return ConvexSet.from_hulls(_scaled_hulls(object_id, params_key, scale), name=object_id)


def physics_convex_sets(scene: Scene):
    """A ``convex_fn(instance_id)`` for :class:`~photohoi_bench.metrics.task.SceneGeometry`: the
    ConvexSet of :func:`physics_hulls`, cached per (object, parameters, scale) across trials
    (the judge never moves a set; it passes poses)."""

    def convex_fn(instance_id: str):
        obj = scene.object(instance_id)
        return _physics_convex_set(obj.object_id, tuple(sorted((obj.params or {}).items())), float(obj.pose.scale))

    return convex_fn


def _sim_displacement_cm(sequence: HOISequence, scene: Scene) -> float:
    """ObMan-style displacement (cm) of the static grasp at the last grasp-phase frame, the
    hand expressed relative to the object's scene pose (NaN when there is no grasp phase)."""
    from photohoi_bench.geometry import rotations as rot
    from photohoi_bench.hand import default_rig, make_params
    from photohoi_bench.metrics.simulation_displacement import grasp_simulation_displacement
    from photohoi_bench.recover.scene_files import scene_object_mesh

    ph = sequence.phase("grasp")
    if ph is None:
        return float("nan")
    f = ph.end - 1
    obj = scene.object(sequence.task.interaction_object)
    mesh = scene_object_mesh(obj)  # world frame at the scene pose
    pose = obj.pose
    hulls = []
    for h in physics_hulls(scene)(None, obj.instance_id):
        h.apply_transform(pose.rigid.matrix)
        hulls.append(h)
    traj = sequence.object_trajectory
    r_f, t_f = traj.rotation_matrices[f], traj.positions[f]
    delta_r = pose.rotation_matrix @ r_f.T  # planned pose at f -> scene pose
    wrist_r = delta_r @ rot.axis_angle_to_matrix(sequence.hand.global_orient[f])
    wrist_t = delta_r @ (sequence.hand.transl[f] - t_f) + pose.translation
    rig = default_rig(sequence.hand.side, float(sequence.hand.scale))
    params = make_params(hand_pose=sequence.hand.hand_pose[f][None], global_orient=rot.matrix_to_axis_angle(wrist_r)[None],
                         transl=wrist_t[None])
    return float(grasp_simulation_displacement(rig, params, mesh, object_hulls=hulls).displacement_cm)


def execute_trial(spec: TrialSpec, method_name: str | None = None, *, method=None,
                  timeout_s: float | None = DEFAULT_TRIAL_TIMEOUT_S, scenes_dir=None,
                  backend: str = PROTOCOL_BACKEND, sim_displacement: bool = True, verdict: str = DEFAULT_VERDICT) -> TrialOutcome:
    """Run one trial (see the module docstring); never raises for a failure of the trial.

    Args:
        spec: the trial (``TrialSpec``; ``spec.method`` is used when ``method_name`` is None).
        method_name: the registered method to run.
        method: a :class:`~photohoi_bench.methods.contract.Method` instance instead of a name.
        timeout_s: wall-clock limit (None or 0: none).
        scenes_dir: the protocol scenes (default: the repository's ``scenes/``).
        backend: the physics backend.
        sim_displacement: also measure the ObMan-style simulation displacement of the grasp.
        verdict: the verdict rule (:data:`VERDICT_RULES`).
    """
    if verdict not in VERDICT_RULES:
        raise ValueError(f"verdict: expected one of {VERDICT_RULES}, got {verdict!r}")
    t0 = time.perf_counter()
    name = method_name or (method.name if method is not None else spec.method)
    state: dict = {}
    metrics = _nan_metrics()
    category: str | None = None
    message = ""
    tsr = scr = False
    try:
        with _deadline(timeout_s):
            try:
                tsr, scr, category, message = _stages(spec, name, method, state, metrics, scenes_dir, backend, sim_displacement,
                                                      verdict)
            except _StageFailure as fail:
                category, message = fail.category, fail.message
    except TrialTimeout as exc:
        category, message = "timeout", str(exc)
    except Exception as exc:  # noqa: BLE001 - a harness bug must not take the run down either
        category, message = "internal", _message(exc)
        logger.warning("trial %s (%s): internal error %s", spec.trial_id, name, message)
    if category is None and not (tsr and scr):
        category, message = "internal", "the judge reported a failure without a category"
    if category is not None and tsr and scr:  # a category always means a failed trial
        tsr = False
    result = TrialResult(
        trial_id=spec.trial_id, method=name, tsr=bool(tsr), scr=bool(scr), metrics=metrics,
        failure_category=category, failure_message=message, events=_events(state.get("replay")),
        duration_s=time.perf_counter() - t0, verdict_votes=state.get("verdict_votes", ()),
    )
    return TrialOutcome(spec=dataclasses.replace(spec, method=name), result=result,
                        true_scene=state.get("true_scene"), method_scene=state.get("method_scene"),
                        task=state.get("task"), sequence=state.get("sequence"), replay=state.get("replay"),
                        evaluation=state.get("evaluation"), policy=state.get("policy"), trajectory=state.get("trajectory"))


def _stages(spec: TrialSpec, name: str, method, state: dict, metrics: dict, scenes_dir, backend: str,
            sim_displacement: bool, verdict: str = DEFAULT_VERDICT) -> tuple[bool, bool, str | None, str]:
    from photohoi_bench.methods.contract import get_method

    with _stage("internal"):
        method = method if method is not None else get_method(name)
    with _stage("recover"):
        from photohoi_bench.recover.scene_files import load_scene

        recovered = load_scene(spec.scene_id, scenes_dir)
        truth = recovered.instruction(spec.instruction_id)
        gt_task = truth.task
        true = true_scene(recovered, gt_task.interaction_object, spec.conditions)
        seen = method_scene(true, gt_task.interaction_object, spec.conditions)
        state["true_scene"], state["method_scene"] = true, seen
    with _stage("parse"):
        from photohoi_bench.parse import parse_instruction

        task = parse_instruction(truth.text, seen)
        state["task"] = task
    wrong = [f for f in TASK_FIELDS if getattr(task, f) != getattr(gt_task, f)]
    if wrong:
        raise _StageFailure("parse", "the parsed task differs from the ground truth in " + ", ".join(
            f"{f} ({getattr(task, f)!r}, expected {getattr(gt_task, f)!r})" for f in wrong))
    with _stage("recover"):
        from photohoi_bench.recover.support import optimize_support_contact

        refined, _ = optimize_support_contact(seen)
        state["method_scene"] = refined
    trajectory = None
    if not getattr(method, "plans_own_trajectory", False):
        from photohoi_bench.core.errors import PlanningError
        from photohoi_bench.plan.planner import PlanConfig, plan_task

        try:
            plan = plan_task(refined, task, PlanConfig(seed=int(spec.conditions.sampler_seed)))
        except PlanningError as exc:
            raise _StageFailure("plan", _message(exc)) from exc
        except Exception as exc:  # noqa: BLE001
            raise _StageFailure("plan", _message(exc)) from exc
        trajectory = plan.trajectory
    from photohoi_bench.methods.policy import is_policy_method

    if is_policy_method(method):  # a physics policy: it acts in the trial's environment (protocol.policy_trial)
        from photohoi_bench.protocol.policy_trial import run_policy

        with _stage("synthesis"):
            policy = method.make_policy(refined, task, trajectory, seed=int(spec.conditions.sampler_seed))
        state["policy"], state["trajectory"] = policy, trajectory
        try:
            sequence, replay = run_policy(policy, true, task, _sim_conditions(spec.conditions), trajectory,
                                          trial_id=spec.trial_id, method=name)
        except Exception as exc:  # noqa: BLE001 - a policy that raises mid-episode fails its own trial
            raise _StageFailure("synthesis" if getattr(exc, "from_policy", False) else "sim_error", _message(exc)) from exc
        state["sequence"], state["replay"] = sequence, replay
    else:
        with _stage("synthesis"):
            sequence = method.synthesize(refined, task, trajectory, seed=int(spec.conditions.sampler_seed))
            if not isinstance(sequence, HOISequence):
                raise TypeError(f"synthesize returned {type(sequence).__name__}, expected HOISequence")
            if sequence.task.interaction_object != task.interaction_object:
                raise ValueError(f"the sequence moves {sequence.task.interaction_object!r}, the task {task.interaction_object!r}")
            state["sequence"] = sequence
        from photohoi_bench.sim import replay as sim_replay
        from photohoi_bench.sim.checks import SequenceError

        try:
            replay = sim_replay(true, sequence, backend=backend, conditions=_sim_conditions(spec.conditions))
        except SequenceError as exc:
            raise _StageFailure("synthesis", "the replay rejected the sequence: " + _message(exc)) from exc
        except Exception as exc:  # noqa: BLE001
            raise _StageFailure("sim_error", _message(exc)) from exc
        state["replay"] = replay
    with _stage("internal"):
        evaluation, measures = judge_sequence(true, sequence, replay)
        state["evaluation"] = evaluation
        metrics.update(measures)
    if resolve_verdict(verdict, method) == "majority3":
        try:
            _majority_of_three(spec, name, state, metrics, backend)
        except Exception as exc:  # noqa: BLE001 - a perturbed episode that fails is the trial's own failure
            raise _StageFailure("sim_error", "a perturbed replay of the majority verdict failed: " + _message(exc)) from exc
        evaluation, sequence = state["evaluation"], state["sequence"]
    if sim_displacement:
        try:
            metrics["sim_displacement_cm"] = _sim_displacement_cm(sequence, true)
        except Exception as exc:  # noqa: BLE001 - an optional measure: NaN, logged
            logger.info("trial %s: no simulation displacement (%s)", spec.trial_id, _message(exc))
    return bool(evaluation.tsr), bool(evaluation.scr), evaluation.failure_category, evaluation.failure_message


def perturbed_judgements(spec: TrialSpec, true: Scene, sequence: HOISequence, task: TaskSpec, *, policy=None,
                         trajectory=None, method: str = "", backend: str = PROTOCOL_BACKEND, seed: int = 0) -> list[tuple]:
    """The trial judged again on ``POSE_REPEATS`` scenes whose interaction object starts
    ``POSE_PERTURBATION_M`` away in a random direction (``protocol.flips``; one generator per
    (seed, trial)): a kinematic sequence replayed again, a policy acting again, closed loop.
    Returns (moved scene, sequence, replay, evaluation, measures) per perturbed scene."""
    from photohoi_bench.protocol.flips import POSE_PERTURBATION_M, POSE_REPEATS, shifted_scene, unit_vector

    rng = np.random.default_rng(np.random.SeedSequence([seed, spec.seed]))
    out = []
    for _ in range(POSE_REPEATS):
        moved = shifted_scene(true, task.interaction_object, POSE_PERTURBATION_M * unit_vector(rng))
        out.append((moved, *judge_again(spec, moved, sequence, task, policy=policy, trajectory=trajectory,
                                        method=method, backend=backend)))
    return out


def judge_again(spec: TrialSpec, scene: Scene, sequence: HOISequence, task: TaskSpec, *, policy=None, trajectory=None,
                method: str = "", backend: str = PROTOCOL_BACKEND) -> tuple:
    """The trial judged once more in ``scene``: a kinematic ``sequence`` replayed, or ``policy``
    acting again, closed loop. Returns (sequence, replay, evaluation, measures)."""
    cond = _sim_conditions(spec.conditions)
    if policy is not None:
        from photohoi_bench.protocol.policy_trial import run_policy

        seq, rep = run_policy(policy, scene, task, cond, trajectory, trial_id=spec.trial_id, method=method)
    else:
        from photohoi_bench.sim import replay as sim_replay

        seq, rep = sequence, sim_replay(scene, sequence, backend=backend, conditions=cond)
    ev, measures = judge_sequence(scene, seq, rep)
    return seq, rep, ev, measures


def resolve_verdict(rule: str, method, judge_version: str | None = None) -> str:
    """The rule ("single" or "majority3") a trial of ``method`` (a Method instance) is judged by:
    ``rule`` itself unless it is "auto", which gives "majority3" where the method's kind
    (kinematic or closed-loop "policy") flips more often than ``flips.FLIP_RATE_GOAL`` under the
    judge (``flips.MEASURED_FLIP_RATES``; a kind not measured for that judge counts as flipping)
    and "single" elsewhere. ``judge_version``: default the judge of this code."""
    if rule != "auto":
        return rule
    from photohoi_bench.methods.policy import is_policy_method
    from photohoi_bench.protocol.flips import FLIP_RATE_GOAL, MEASURED_FLIP_RATES
    from photohoi_bench.sim.grip import JUDGE_VERSION

    kind = "policy" if is_policy_method(method) else "kinematic"
    measured = MEASURED_FLIP_RATES.get(judge_version or JUDGE_VERSION, {}).get(kind)
    if measured is None:
        return "majority3"
    flipped, replays = measured[0], measured[1]
    return "majority3" if flipped > FLIP_RATE_GOAL * replays else "single"


def _majority_of_three(spec: TrialSpec, name: str, state: dict, metrics: dict, backend: str) -> None:
    """The "majority3" verdict (:data:`VERDICT_RULES`): two perturbed judgements beside the
    trial's; where their per-field majority differs from the trial's verdict, the first perturbed
    one that gave it becomes the trial's (its scene, sequence, replay, evaluation and measures,
    so that the recording shows the episode the verdict is of)."""
    from photohoi_bench.protocol.flips import majority_verdict

    base = state["evaluation"]
    extra = perturbed_judgements(spec, state["true_scene"], state["sequence"], state["task"], policy=state.get("policy"),
                                 trajectory=state.get("trajectory"), method=name, backend=backend)
    votes = [(bool(base.tsr), bool(base.scr))] + [(bool(e[3].tsr), bool(e[3].scr)) for e in extra]
    state["verdict_votes"] = tuple(votes)
    winner = majority_verdict(votes)
    if winner == votes[0]:
        return
    moved, seq, rep, ev, measures = extra[votes[1:].index(winner)]  # a per-field majority of 3 is always a vote
    state.update(true_scene=moved, sequence=seq, replay=rep, evaluation=ev)
    metrics.update(measures)


def judge_sequence(true: Scene, sequence: HOISequence, replay: ReplayResult) -> tuple:
    """(TaskEvaluation, reported geometric measures) of a replayed sequence in the true scene:
    the success conditions against the physics' hulls and IV/ID/CR/SP of the kinematic sequence."""
    from photohoi_bench.metrics.geometric import measure_sequence, prepare_scene_object
    from photohoi_bench.metrics.task import SceneGeometry, evaluate_task

    measure_object = prepare_scene_object(true.object(sequence.task.interaction_object))
    evaluation = evaluate_task(true, sequence, replay, geometry=SceneGeometry(true, hull_fn=physics_hulls(true), convex_fn=physics_convex_sets(true)),
                               measure_object=measure_object)
    return evaluation, measure_sequence(sequence, measure_object).reported()


def run_trial(spec: TrialSpec, method_name: str | None = None, **kwargs) -> TrialResult:
    """The :class:`TrialResult` of one trial (see :func:`execute_trial` for the arguments)."""
    return execute_trial(spec, method_name, **kwargs).result
