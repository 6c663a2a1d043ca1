"""A kinematic sequence as an open-loop policy of :class:`~photohoi_bench.envs.trial_env.TrialEnv`.

At control tick k (times k / control_hz) the policy commands the sequence's hand at the end of
the period: the wrist and the rig's hinge angles of :func:`~photohoi_bench.sim.scene_model.wrist_targets`
sampled as the replay samples them (linear / SLERP between frames), and the grip engagement
the replay gives the judge's grip controller (:func:`~photohoi_bench.sim.replay.grip_envelope`
over the grasp + manipulation phases). Fed to the environment of the same trial, it is the
replay of that sequence, run through observations and actions.
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.core.types import HOISequence
from photohoi_bench.envs.trial_env import DEFAULT_CONTROL_HZ, HandStart, make_action
from photohoi_bench.sim.contract import SimConfig


class OpenLoopPolicy:
    """``policy(timestep) -> action``, ignoring the observation (module docstring)."""

    def __init__(self, sequence: HOISequence, config: SimConfig | None = None, control_hz: float = DEFAULT_CONTROL_HZ,
                 rig=None) -> None:
        from photohoi_bench.hand import default_rig
        from photohoi_bench.sim.replay import grip_envelope, grip_interval, interpolate_frames
        from photohoi_bench.sim.scene_model import wrist_targets

        config = config or SimConfig()
        self.sequence = sequence
        rig = rig or default_rig(sequence.hand.side, float(sequence.hand.scale))
        pos, quat, fingers = wrist_targets(sequence, rig)
        fps = sequence.hand.fps
        self.duration_s = (sequence.num_frames - 1) / fps
        n = int(round(self.duration_s * control_hz))
        t = np.arange(n + 1) / control_hz
        self._pos, self._quat, self._fingers = interpolate_frames(t, fps, pos, quat, fingers)
        self._grip = grip_envelope(t, *grip_interval(sequence), config.grip_ramp_time)
        self.hand_start = HandStart(pos[0], quat[0], fingers[0], sequence.hand.side, float(sequence.hand.scale))
        self._k = 0

    def reset(self) -> None:
        self._k = 0

    def __call__(self, timestep) -> np.ndarray:
        if timestep.first():
            self._k = 0
        k = min(self._k + 1, len(self._pos) - 1)
        self._k += 1
        return make_action(self._pos[k], self._quat[k], self._fingers[k], self._grip[k])
