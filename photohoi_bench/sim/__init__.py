"""sim stage: the physics judge.

- :mod:`~photohoi_bench.sim.contract`: the Backend ABC, SimConfig, the BACKENDS registry;
- :mod:`~photohoi_bench.sim.mujoco_backend` (primary) and :mod:`~photohoi_bench.sim.pybullet_backend`;
- :mod:`~photohoi_bench.sim.replay`: ``replay(scene, sequence) -> ReplayResult``;
- :mod:`~photohoi_bench.sim.checks`: input checks (``SequenceError``);
- :mod:`~photohoi_bench.sim.controls`: scripted control sequences (calibration and tests);
- :mod:`~photohoi_bench.sim.grasp_tests`: static grasp tests (``hold_test``, ``lift_and_shake_test``).
"""

from photohoi_bench.sim.checks import SequenceError, check_replay_inputs
from photohoi_bench.sim.contract import BACKENDS, Backend, ContactSummary, SimConfig, SimState, StepTargets, get_backend
from photohoi_bench.sim.replay import EVENT_RULES, replay

__all__ = [
    "BACKENDS", "Backend", "ContactSummary", "EVENT_RULES", "SequenceError", "SimConfig", "SimState", "StepTargets",
    "check_replay_inputs", "get_backend", "replay",
]
