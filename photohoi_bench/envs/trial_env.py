"""A protocol trial as a ``dm_env.Environment``: physics policies judged on the same trials.

:class:`TrialEnv` holds the TRUE scene of one trial (the interaction object under the trial's
position/yaw jitter and scale, simulated with its mass factor and friction: the same
:func:`~photohoi_bench.sim.scene_model.physics_scene` and the same MuJoCo model as the replay),
the task and the plan the policy is asked to carry out. :meth:`TrialEnv.reset` rebuilds that scene
from scratch (deterministic: a trial has no random draw left at this point; its randomisation
is in its spec) with the hand at :class:`HandStart`.

Control (one ``step`` = one control period of ``1 / control_hz`` s, default 30 Hz, the frame
rate of sequences; the physics step is ``SimConfig.timestep``, 2 ms, so a control period is 16
or 17 physics steps, placed so that step ``k`` ends at ``round((k + 1) / (control_hz dt))``):

action, a flat ``(3 + 4 + J + 1,)`` vector (:func:`make_action` / :func:`split_action`):
    ``wrist_pos`` (3,) m and ``wrist_quat`` (4,) wxyz: the wrist target at the END of the
    period (the mocap body the wrist is softly welded to; interpolated linearly / by SLERP from
    the previous target over the period's physics steps, as the replay interpolates frames);
    ``fingers`` (J,) rad: the finger servo targets in hinge order (``TrialEnv.hinge_names``,
    clipped to the hinge ranges), interpolated linearly; ``grip`` in [0, 1]: how far the
    judge's grip controller (:mod:`photohoi_bench.sim.grip`, the one every replay uses) is
    engaged on top of the finger targets (the replay engages it over a sequence's grasp and
    manipulation phases; 0 = the servos track ``fingers`` alone).

observation (a dict of arrays, :meth:`TrialEnv.observation_spec`): ``time``; ``wrist_pos``,
``wrist_quat``; ``finger_qpos``, ``finger_qvel`` (J,); ``object_pos``, ``object_quat``,
``object_linvel``, ``object_angvel`` of the interaction object; ``other_pos`` (K, 3),
``other_quat`` (K, 4); contact flags ``hand_object``, ``object_support``, ``hand_support``,
``hand_other`` (K,), ``object_other`` (K,), ``finger_object`` (6,) per chain (index, middle,
ring, pinky, thumb, palm) and ``hand_object_force`` (N); the task: ``task_action`` and
``task_relation`` (one-hot over ``core.types.ACTIONS`` / ``RELATIONS``), ``goal_pos`` /
``goal_quat`` (the plan's final object pose) and ``goal_object_pos`` (the goal object's scene
position, zeros without one). ``TrialEnv.task`` holds the TaskSpec (instance ids).

The episode: ``duration_s`` of control, then the replay's ``settle_time`` with the last action
held (run inside the last ``step``), then LAST. It also ends (LAST, discount 0) when the
simulation diverges. Rewards are 0: the benchmark's verdict is the judge's, after the episode
(:func:`photohoi_bench.protocol.policy_trial.judge_episode`): the recording is a ``ReplayResult`` sampled every
``SimConfig.record_dt`` on the replay's schedule, with the replay's event rules, and the
commanded hand at every control tick is the episode's kinematic sequence.
"""

from __future__ import annotations

import dataclasses
import logging

import dm_env
import numpy as np
from dm_env import specs

from photohoi_bench.core.types import (
    ACTIONS, RELATIONS, HandSequence, HOISequence, ObjectTrajectory, Phase, ReplayResult, Scene, TaskSpec,
    TrialConditions,
)
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.methods.policy import (  # the action layout and the start are the policy contract's
    DEFAULT_CONTROL_HZ, GRIP, WRIST_POS, WRIST_QUAT, HandStart, make_action, normalise_action,
)
from photohoi_bench.sim.contract import SimConfig, StepTargets
from photohoi_bench.sim.grip import PALM, mj_hand, touching_chains  # finger_object: the grip's chains, then the palm

logger = logging.getLogger(__name__)

