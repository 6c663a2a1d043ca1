"""The registry of metrics: each entry declares its unit and whether higher is better.

Entries are lazy ``"module:attr"`` strings, so listing the metrics imports neither mujoco nor
embree. Geometric metrics take the kinematic sequence's arrays (see
:mod:`photohoi_bench.metrics.geometric`); ``sim_displacement_cm`` a static grasp; ``tsr`` and
``scr`` a (Scene, HOISequence, ReplayResult) trial (:mod:`photohoi_bench.metrics.task`), and
are reported as the percentage of successful trials.
"""

from __future__ import annotations

from photohoi_bench.core.registry import Registry

METRICS: Registry = Registry("metric")

_G = "photohoi_bench.metrics.geometric"
METRICS.register("iv_cm3", f"{_G}:interpenetration_volume_cm3", unit="cm^3", higher_is_better=False, kind="geometric",
                 description="interpenetration volume: FILLED 5 mm object voxels (centres inside the object) inside the hand mesh, mean over 15 contact frames (ours; the protocol's IV)")
METRICS.register("iv_shell_cm3", f"{_G}:interpenetration_volume_shell_cm3", unit="cm^3", higher_is_better=False, kind="geometric",
                 description="interpenetration volume as GraspTTA's intersect_vox published it: trimesh voxelized(5 mm).points "
                             "without .fill() (the object's surface shell) inside the hand mesh, mean over 15 contact frames")
METRICS.register("id_mm", f"{_G}:interpenetration_depth_mm", unit="mm", higher_is_better=False, kind="geometric",
                 description="interpenetration depth: deepest hand vertex inside the object per frame, mean over 15 contact frames")
METRICS.register("cr_percent", f"{_G}:contact_ratio_percent", unit="%", higher_is_better=True, kind="geometric",
                 description="contact ratio: share of hand vertices within 5 mm of the object (or inside), mean over frames")
METRICS.register("cr_coupled_percent", f"{_G}:contact_ratio_coupled_percent", unit="%", higher_is_better=True, kind="geometric",
                 description="DiffH2O's penetration-coupled contact ratio (frames without penetration score 0); for comparison only")
METRICS.register("sp_mm", f"{_G}:self_penetration_mm", unit="mm", higher_is_better=False, kind="geometric",
                 description="self-penetration: deepest non-adjacent capsule-pair overlap of the rig per frame, mean over frames")
METRICS.register("sim_displacement_cm", "photohoi_bench.metrics.simulation_displacement:simulation_displacement_cm",
                 unit="cm", higher_is_better=False, kind="simulation",
                 description="ObMan-style displacement of the object's vertex mean under gravity in the static hand (MuJoCo, 35 steps of 1/240 s)")
METRICS.register("tsr", "photohoi_bench.metrics.task:task_success", unit="%", higher_is_better=True, kind="task",
                 description="task success rate: the instructed relation holds after settling, the object was carried, it rests released")
METRICS.register("scr", "photohoi_bench.metrics.task:scene_constraint_success", unit="%", higher_is_better=True, kind="task",
                 description="scene constraint rate: consistent scene, no collision with non-target objects, supported penetration-free stable placement")
