"""Protocol trials for policy methods (issue #21): the trial's environment, the episode, the judge.

A policy method (:class:`~photohoi_bench.methods.policy.PolicyMethod`) goes through the stages of
a kinematic one (:mod:`photohoi_bench.protocol.trial`: recover, parse, support, plan, with the
same failure categories) and is given the same view of the scene and task; its
``make_policy`` stage (category ``synthesis``) returns a policy, which then acts in the trial's
:class:`~photohoi_bench.envs.trial_env.TrialEnv` (the TRUE scene, the replay's physics) through
observations and actions only. The episode's recording and commanded hand are judged by
:func:`~photohoi_bench.protocol.trial.judge_sequence`, the judge of every replay.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from photohoi_bench.core.types import Scene, TaskSpec, TrialConditions, TrialSpec

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrialSetup:
    """What the simulator of a trial uses: the TRUE scene, the ground-truth task of the
    instruction and the simulator's conditions (mass factor, friction)."""

    spec: TrialSpec
    true_scene: Scene
    task: TaskSpec
    conditions: TrialConditions


def trial_setup(spec: TrialSpec, scenes_dir=None) -> TrialSetup:
    """The trial's true scene, task and simulator conditions (the ``recover`` stage of a trial)."""
    from photohoi_bench.protocol.trial import _sim_conditions, true_scene
    from photohoi_bench.recover.scene_files import load_scene

    recovered = load_scene(spec.scene_id, scenes_dir)
    task = recovered.instruction(spec.instruction_id).task
    return TrialSetup(spec, true_scene(recovered, task.interaction_object, spec.conditions), task,
                      _sim_conditions(spec.conditions))


def export_scene_command(run_id: str, trial_id: str, out_dir, db=None) -> dict:
    """``export-scene RUN TRIAL_ID --out DIR``: the MJCF folder of the trial's true scene (hand
    at its home pose); returns {"run_id", "trial_id", "scene_xml", "files"}."""
    from photohoi_bench.envs.export import export_scene
    from photohoi_bench.protocol.spec import get_protocol
    from photohoi_bench.protocol.store import DEFAULT_DB_PATH, ResultsStore

    with ResultsStore(db or DEFAULT_DB_PATH, readonly=True) as store:
        meta = store.run(run_id)
    spec = get_protocol(meta["protocol"]).spec_for(trial_id)
    setup = trial_setup(spec, meta.get("config", {}).get("scenes_dir"))
    path = export_scene(setup.true_scene, setup.task, setup.conditions, out_dir)
    files = sorted(str(p.relative_to(Path(out_dir))) for p in Path(out_dir).rglob("*") if p.is_file())
    return {"run_id": run_id, "trial_id": trial_id, "scene_xml": str(path), "files": files}


class PolicyError(RuntimeError):
    """A policy raised or returned a malformed action during its episode (the trial fails with
    category ``synthesis``, like a method that cannot synthesise)."""

    from_policy = True


def run_policy(policy, true_scene: Scene, task: TaskSpec, conditions: TrialConditions, trajectory=None, *,
               trial_id: str = "", method: str = "policy", config=None):
    """Run ``policy`` (:class:`~photohoi_bench.methods.policy.Policy`) in the trial's
    :class:`~photohoi_bench.envs.trial_env.TrialEnv`; returns (the commanded sequence, the
    recording as a ReplayResult), which :func:`~photohoi_bench.protocol.trial.judge_sequence`
    scores as it scores a replay."""
    from photohoi_bench.envs.trial_env import TrialEnv, home_hand_start

    start = getattr(policy, "hand_start", None) or home_hand_start(true_scene, task)
    env = TrialEnv(true_scene, task, conditions, start, trajectory=getattr(policy, "trajectory", None) or trajectory,
                   duration_s=getattr(policy, "duration_s", None), phases=tuple(getattr(policy, "phases", ()) or ()),
                   config=config, trial_id=trial_id)
    try:
        ts = env.reset()
        policy.reset()
        spec = env.action_spec()
        while not ts.last():
            try:
                action = np.asarray(policy(ts), dtype=np.float64)
            except Exception as exc:  # noqa: BLE001 - the policy's own failure, not the harness's
                raise PolicyError(f"the policy raised at t = {float(ts.observation['time'][0]):.3f} s: "
                                  f"{type(exc).__name__}: {exc}") from exc
            if action.shape != spec.shape or not np.all(np.isfinite(action)):
                raise PolicyError(f"the policy returned an action of shape {action.shape} (expected {spec.shape}, finite)")
            ts = env.step(action)
        declared = getattr(policy, "trajectory", None)  # read after the episode: a policy may adapt its path
        if declared is not None:
            env.trajectory = declared
        return env.commanded_sequence(method), env.recording()
    finally:
        env.close()
