"""Physics replay of an HOISequence: follow its frames, settle, record.

The wrist target is interpolated from the frames to every physics step (position linearly,
orientation by SLERP), finger hinge targets linearly. While the sequence is in its grasp or
manipulation phases the judge's grip controller (:mod:`photohoi_bench.sim.grip`, the same one
as the static grasp tests and the data engine's validation) turns the posed finger targets into
a grip (a posed contact carries no squeeze force): on MuJoCo each finger chain closes until its
contact force reaches the grip force, within bounds; engaged and released over
``SimConfig.grip_ramp_time``. The judge's version (:data:`~photohoi_bench.sim.grip.JUDGE_VERSION`)
is recorded in ``ReplayResult.config["judge_version"]``.
After the last frame the hand is held at its last pose for ``settle_time``. Every
``record_dt`` the simulated object, hand and other-object poses and the contacts are recorded,
and events are detected (:data:`EVENT_RULES`). A diverging simulation stops the replay and
returns ``diverged=True`` with a message.
"""

from __future__ import annotations

import logging
import time as _time

import numpy as np

from photohoi_bench.core.types import HOISequence, ReplayResult, Scene, SimEvent, TrialConditions
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.sim.checks import check_replay_inputs
from photohoi_bench.sim.contract import Backend, ContactSummary, SimConfig, SimState, StepTargets, get_backend

logger = logging.getLogger(__name__)

# Event thresholds (SI).
LIFT_HEIGHT_M = 0.01  # lift_off: the object is this far above its start, touched only by the hand
DROP_SPEED_M_S = 0.3  # drop: touching nothing and falling faster than this
RELEASE_CONFIRM_S = 0.1  # release: hand-object contact lost for at least this long
SETTLE_SPEED_M_S = 0.005  # settled: every free object slower than this ...
SETTLE_ANGULAR_SPEED = 0.05  # ... and turning slower than this (rad/s)

EVENT_RULES = {
    "first_contact": "the first sample with a hand-object contact",
    "lift_off": f"the object is > {LIFT_HEIGHT_M} m above its start, touches the hand and neither the support nor another object",
    "drop": f"the object touches nothing (hand, support, other objects) and falls faster than {DROP_SPEED_M_S} m/s "
            "(re-armed by any new contact)",
    "collision": "first contact of the hand with another object, or of the interaction object with an object other "
                 "than the task's goal object (other = that object, detail = 'hand' or 'object')",
    "release": f"hand-object contact ends (after lift-off) and stays off for {RELEASE_CONFIRM_S} s; time = when it ended",
    "settled": f"after the sequence: every free object slower than {SETTLE_SPEED_M_S} m/s and {SETTLE_ANGULAR_SPEED} rad/s",
    "divergence": "NaN, a speed beyond SimConfig.max_speed / max_angular_speed, or a MuJoCo bad-state warning",
}

GRIP_PHASES = ("grasp", "manipulation")


# ---- targets (pure) ------------------------------------------------------------------------


def interpolate_frames(times: np.ndarray, fps: float, pos: np.ndarray, quat: np.ndarray, fingers: np.ndarray):
    """Sample per-frame targets at ``times`` (s): positions (T, 3) and fingers (T, J) linearly,
    quaternions (T, 4) wxyz by SLERP; times past the last frame hold it.
    Returns (pos (n, 3), quat (n, 4), fingers (n, J))."""
    n_frames = len(pos)
    u = np.clip(np.asarray(times) * fps, 0.0, n_frames - 1)
    f0 = np.minimum(np.floor(u).astype(np.int64), n_frames - 1)
    f1 = np.minimum(f0 + 1, n_frames - 1)
    w = (u - f0)[:, None]
    p = (1 - w) * pos[f0] + w * pos[f1]
    g = (1 - w) * fingers[f0] + w * fingers[f1]
    q = rot.slerp_quat(quat[f0], quat[f1], w[:, 0])
    return p, q, g


def grip_envelope(times: np.ndarray, start: float | None, end: float | None, ramp: float) -> np.ndarray:
    """(n,) in [0, 1]: rises linearly over ``ramp`` after ``start``, falls over ``ramp`` after ``end``."""
    if start is None or end is None or end <= start:
        return np.zeros(len(times))
    ramp = max(ramp, 1e-9)
    up = np.clip((times - start) / ramp, 0.0, 1.0)
    down = np.clip(1.0 - (times - end) / ramp, 0.0, 1.0)
    return up * down


def grip_interval(sequence: HOISequence) -> tuple[float | None, float | None]:
    """(start, end) time (s) of the grasp + manipulation phases, or (None, None)."""
    frames = [(p.start, p.end) for p in sequence.phases if p.name in GRIP_PHASES]
    if not frames:
        return None, None
    fps = sequence.hand.fps
    return min(s for s, _ in frames) / fps, max(e for _, e in frames) / fps


