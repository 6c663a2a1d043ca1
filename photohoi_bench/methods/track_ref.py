"""``track-ref``: the best PhotoHOI's sequence executed closed-loop in the trial's physics.

It shows how much a physics-aware executor adds to a kinematic method on this benchmark: the
same sequence as ``photohoi-v2`` (the PhotoHOI with the best protocol TSR, 4.95 % on the 2,000
trials of ``reports/``), played as targets of the environment's wrist and finger servos, with
three corrections from the observations (it never sees the judge):

- wrist from the object: until the hand holds the object, the wrist targets are shifted by the
  observed object position minus the sequence's planned one (the method planned on its noisy
  view of the scene; the observation is the true object), at most ``MAX_OFFSET_M``; frozen at
  the first hand-object contact of the grasp phase (a hand must not chase the object it pushes).
  The object path it declares (``trajectory``) is the plan moved by the same offset;
- carrying: in the manipulation phase the wrist target also moves by ``TRACK_GAIN`` times the
  object's tracking error (planned + offset - observed; at most ``MAX_TRACK_M``), so an object
  slipping in the hand is carried back to its path;
- fingers closing on contact: the judge's grip controller (the ``grip`` action; on MuJoCo it
  closes each finger chain until its contact force holds the load, under human torque caps) is
  engaged from the first observed hand-object contact in the grasp phase (at the end of the
  grasp phase at the latest), ramped over ``GRIP_RAMP_S``, until the manipulation phase ends;
  the commanded fingers stay at the sequence's pose, so the commanded hand the judge measures
  for penetration is the method's own.

A replay of the same sequence engages that controller on the sequence's schedule instead.
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.core.types import HOISequence, ObjectTrajectory, Scene, TaskSpec
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.methods.policy import DEFAULT_CONTROL_HZ, HandStart, Policy, PolicyMethod, make_action

#: the kinematic method whose sequence is executed
EXECUTED_METHOD = "photohoi-v2"
MAX_OFFSET_M = 0.05
TRACK_GAIN = 0.5
MAX_TRACK_M = 0.02
GRIP_RAMP_S = 0.2
GRIP_PHASES = ("grasp", "manipulation")


def sequence_targets(sequence: HOISequence, rig, times: np.ndarray):
    """Wrist position (n, 3), wrist quaternion (n, 4) wxyz and finger hinge angles (n, J) of the
    sequence at ``times`` (s): linear / SLERP between frames, held past the last."""
    from photohoi_bench.hand import euler_to_qpos, hand_pose_to_euler

    hand = sequence.hand
    quat = rot.axis_angle_to_quat(np.asarray(hand.global_orient, np.float64))
    for t in range(1, len(quat)):  # one hemisphere, so that SLERP takes the short way
        if np.dot(quat[t], quat[t - 1]) < 0:
            quat[t] = -quat[t]
    fingers = euler_to_qpos(rig, hand_pose_to_euler(rig, np.asarray(hand.hand_pose, np.float64)))
    pos = np.asarray(hand.transl, np.float64)
    u = np.clip(np.asarray(times) * hand.fps, 0.0, len(pos) - 1)
    f0 = np.floor(u).astype(np.int64)
    f1 = np.minimum(f0 + 1, len(pos) - 1)
    w = (u - f0)[:, None]
    return ((1 - w) * pos[f0] + w * pos[f1], rot.slerp_quat(quat[f0], quat[f1], w[:, 0]),
            (1 - w) * fingers[f0] + w * fingers[f1])


def phase_window(sequence: HOISequence, names) -> tuple[float | None, float | None]:
    """(start, end) time (s) spanned by the named phases, or (None, None)."""
    spans = [(p.start, p.end) for p in sequence.phases if p.name in names]
    if not spans:
        return None, None
    return min(s for s, _ in spans) / sequence.hand.fps, max(e for _, e in spans) / sequence.hand.fps


class TrackPolicy(Policy):
    """Closed-loop execution of one sequence (module docstring)."""

    def __init__(self, sequence: HOISequence, control_hz: float = DEFAULT_CONTROL_HZ) -> None:
        from photohoi_bench.hand import default_rig

        self.sequence = sequence
        self.control_hz = float(control_hz)
        rig = default_rig(sequence.hand.side, float(sequence.hand.scale))
        self.duration_s = (sequence.num_frames - 1) / sequence.hand.fps
        n = int(round(self.duration_s * self.control_hz))
        t = np.arange(n + 1) / self.control_hz
        self._pos, self._quat, self._fingers = sequence_targets(sequence, rig, t)
        start, end = phase_window(sequence, GRIP_PHASES)
        self._start, self._end = start, end
        m0, m1 = phase_window(sequence, ("manipulation",))
        self._manip = (m0, m1)
        traj = sequence.object_trajectory
        f = np.clip(np.round(t * traj.fps).astype(np.int64), 0, traj.num_frames - 1)
        self._plan_obj = traj.positions[f]
        self._plan = traj
        self.phases = sequence.phases if abs(sequence.hand.fps - self.control_hz) < 1e-9 else ()
        self.hand_start = HandStart(self._pos[0], self._quat[0], self._fingers[0], sequence.hand.side,
                                    float(sequence.hand.scale))
        g0, g1 = phase_window(sequence, ("grasp",))
        self._grasp_end = g1 if g1 is not None else (start if start is not None else 0.0)
        self.reset()

    @property
    def trajectory(self) -> ObjectTrajectory:
        """The object path carried out: the plan moved by the wrist's offset (the object where it
        was observed, then the planned motion); read by the protocol after the episode."""
        t = self._plan
        return ObjectTrajectory(t.instance_id, t.positions + self._offset, t.rotation_matrices, fps=t.fps)

    def reset(self) -> None:
        self._k = 0
        self._offset = np.zeros(3)
        self._frozen = False
        self._engaged_at: float | None = None

    def __call__(self, timestep) -> np.ndarray:
        obs = timestep.observation
        if timestep.first():
            self.reset()
        k = min(self._k + 1, len(self._pos) - 1)  # the target at the end of this control period
        self._k += 1
        t = k / self.control_hz
        in_grip = self._start is not None and self._start <= t <= self._end
        touching = float(obs["hand_object"][0]) > 0
        if not self._frozen:
            if in_grip and touching:
                self._frozen = True
            else:
                off = np.asarray(obs["object_pos"]) - self._plan_obj[0]
                n = float(np.linalg.norm(off))
                self._offset = off if n <= MAX_OFFSET_M else off * (MAX_OFFSET_M / n)
        wrist = self._pos[k] + self._offset
        m0, m1 = self._manip
        if m0 is not None and m0 <= t <= m1:
            err = self._plan_obj[k] + self._offset - np.asarray(obs["object_pos"])
            corr = TRACK_GAIN * err
            n = float(np.linalg.norm(corr))
            wrist = wrist + (corr if n <= MAX_TRACK_M else corr * (MAX_TRACK_M / n))
        # the grip engages on contact: its ramp starts at the first hand-object contact inside the
        # grasp window (at the window's end at the latest), not at the scheduled time
        if in_grip and self._engaged_at is None and (touching or t >= self._grasp_end):
            self._engaged_at = t
        grip = 0.0
        if self._engaged_at is not None:
            grip = float(np.clip((t - self._engaged_at) / GRIP_RAMP_S, 0, 1) * np.clip(1 - (t - self._end) / GRIP_RAMP_S, 0, 1))
        fingers = self._fingers[k]
        return make_action(wrist, self._quat[k], fingers, grip)


class TrackRef(PolicyMethod):
    """``track-ref``: :data:`EXECUTED_METHOD`'s sequence executed by :class:`TrackPolicy`."""

    name = "track-ref"
    version = "1"
    #: the kinematic method each version executes (a later version names a later PhotoHOI)
    executes = EXECUTED_METHOD

    def __init__(self, executed: str | None = None) -> None:
        self.executed = executed or self.executes
        self._method = None

    def make_policy(self, scene: Scene, task: TaskSpec, trajectory, *, seed: int) -> TrackPolicy:
        from photohoi_bench.methods.contract import get_method

        if self._method is None:
            self._method = get_method(self.executed)
        sequence = self._method.synthesize(scene, task, trajectory, seed=seed)
        return TrackPolicy(sequence)


