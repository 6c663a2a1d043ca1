"""Models composed with dm_control.mjcf (issue #21): the rig and the objects as attachable
models, scenes assembled by attachment, and the same physics as the text-template models they
replaced.

The equivalence fixture ``tests/data/mjcf_replay_baseline.json`` was written by this file run as
a script (``.venv/bin/python tests/test_mjcf_models.py``) at commit b15b0ff, the last one with the
f-string MJCF templates. Each case builds the replay scene of a scripted grasp-and-carry (6
interaction objects, one of them under trial jitter, yaw, scale, mass and friction) and drives the
MuJoCo backend with fixed per-step targets computed here (frame interpolation + a constant
flexion bias in the grasp phases), not with the judge's grip controller, so that the fixture
checks the MODEL and stays valid when the controller changes. The physics settings the model is
built with are pinned too (``MODEL_CONFIG``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from photohoi_bench.core.types import TrialConditions
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.objects import build_object
from photohoi_bench.sim.contract import SimConfig, StepTargets
from photohoi_bench.sim.controls import (
    CONTROL_TABLE_TOP, control_goal_xy, control_place_task, control_scene, scripted_grasp_and_carry, write_box_mesh,
)

mujoco = pytest.importorskip("mujoco")

BASELINE = Path(__file__).parent / "data" / "mjcf_replay_baseline.json"
TARGET = np.array([0.30, 0.0, CONTROL_TABLE_TOP])
CARRY_MASS_KG = 0.5
BOX_MASS_KG = 0.25  # write_box_mesh's default box at 1000 kg/m^3
# the model-building settings of SimConfig at b15b0ff (the grip controller's are not used here)
MODEL_CONFIG = dict(timestep=0.002, integrator="implicitfast", solver="newton", cone="elliptic", iterations=50,
                    ls_iterations=20, impratio=10.0, gravity=9.81, torsional_friction=0.01, rolling_friction=0.0001,
                    finger_gain_scale=1.0, finger_force_scale=1.0, weld_timeconst=0.01, weld_dampratio=1.0,
                    weld_solimp=(0.95, 0.99, 0.001))
GRIP_BIAS_RAD = 0.12  # flexion added to the bend hinges in grasp/manipulation (fixed here)
SETTLE_S = 0.5
RECORD_EVERY = 17  # physics steps between samples (34 ms)
# Tolerances of the equivalence: the same model gives the same numbers up to float round-off of
# the attribute text (measured: at most 27 um on the can, < 1 um on the others); 1 mm / 1e-3 rad on a 3-4 s replay with contacts is far below what any change
# of mass, friction, geometry or servo gain produces (those move the object by centimetres).
POSITION_TOL_M = 1e-3
QUAT_TOL = 1e-3
MASS_REL_TOL = 1e-6

# (case name, interaction object, TrialConditions kwargs)
CASES = (
    ("can", "can", {}),
    ("box", "box", {}),
    ("cereal_box", "cereal_box", {}),
    ("sponge", "sponge", {}),
    ("remote", "remote", {}),
    ("bottle-jittered", "bottle", dict(object_position_jitter=(0.004, -0.003, 0.0), object_yaw_jitter=0.2,
                                       scale_factor=1.05, friction=0.6)),
)


def _mass_factor(object_id: str) -> float:
    base = BOX_MASS_KG if object_id.startswith("mesh:") else build_object(object_id).mass_kg
    return CARRY_MASS_KG / base


def case_inputs(name: str, box_dir) -> tuple:
    """(scene, sequence, conditions, config) of one fixture case."""
    _, obj, cond_kw = next(c for c in CASES if c[0] == name)
    object_id = "mesh:" + write_box_mesh(box_dir) if obj == "box" else obj
    scene = control_scene(object_id, goal_xy=control_goal_xy(TARGET))
    # the side power grasp the fixture was recorded with (the good control now pinches flat objects)
    seq = scripted_grasp_and_carry(scene, "obj", TARGET, obstacle_id="obstacle", task=control_place_task(), grasp="power")
    conditions = TrialConditions(mass_factor=_mass_factor(object_id), **cond_kw)
    return scene, seq, conditions, SimConfig(**MODEL_CONFIG)


def fixed_targets(sequence, rig, hinge_names, timestep: float) -> StepTargets:
    """Per-step targets independent of the judge's controller: wrist linear + SLERP, fingers
    linear, ``GRIP_BIAS_RAD`` on every bend hinge in the grasp/manipulation phases."""
    from photohoi_bench.sim.scene_model import wrist_targets

    pos, quat, fingers = wrist_targets(sequence, rig)
    fps = sequence.hand.fps
    n = int(round((sequence.num_frames - 1) / fps / timestep)) + int(round(SETTLE_S / timestep))
    u = np.clip((np.arange(n) + 1) * timestep * fps, 0.0, len(pos) - 1)
    f0 = np.floor(u).astype(np.int64)
    f1 = np.minimum(f0 + 1, len(pos) - 1)
    w = (u - f0)[:, None]
    grip = [(p.start / fps, p.end / fps) for p in sequence.phases if p.name in ("grasp", "manipulation")]
    t = u / fps
    on = np.zeros(n)
    if grip:
        on = ((t >= min(s for s, _ in grip)) & (t <= max(e for _, e in grip))).astype(np.float64)
    bend = np.array([h.endswith("_bend") for h in hinge_names], dtype=np.float64)
    g = (1 - w) * fingers[f0] + w * fingers[f1] + GRIP_BIAS_RAD * on[:, None] * bend[None]
    return StepTargets((1 - w) * pos[f0] + w * pos[f1], rot.slerp_quat(quat[f0], quat[f1], w[:, 0]), g)


def drive(scene, seq, conditions, config) -> dict:
    """Build the MuJoCo replay scene, step it under :func:`fixed_targets`, sample the state."""
    from photohoi_bench.hand import default_rig
    from photohoi_bench.sim.mujoco_backend import MujocoBackend

    sim = MujocoBackend.build(scene, seq, conditions, config)
    m = sim.model
    targets = fixed_targets(seq, default_rig(seq.hand.side, float(seq.hand.scale)), sim.hinge_names, config.timestep)
    obj_pos, obj_quat, wrist_pos, contacts = [], [], [], []
    for i in range(0, len(targets), RECORD_EVERY):
        j = min(len(targets), i + RECORD_EVERY)
        sim.step(StepTargets(targets.wrist_pos[i:j], targets.wrist_quat[i:j], targets.fingers[i:j]))
        s, c = sim.state(), sim.contacts()
        obj_pos.append(s.object_pos.tolist())
        obj_quat.append((s.object_quat * np.sign(s.object_quat[0] or 1.0)).tolist())
        wrist_pos.append(s.wrist_pos.tolist())
        contacts.append(int(c.hand_object > 0))
    out = {
        "nbody": int(m.nbody), "njnt": int(m.njnt), "ngeom": int(m.ngeom), "nu": int(m.nu), "neq": int(m.neq),
        "total_mass": float(m.body_mass.sum()), "diverged": sim.check_divergence() is not None,
        "object_pos": obj_pos, "object_quat": obj_quat, "wrist_pos": wrist_pos, "hand_object_contact": contacts,
    }
    sim.close()
    return out


@pytest.fixture(scope="module")
def baseline() -> dict:
    return json.loads(BASELINE.read_text())


@pytest.fixture(scope="module")
def box_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("box")


@pytest.mark.parametrize("name", [c[0] for c in CASES])
def test_replay_scenes_are_the_physics_of_the_template_models(name, baseline, box_dir, monkeypatch):
    """Same model sizes and mass, and the same object/wrist paths and contacts under the same
    targets as the f-string models of b15b0ff (tolerances above). The templates took the hulls
    in CoACD's order; since judge-v2.1 the model takes them in ``ordered_hulls``' order (another
    input order of the same solid, tested in test_flips.py), so the port is compared in the
    templates' order."""
    from photohoi_bench.sim import mjcf_models

    monkeypatch.setattr(mjcf_models, "ordered_hulls", lambda body: list(zip(body.hull_vertices, body.hull_faces)))
    before = baseline["cases"][name]
    now = drive(*case_inputs(name, box_dir))
    # the attachment frames are the bodies themselves: the same bodies, joints, geoms, servos, weld
    for key in ("nbody", "njnt", "ngeom", "nu", "neq", "diverged"):
        assert now[key] == before[key], key
    assert now["total_mass"] == pytest.approx(before["total_mass"], rel=MASS_REL_TOL)
    assert len(now["object_pos"]) == len(before["object_pos"])
    dp = np.abs(np.array(now["object_pos"]) - np.array(before["object_pos"])).max()
    dq = np.abs(np.array(now["object_quat"]) - np.array(before["object_quat"])).max()
    dw = np.abs(np.array(now["wrist_pos"]) - np.array(before["wrist_pos"])).max()
    assert dp < POSITION_TOL_M and dw < POSITION_TOL_M and dq < QUAT_TOL, (dp, dw, dq)
    mismatched = np.mean(np.array(now["hand_object_contact"]) != np.array(before["hand_object_contact"]))
    assert mismatched <= 0.02, mismatched


def _write_baseline() -> None:  # pragma: no cover - run by hand at the template commit
    import subprocess
    import tempfile

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    box = Path(tempfile.mkdtemp())
    cases = {}
    for name, _, _ in CASES:
        cases[name] = drive(*case_inputs(name, box))
        print(name, cases[name]["nbody"], cases[name]["object_pos"][-1], file=sys.stderr)
    BASELINE.write_text(json.dumps({"commit": commit, "record_every_steps": RECORD_EVERY, "cases": cases}))


if __name__ == "__main__":  # pragma: no cover
    _write_baseline()
