"""Export of a trial's true scene as a self-contained MJCF folder (``photohoi-bench export-scene``).

The folder holds ``scene.xml`` (the replay's model of :func:`photohoi_bench.sim.mjcf_models.scene_model`,
with the rig's skin pieces as visual meshes) and the mesh files it names, written by
``dm_control.mjcf.export_with_assets``; ``mujoco.MjModel.from_xml_path(DIR/scene.xml)`` and
``python -m mujoco.viewer --mjcf DIR/scene.xml`` load it with no other file. The objects' hulls
are inline mesh assets; the trial's friction, the servos' gains and the weld are in the XML.
"""

from __future__ import annotations

import os
from pathlib import Path

from photohoi_bench.core.types import Scene, TaskSpec, TrialConditions
from photohoi_bench.envs.trial_env import HandStart, home_hand_start, trial_physics_scene
from photohoi_bench.sim.contract import SimConfig

SCENE_FILE = "scene.xml"


def export_scene(true_scene: Scene, task: TaskSpec, conditions: TrialConditions, out_dir: str | os.PathLike, *,
                 hand_start: HandStart | None = None, config: SimConfig | None = None) -> Path:
    """Write the MJCF folder of a trial's true scene (hand at ``hand_start``, default the home
    pose of :func:`~photohoi_bench.envs.trial_env.home_hand_start`); returns the path of scene.xml."""
    from dm_control import mjcf

    from photohoi_bench.sim.mjcf_models import scene_model

    config = config or SimConfig()
    hand_start = hand_start or home_hand_start(true_scene, task)
    ps = trial_physics_scene(true_scene, task, conditions, hand_start, config)
    root, _ = scene_model(ps, config, visual_meshes=True)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    mjcf.export_with_assets(root, str(out), SCENE_FILE)
    return out / SCENE_FILE