#: default length (s) of the controlled part of an episode (the settle time follows)
DEFAULT_DURATION_S = 6.0
SLERP_LINEAR_BELOW = 1e-6  # rad: below this angle SLERP is a normalised lerp


def _placeholder_sequence(scene: Scene, task: TaskSpec, start: HandStart) -> HOISequence:
    """A one-frame sequence: what :func:`physics_scene` needs to build the scene (the hand's side
    and scale, the interaction object); the start pose replaces its hand afterwards."""
    pose = scene.object(task.interaction_object).pose
    hand = HandSequence(np.zeros((1, 3)), np.zeros((1, 45)), np.asarray(start.wrist_pos, np.float64)[None],
                        scale=float(start.scale), side=start.side)
    traj = ObjectTrajectory(task.interaction_object, pose.translation[None], pose.rotation_matrix[None])
    return HOISequence(scene.scene_id, "policy", task, hand, traj, ())


#: the hand's home pose (:func:`home_hand_start`): the wrist this far above the interaction object's origin
HOME_HEIGHT_M = 0.25
# palm down: the rig's palm normal -y turned onto world -z (a quarter turn about x)
HOME_WRIST_QUAT = (np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0)


def home_hand_start(scene: Scene, task: TaskSpec, side: str = "right", scale: float = 1.0) -> HandStart:
    """A neutral start: the open hand palm down :data:`HOME_HEIGHT_M` above the interaction
    object, fingers at 0 rad (clipped to the hinge ranges)."""
    from photohoi_bench.hand import default_rig
    from photohoi_bench.hand.export import hinge_list

    rig = default_rig(side, scale)
    lo_hi = np.array([r for _, _, _, r in hinge_list(rig)])
    pos = np.asarray(scene.object(task.interaction_object).pose.translation, np.float64) + [0.0, 0.0, HOME_HEIGHT_M]
    return HandStart(pos, np.array(HOME_WRIST_QUAT), np.clip(0.0, lo_hi[:, 0], lo_hi[:, 1]), side, scale)


def trial_physics_scene(true_scene: Scene, task: TaskSpec, conditions: TrialConditions, hand_start: HandStart,
                        config: SimConfig):
    """The replay's :class:`~photohoi_bench.sim.scene_model.PhysicsScene` of a trial with the hand
    at ``hand_start`` (the same bodies, hulls, masses and friction as a replay builds)."""
    from photohoi_bench.sim.scene_model import physics_scene

    ps = physics_scene(true_scene, _placeholder_sequence(true_scene, task, hand_start), conditions, config)
    q = np.asarray(hand_start.wrist_quat, np.float64)
    return dataclasses.replace(ps, wrist_pos0=np.asarray(hand_start.wrist_pos, np.float64), wrist_quat0=q / np.linalg.norm(q),
                               fingers0=np.asarray(hand_start.fingers, np.float64))