class TrackRefV2(TrackRef):
    """``track-ref-v2``: the same executor on ``photohoi-v4``'s sequence, the PhotoHOI with the
    best TSR under judge-v2 (``reports/real-photo-v1/judge-v2-sample-60``: 18.3 % against v3's
    3.3 %). ``track-ref`` (v1) stays as it was, on ``photohoi-v2``."""

    name = "track-ref-v2"
    version = "2"
    executes = "photohoi-v4"


class TrackRefV3(TrackRef):
    """``track-ref-v3``: the same executor on ``photohoi-v6``'s sequence, the PhotoHOI with the
    best TSR under judge-v2.1 (``reports/real-photo-v1/photohoi-v6-2000``: 30.00 % on the 2,000
    trials). ``track-ref-v2`` stays as it was, on ``photohoi-v4``."""

    name = "track-ref-v3"
    version = "3"
    executes = "photohoi-v6"


class TrackRefV4(TrackRef):
    """``track-ref-v4``: the same executor on ``photohoi-v7``'s sequence, the PhotoHOI with the
    best TSR under judge-v2.1 (31.65 % on the 2,000 trials, composed, ``docs/photohoi-v7.md``).
    ``track-ref-v3`` stays as it was, on ``photohoi-v6``."""

    name = "track-ref-v4"
    version = "4"
    executes = "photohoi-v7"


class TrackRefV5(TrackRef):
    """``track-ref-v5``: the same executor on ``photohoi-v8``'s sequence, the PhotoHOI with the
    best TSR under judge-v2.1 (31.90 % on the 2,000 trials in one run,
    ``reports/real-photo-v1/photohoi-v8-2000``). ``track-ref-v4`` stays as it was, on ``photohoi-v7``."""

    name = "track-ref-v5"
    version = "5"
    executes = "photohoi-v8"
