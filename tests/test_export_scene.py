"""``photohoi-bench export-scene RUN TRIAL_ID --out DIR`` (issue #21): a self-contained MJCF folder
of the trial's true scene that plain MuJoCo loads from its path alone."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from photohoi_bench.cli.main import main
from photohoi_bench.protocol.spec import REAL_PHOTO_V1
from photohoi_bench.protocol.store import ResultsStore

mujoco = pytest.importorskip("mujoco")

TRIAL = "real-photo-v1/block/003"  # desk-08: remote, tray, sponge, block (hulls quick to make on a fresh cache)


def test_exported_scene_loads_with_plain_mujoco_from_another_folder(tmp_path, capsys):
    db = tmp_path / "results.sqlite"
    with ResultsStore(db) as store:
        store.create_run("r1", protocol=REAL_PHOTO_V1.protocol_id, methods=["heuristic-grasp-v1"], seed=REAL_PHOTO_V1.seed,
                         trials_per_object=1, objects=["block"], config={}, versions={}, git_commit=None)
    out = tmp_path / "export"
    assert main(["export-scene", "r1", TRIAL, "--out", str(out), "--db", str(db), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scene_xml"].endswith("scene.xml") and any(f.endswith(".stl") for f in doc["files"])
    moved = tmp_path / "elsewhere"  # self-contained: nothing refers back to the repository or the cache
    shutil.copytree(out, moved)
    shutil.rmtree(out)
    model = mujoco.MjModel.from_xml_path(str(moved / "scene.xml"))
    data = mujoco.MjData(model)
    # the true scene: 4 free objects + the free hand, the rig's 22 servos, the wrist weld
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    assert len(free) == 5 and model.nu == 22 and model.neq == 1
    spec = REAL_PHOTO_V1.spec_for(TRIAL)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "block-1/")
    assert body > 0
    assert model.geom_friction[0, 0] == pytest.approx(spec.conditions.friction)
    for _ in range(100):
        mujoco.mj_step(model, data)
    assert np.isfinite(data.qpos).all()
    assert data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0