class TrialEnv(dm_env.Environment):
    """One trial's true scene as a dm_env environment (module docstring).

    Args:
        true_scene: the TRUE scene (``protocol.trial.true_scene``; the simulator's world).
        task: the task (instance ids of ``true_scene``).
        conditions: the simulator's conditions (mass factor, friction; pose jitter and scale are
            already in ``true_scene``).
        hand_start: the hand at reset.
        trajectory: the object trajectory the policy is asked to carry out (the plan; its last
            pose is the goal); None: the object stays where it is.
        duration_s: controlled time before the settle (default :data:`DEFAULT_DURATION_S`).
        control_hz: control rate.
        config: the physics settings (default: the replay's).
    """

    def __init__(self, true_scene: Scene, task: TaskSpec, conditions: TrialConditions, hand_start: HandStart, *,
                 trajectory: ObjectTrajectory | None = None, duration_s: float | None = None,
                 control_hz: float = DEFAULT_CONTROL_HZ, config: SimConfig | None = None,
                 phases: tuple[Phase, ...] = (), trial_id: str = "") -> None:
        self.true_scene, self.task, self.conditions = true_scene, task, conditions
        self.config = config or SimConfig()
        self.hand_start = hand_start
        self.control_hz = float(control_hz)
        self.duration_s = float(DEFAULT_DURATION_S if duration_s is None else duration_s)
        self.trial_id = trial_id
        self.phases = tuple(phases)
        if self.control_hz <= 0 or self.duration_s <= 0:
            raise ValueError("TrialEnv: control_hz and duration_s must be positive")
        self.n_ticks = int(round(self.duration_s * self.control_hz))
        self._record_every = max(1, int(round(self.config.record_dt / self.config.timestep)))
        self._schedule = _control_schedule(self.n_ticks, self.control_hz, self.config.timestep)
        self._grip_tick = max(1, int(getattr(self.config, "grip_tick_steps", 1)))  # steps between the grip's reads
        pose = true_scene.object(task.interaction_object).pose
        if trajectory is None:
            trajectory = ObjectTrajectory(task.interaction_object, pose.translation[None], pose.rotation_matrix[None],
                                          fps=self.control_hz)
        self.trajectory = trajectory
        self._physics_scene = trial_physics_scene(true_scene, task, conditions, hand_start, self.config)
        self.rig = self._physics_scene.rig
        self.sim = None
        task = self._task_observation()  # one flat array, each entry a slice of it
        ends = np.cumsum([v.size for v in task.values()])
        self._task_flat = np.concatenate(list(task.values()))
        self._task_slices = tuple((k, (int(e - v.size), int(e))) for (k, v), e in zip(task.items(), ends))
        self._reset_state()
        self._build()  # specs need the model

    # ---- building ----------------------------------------------------------------------------

    def _build(self) -> None:
        from photohoi_bench.sim.grip import make_grip
        from photohoi_bench.sim.mujoco_backend import MujocoBackend

        if self.sim is not None:
            self.sim.close()
        self.sim = MujocoBackend(self._physics_scene, self.config)
        m = self.sim.model
        self.hinge_names = self.sim.hinge_names
        self.other_ids = self.sim.other_ids
        self._grip = make_grip(self.sim, self.config, self.sim.object_mass_kg)
        self._lo, self._hi = m.actuator_ctrlrange[:, 0].copy(), m.actuator_ctrlrange[:, 1].copy()
        self._hinge_dof = np.array([m.jnt_dofadr[m.actuator_trnid[k, 0]] for k in range(m.nu)], dtype=np.int64)
        self._hand = mj_hand(self.sim)  # the chain of a hand-object contact (finger_object)

    def _reset_state(self) -> None:
        self._tick = 0
        self._steps = 0
        self._prev = None
        self._commands: list[np.ndarray] = []
        self._rows: list = []
        self._start_z = 0.0  # the object's height at reset (the event rules' reference)
        self._diverged, self._message, self._diverged_at = False, "", 0.0
        self._done = False
        self._sample = None

    def _task_observation(self) -> dict[str, np.ndarray]:
        t = self.task
        goal = self.trajectory.pose(self.trajectory.num_frames - 1)
        goal_obj = np.zeros(3)
        if t.goal_object is not None:
            goal_obj = np.asarray(self.true_scene.object(t.goal_object).pose.translation, np.float64)
        return {
            "task_action": np.array([a == t.action for a in ACTIONS], dtype=np.float64),
            "task_relation": np.array([r == t.relation for r in RELATIONS], dtype=np.float64),
            "goal_pos": np.asarray(goal.translation, np.float64),
            "goal_quat": rot.matrix_to_quat(np.asarray(goal.rotation_matrix, np.float64)),
            "goal_object_pos": goal_obj,
        }

    # ---- dm_env API ----------------------------------------------------------------------------

    def reset(self) -> dm_env.TimeStep:
        self._build()
        self._reset_state()
        self._start_z = float(self.sim.state().object_pos[2])
        hs = self._physics_scene
        self._prev = make_action(hs.wrist_pos0, hs.wrist_quat0, hs.fingers0, 0.0)
        self._commands = [self._prev.copy()]
        self._record(0.0)
        return dm_env.restart(self._observation())

    def step(self, action) -> dm_env.TimeStep:
        if self._done or self._prev is None:
            return self.reset()
        cmd = np.array(action, np.float64)  # the period's command: a copy, normalised in place
        if cmd.shape != self._prev.shape:
            raise ValueError(f"TrialEnv.step: expected an action of shape ({len(self._prev)},), got {cmd.shape}")
        q0 = self._prev[WRIST_QUAT]
        wp, wq, fg, grip = _normalise_command(cmd, q0, self._lo, self._hi)
        dt = self.config.timestep
        both, w_prev, w_new = self._schedule[self._tick]  # the period's physics steps start where the last ended
        # the whole action vector at once, previous to new: position, fingers and grip are linear
        # (each entry the value of its own interpolation); the quaternion is SLERPed apart
        lerp = w_prev * self._prev + w_new * cmd
        targets = StepTargets(lerp[:, WRIST_POS], _slerp_segment(q0, wq, both), lerp[:, 7:GRIP])
        self._advance(targets, lerp[:, GRIP])
        self._prev = cmd
        self._commands.append(cmd)
        self._tick += 1
        if not self._diverged and self._tick >= self.n_ticks:
            n_settle = int(round(self.config.settle_time / dt))
            hold = StepTargets(np.tile(wp, (n_settle, 1)), np.tile(wq, (n_settle, 1)), np.tile(fg, (n_settle, 1)))
            self._advance(hold, np.full(n_settle, grip))
            if not self._diverged and self._steps % self._record_every:  # the replay samples its last step too
                self._record(self._steps * self.config.timestep)
        obs = self._observation()
        if self._diverged:
            self._done = True
            return dm_env.termination(0.0, obs)
        if self._tick >= self.n_ticks:
            self._done = True
            return dm_env.truncation(0.0, obs)
        return dm_env.transition(0.0, obs)

    def _advance(self, targets: StepTargets, weights: np.ndarray) -> None:
        """Step the physics under per-step targets, in chunks that start at every grip tick and
        end at every record (the replay's loop: the grip reads the contacts at chunk starts);
        while the grip is disengaged it reads nothing, and a chunk runs to the next record."""
        every, tick = self._record_every, self._grip_tick
        n, i = len(weights), 0
        engaged = (weights > 0).tolist()
        wrist_pos, wrist_quat, posed = targets.wrist_pos, targets.wrist_quat, targets.fingers
        while i < n and not self._diverged:
            g = self._steps
            j = i + min(n - i, every - g % every)
            if any(engaged[i:j]):  # the grip is engaged: it reads the contacts every tick
                j = min(j, i + tick - g % tick)
            self.sim.step_rows(wrist_pos[i:j], wrist_quat[i:j], self._grip.chunk(posed[i:j], weights[i:j]))
            self._steps += j - i
            i = j
            if self._steps % every == 0:
                self._record(self._steps * self.config.timestep)

    def _record(self, t: float) -> None:
        why = self.sim.check_divergence()
        if why is not None:
            self._diverged, self._message, self._diverged_at = True, why, t
            logger.warning("episode of %s diverged: %s", self.trial_id or self.task.interaction_object, why)
            return
        s, c = self.sim.state(), self.sim.contacts()
        self._sample = (self._steps, s, c)
        self._rows.append((t, s, c))  # the events come from these rows (recording): nothing in the episode reads them

    def _observation(self) -> dict[str, np.ndarray]:
        recorded = self._sample is not None and self._sample[0] == self._steps  # at this very step
        if recorded:
            _, s, c = self._sample
        else:  # a fresh read is the observation's own
            s, c = self.sim.state(), self.sim.contacts()
        d = self.sim.data
        # the (1,) entries as views of one fresh array, the task's as views of one copy (fewer
        # allocations a control period; every entry still the policy's own)
        flags = np.array([self._steps * self.config.timestep, float(c.hand_object > 0), c.hand_object_force,
                          float(c.object_support > 0), float(c.hand_support > 0)])
        task = self._task_flat.copy()
        n_other = len(c.hand_other)
        others = np.concatenate((c.hand_other, c.object_other), dtype=np.float64)  # (2K,): two views
        np.minimum(others, 1.0, out=others)  # counts >= 0: 1.0 where any contact
        obs = {
            "time": flags[0:1],
            "wrist_pos": s.wrist_pos, "wrist_quat": s.wrist_quat,
            "finger_qpos": s.finger_qpos, "finger_qvel": d.qvel.take(self._hinge_dof),
            "object_pos": s.object_pos, "object_quat": s.object_quat,
            "object_linvel": s.object_linvel, "object_angvel": s.object_angvel,
            "other_pos": s.other_pos, "other_quat": s.other_quat,
            "hand_object": flags[1:2], "hand_object_force": flags[2:3],
            "object_support": flags[3:4], "hand_support": flags[4:5],
            "hand_other": others[:n_other], "object_other": others[n_other:],
            # the chains' flags come from hand-object contacts: none when the count is 0
            "finger_object": touching_chains(d, self._hand).astype(np.float64) if c.hand_object else np.zeros(PALM + 1),
            **{k: task[a:b] for k, (a, b) in self._task_slices},
        }
        if recorded:  # copies: a policy may change its observation in place, never the recording
            for k in _STATE_OBSERVED:
                obs[k] = obs[k].copy()
        return obs

    def observation_spec(self) -> dict[str, specs.Array]:
        k, j = len(self.other_ids), len(self.hinge_names)
        shapes = {"time": (1,), "wrist_pos": (3,), "wrist_quat": (4,), "finger_qpos": (j,), "finger_qvel": (j,),
                  "object_pos": (3,), "object_quat": (4,), "object_linvel": (3,), "object_angvel": (3,),
                  "other_pos": (k, 3), "other_quat": (k, 4), "hand_object": (1,), "hand_object_force": (1,),
                  "object_support": (1,), "hand_support": (1,), "hand_other": (k,), "object_other": (k,),
                  "finger_object": (PALM + 1,), "task_action": (len(ACTIONS),), "task_relation": (len(RELATIONS),),
                  "goal_pos": (3,), "goal_quat": (4,), "goal_object_pos": (3,)}
        return {name: specs.Array(shape, np.float64, name) for name, shape in shapes.items()}

    def action_spec(self) -> specs.BoundedArray:
        j = len(self.hinge_names)
        big = np.full(3, np.inf)
        lo = np.concatenate([-big, -np.ones(4), self._lo, [0.0]])
        hi = np.concatenate([big, np.ones(4), self._hi, [1.0]])
        return specs.BoundedArray((7 + j + 1,), np.float64, lo, hi, "wrist_pos(3), wrist_quat(4), fingers(J), grip")

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None

    # ---- the recorded episode ----------------------------------------------------------------

    @property
    def control_steps(self) -> int:
        """Control periods of the episode (its last one runs the settle too)."""
        return self.n_ticks

    def recording(self) -> ReplayResult:
        """The episode so far as a ReplayResult (the replay's fields, samples and events: the
        replay's event rules over the recorded samples, in order, then the divergence)."""
        from photohoi_bench.sim.replay import EventDetector, result_from_samples

        rows = self._rows
        detector = EventDetector(self._start_z, self.other_ids, self.task.goal_object, self.duration_s)
        for t, s, c in rows:
            detector.update(t, s, c)
        if self._diverged:
            detector._emit("divergence", self._diverged_at, self._message)
        cfg = self.config.to_dict()
        cfg["episode"] = {"control_hz": self.control_hz, "duration_s": self.duration_s, "ticks": self._tick,
                          "steps": self._steps}
        return result_from_samples(rows, backend=self.sim.name, object_id=self.sim.object_id,
                                   record_dt=self._record_every * self.config.timestep, other_ids=tuple(self.other_ids),
                                   events=tuple(detector.events), sequence_end_time=self.duration_s,
                                   diverged=self._diverged, message=self._message, config=cfg)

    def commanded_sequence(self, method: str = "policy") -> HOISequence:
        """The commanded hand at every control tick (tick 0 = the start) as the episode's
        kinematic sequence, with the plan's object trajectory resampled to the ticks (held at
        its ends) and the policy's phases (when they tile the ticks)."""
        from photohoi_bench.hand import euler_to_hand_pose
        from photohoi_bench.hand.export import qpos_to_euler

        cmds = np.array(self._commands)
        n = len(cmds)
        euler = qpos_to_euler(self.rig, cmds[:, 7:GRIP])
        quat = cmds[:, WRIST_QUAT]
        hand = HandSequence(rot.quat_to_axis_angle(quat), euler_to_hand_pose(self.rig, euler), cmds[:, WRIST_POS].copy(),
                            scale=float(self.hand_start.scale), side=self.hand_start.side, fps=self.control_hz)
        tr = self.trajectory
        f = np.clip(np.round(np.arange(n) / self.control_hz * tr.fps).astype(np.int64), 0, tr.num_frames - 1)
        traj = ObjectTrajectory(tr.instance_id, tr.positions[f], tr.rotation_matrices[f], fps=self.control_hz)
        phases = self.phases if self.phases and self.phases[-1].end == n else ()
        return HOISequence(self.true_scene.scene_id, method, self.task, hand, traj, phases)