def step_times(sequence: HOISequence, config: SimConfig) -> tuple[np.ndarray, float]:
    """(n,) the end time (s) of every physics step of the replay (sequence, then settling) and
    the time at which the sequence ends."""
    seq_end = (sequence.num_frames - 1) / sequence.hand.fps
    n_steps = int(round(seq_end / config.timestep)) + int(round(config.settle_time / config.timestep))
    return (np.arange(n_steps) + 1) * config.timestep, seq_end


def grip_weights(sequence: HOISequence, config: SimConfig) -> np.ndarray:
    """(n,) per-step engagement in [0, 1] of the judge's grip (:func:`grip_envelope` over the
    grasp + manipulation phases)."""
    t, _ = step_times(sequence, config)
    start, end = grip_interval(sequence)
    return grip_envelope(t, start, end, config.grip_ramp_time)


def step_targets(sequence: HOISequence, rig, hinge_names, config: SimConfig) -> tuple[StepTargets, float]:
    """Per-physics-step hand targets for the whole replay (sequence, then settling) and the
    time (s) at which the sequence ends. The fingers are the POSED targets: the grip controller
    (:func:`photohoi_bench.sim.grip.make_grip`, weights :func:`grip_weights`) acts on them
    during the replay."""
    from photohoi_bench.sim.scene_model import wrist_targets

    pos, quat, fingers = wrist_targets(sequence, rig)
    # the target of step i is the pose at the end of that step
    t, seq_end = step_times(sequence, config)
    p, q, g = interpolate_frames(t, sequence.hand.fps, pos, quat, fingers)
    return StepTargets(p, q, g), seq_end


# ---- events --------------------------------------------------------------------------------


class EventDetector:
    """Turns recorded samples into :class:`SimEvent`s (rules in :data:`EVENT_RULES`)."""

    def __init__(self, start_z: float, other_ids: tuple[str, ...], goal_id: str | None, sequence_end: float) -> None:
        self.start_z = start_z
        self.other_ids = other_ids
        self.goal_id = goal_id
        self.sequence_end = sequence_end
        self.events: list[SimEvent] = []
        self._seen: set[str] = set()
        self._collided: set[tuple[str, str]] = set()
        self._drop_armed = True
        self._lost_at: float | None = None
        self._lifted = False
        self._released = False

    def _emit(self, kind: str, t: float, detail: str = "", other: str = "") -> None:
        self.events.append(SimEvent(kind, float(t), detail, other))

    def update(self, t: float, s: SimState, c: ContactSummary) -> None:
        touching_other = int(c.object_other.sum()) if len(c.object_other) else 0
        if c.hand_object > 0 and "first_contact" not in self._seen:
            self._seen.add("first_contact")
            self._emit("first_contact", t, f"{c.hand_object} contact points, {c.hand_object_force:.2f} N")
        height = float(s.object_pos[2] - self.start_z)
        if (not self._lifted and c.hand_object > 0 and c.object_support == 0 and touching_other == 0
                and height > LIFT_HEIGHT_M):
            self._lifted = True
            self._emit("lift_off", t, f"{height * 100:.1f} cm above the start")
        free = c.hand_object == 0 and c.object_support == 0 and touching_other == 0
        if not free:
            self._drop_armed = True
        elif self._drop_armed and s.object_linvel[2] < -DROP_SPEED_M_S:
            self._drop_armed = False
            self._emit("drop", t, f"falling at {-s.object_linvel[2]:.2f} m/s, {height * 100:.1f} cm above the start")
        for k, oid in enumerate(self.other_ids):
            if c.hand_other[k] > 0 and ("hand", oid) not in self._collided:
                self._collided.add(("hand", oid))
                self._emit("collision", t, "hand", oid)
            if c.object_other[k] > 0 and oid != self.goal_id and ("object", oid) not in self._collided:
                self._collided.add(("object", oid))
                self._emit("collision", t, "object", oid)
        if self._lifted and not self._released:
            if c.hand_object > 0:
                self._lost_at = None
            elif self._lost_at is None:
                self._lost_at = t
            elif t - self._lost_at >= RELEASE_CONFIRM_S - 1e-9:
                self._released = True
                self._emit("release", self._lost_at, f"object {height * 100:.1f} cm above the start")
        if t > self.sequence_end and "settled" not in self._seen:
            speeds = [np.linalg.norm(s.object_linvel)] + [np.linalg.norm(v) for v in s.other_linvel]
            spins = [np.linalg.norm(s.object_angvel)] + [np.linalg.norm(w) for w in s.other_angvel]
            if max(speeds) < SETTLE_SPEED_M_S and max(spins) < SETTLE_ANGULAR_SPEED:
                self._seen.add("settled")
                self._emit("settled", t, f"{t - self.sequence_end:.2f} s after the sequence")


def _object_mass(sim: Backend) -> float:
    """The interaction object's simulated mass (kg), where the backend exposes it (else 0)."""
    return float(getattr(sim, "object_mass_kg", 0.0))


# ---- replay --------------------------------------------------------------------------------