#: the observations that are SimState fields (shared with a recorded sample)
_STATE_OBSERVED = ("wrist_pos", "wrist_quat", "finger_qpos", "object_pos", "object_quat", "object_linvel",
                   "object_angvel", "other_pos", "other_quat")


def _normalise_command(cmd: np.ndarray, q0: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """``methods.policy.normalise_action`` of ``cmd`` (in place) with the fingers clipped to
    [lo, hi] and the quaternion on q0's hemisphere (SLERP the short way); returns its
    (wrist_pos, wrist_quat, fingers) views and the grip."""
    wp, q, fg, grip = normalise_action(cmd)
    if q0.dot(q) < 0:
        np.negative(q, out=q)
    np.maximum(fg, lo, out=fg)  # np.clip's values, without its dispatch cost
    np.minimum(fg, hi, out=fg)
    return wp, q, fg, grip


def _control_schedule(n_ticks: int, control_hz: float, dt: float) -> tuple[tuple[np.ndarray, ...], ...]:
    """Per control period k, from the interpolation fractions ``w`` (n_k,) of its physics steps (step
    s ends at ``(s + 1) dt``; the period starts at ``k / control_hz``; the steps of period k are
    those up to ``round((k + 1) / (control_hz dt))``, from where period k - 1 ended): ``1 - w``
    then ``w`` (2 n_k,) (:func:`_slerp_segment`'s weights) and the columns ``1 - w`` and ``w``
    (n_k, 1) that weight the previous and the new action. A function of the tick alone, so
    computed once per environment rather than every period."""
    out, start = [], 0
    for k in range(n_ticks):
        end = int(round((k + 1) / (control_hz * dt)))
        times = (np.arange(start, end) + 1) * dt
        w = np.minimum(np.maximum((times - k / control_hz) * control_hz, 0.0), 1.0)
        out.append((np.concatenate((1 - w, w)), (1 - w)[:, None], w[:, None]))
        start = end
    return tuple(out)


def _slerp_segment(q0: np.ndarray, q1: np.ndarray, both: np.ndarray) -> np.ndarray:
    """SLERP from q0 to q1 (4,) wxyz, same hemisphere, at n fractions w, given as ``both`` =
    ``1 - w`` then ``w`` (2 n,): (n, 4) unit. One segment at many fractions (what a control
    period needs), a few microseconds."""
    n = len(both) // 2
    d = min(max(float(q0.dot(q1)), -1.0), 1.0)  # np.clip's value, without its dispatch
    theta = np.arccos(d)
    if theta < SLERP_LINEAR_BELOW:
        q = both[:n, None] * q0 + both[n:, None] * q1
    else:
        s = np.sin(both * theta)  # both weights' sines in one call
        q = (s[:n, None] * q0 + s[n:, None] * q1) / np.sin(theta)
    return q / np.sqrt(np.add.reduce(q * q, axis=1, keepdims=True))  # np.linalg.norm's value, without its dispatch