def replay(scene: Scene, sequence: HOISequence, *, backend: str = "mujoco", conditions: TrialConditions | None = None,
           config: SimConfig | None = None) -> ReplayResult:
    """Replay ``sequence`` in ``scene`` with the physics backend named ``backend``.

    Raises :class:`~photohoi_bench.sim.checks.SequenceError` for bad inputs (before any physics),
    :class:`~photohoi_bench.core.errors.RegistryError` for an unknown backend; a simulation that
    blows up is returned with ``diverged=True``, never raised.
    """
    conditions = conditions or TrialConditions()
    config = config or SimConfig()
    check_replay_inputs(scene, sequence, conditions)
    cls = get_backend(backend)
    wall0 = _time.perf_counter()
    sim: Backend = cls.build(scene, sequence, conditions, config)
    build_s = _time.perf_counter() - wall0
    try:
        return _run(sim, sequence, config, build_s, wall0)
    finally:
        sim.close()


def _run(sim: Backend, sequence: HOISequence, config: SimConfig, build_s: float, wall0: float) -> ReplayResult:
    from photohoi_bench.hand.rig import rig_for

    from photohoi_bench.sim.grip import make_grip

    # the sequence's own hand: a fitted shape (e.g. an imported human grasp) is judged with its bones
    rig = rig_for(sequence.hand.side, float(sequence.hand.scale), sequence.hand.shape)
    targets, seq_end = step_targets(sequence, rig, sim.hinge_names, config)
    weights = grip_weights(sequence, config)
    grip = make_grip(sim, config, _object_mass(sim))
    every = max(1, int(round(config.record_dt / config.timestep)))
    tick = max(1, int(config.grip_tick_steps))
    record_dt = every * config.timestep
    s0 = sim.state()
    det = EventDetector(float(s0.object_pos[2]), sim.other_ids, sequence.task.goal_object, seq_end)
    rows: list[tuple[float, SimState, ContactSummary]] = []
    diverged, message = False, ""

    def record(t: float) -> bool:
        nonlocal diverged, message
        why = sim.check_divergence()
        if why is not None:
            diverged, message = True, why
            det._emit("divergence", t, why)
            logger.warning("replay of %s diverged: %s", sequence.task.interaction_object, why)
            return False
        s, c = sim.state(), sim.contacts()
        rows.append((t, s, c))
        det.update(t, s, c)
        return True

    record(0.0)
    n = len(targets)
    i = 0
    t_step0 = _time.perf_counter()
    next_record = every
    while i < n and not diverged:
        # chunks end at every grip tick and every record: the grip reads contacts at chunk starts
        j = min(n, next_record, (i // tick + 1) * tick)
        fingers = grip.chunk(targets.fingers[i:j], weights[i:j])
        sim.step(StepTargets(targets.wrist_pos[i:j], targets.wrist_quat[i:j], fingers))
        i = j
        if i == next_record or i == n:
            record(i * config.timestep)
            next_record += every
    step_s = _time.perf_counter() - t_step0
    cfg = config.to_dict()
    cfg["timing"] = {"build_s": build_s, "step_s": step_s, "steps": i, "wall_s": _time.perf_counter() - wall0}
    return result_from_samples(rows, backend=sim.name, object_id=sim.object_id, record_dt=record_dt,
                               other_ids=tuple(sim.other_ids), events=tuple(det.events), sequence_end_time=seq_end,
                               diverged=diverged, message=message, config=cfg)


def result_from_samples(rows, *, backend: str, object_id: str, record_dt: float, other_ids: tuple[str, ...],
                        events: tuple, sequence_end_time: float, diverged: bool, message: str,
                        config: dict) -> ReplayResult:
    """A :class:`ReplayResult` from recorded samples ``rows`` = [(t, SimState, ContactSummary)]
    (the replay's and the environment's recordings share this layout, so the judge reads both alike)."""
    k = len(other_ids)
    n = len(rows)
    return ReplayResult(
        backend=backend,
        object_id=object_id,
        record_dt=record_dt,
        times=np.array([r[0] for r in rows]),
        object_positions=np.array([r[1].object_pos for r in rows]),
        object_quat_wxyz=np.array([r[1].object_quat for r in rows]),
        wrist_positions=np.array([r[1].wrist_pos for r in rows]),
        wrist_quat_wxyz=np.array([r[1].wrist_quat for r in rows]),
        finger_qpos=np.array([r[1].finger_qpos for r in rows]),
        hand_object_contacts=np.array([r[2].hand_object for r in rows], dtype=np.int64),
        hand_object_force=np.array([r[2].hand_object_force for r in rows]),
        object_support_contacts=np.array([r[2].object_support for r in rows], dtype=np.int64),
        other_ids=tuple(other_ids),
        other_positions=np.array([r[1].other_pos for r in rows]).reshape(n, k, 3),
        other_quat_wxyz=np.array([r[1].other_quat for r in rows]).reshape(n, k, 4),
        hand_other_contacts=np.array([r[2].hand_other for r in rows], dtype=np.int64).reshape(n, k),
        object_other_contacts=np.array([r[2].object_other for r in rows], dtype=np.int64).reshape(n, k),
        events=tuple(events),
        sequence_end_time=sequence_end_time,
        diverged=diverged,
        message=message,
        config=config,
    )
