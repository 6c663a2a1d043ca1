"""The PyBullet backend behind the same API: the controls give the same verdicts as in MuJoCo.

PyBullet registers contacts a few millimetres early (Bullet's collision margin), which pushes the
object sideways by 1-2 cm while the fingers close and again while it is set down, so its
final-position tolerance is 4 cm (MuJoCo: 2 cm); measured 2.0-2.6 cm for the can and box. The
in-hand slip while carried is also looser: < 1.5 cm (measured 1.5 and 8.8 mm; MuJoCo 2 and 4 mm)."""

import numpy as np
import pytest

from photohoi_bench.core.types import TrialConditions
from photohoi_bench.sim import get_backend, replay
from photohoi_bench.sim.controls import scripted_grasp_and_carry

from photohoi_bench.sim.controls import control_scene as tabletop_scene
from photohoi_bench.sim.controls import write_box_mesh
from test_sim_replay import TARGET, in_hand_slip, mass_factor_for

pytest.importorskip("pybullet")

PYBULLET_FINAL_TOLERANCE_M = 0.04
PYBULLET_SLIP_TOLERANCE_M = 0.015


def run(scene, object_id, variant="good"):
    seq = scripted_grasp_and_carry(scene, "obj", TARGET, variant=variant, obstacle_id="obstacle")
    res = replay(scene, seq, backend="pybullet", conditions=TrialConditions(mass_factor=mass_factor_for(object_id)))
    return seq, res


def test_registry_gives_pybullet():
    assert get_backend("pybullet").name == "pybullet"


@pytest.mark.parametrize("shape", ["cylinder", "box"])
def test_good_grasp_carries(shape, tmp_path):
    object_id = "can" if shape == "cylinder" else "mesh:" + write_box_mesh(tmp_path)
    scene = tabletop_scene(object_id)
    seq, res = run(scene, object_id)
    assert res.backend == "pybullet" and not res.diverged, res.message
    assert res.first_event("lift_off") is not None and res.first_event("drop") is None
    final = np.asarray(seq.metadata["planned_final_position"])
    assert np.linalg.norm(res.object_positions[-1] - final) < PYBULLET_FINAL_TOLERANCE_M
    assert in_hand_slip(seq, res) < PYBULLET_SLIP_TOLERANCE_M


def test_offset_and_drop():
    scene = tabletop_scene("can")
    _, res = run(scene, "can", "offset")
    assert res.hand_object_contacts.max() == 0
    assert np.linalg.norm(res.object_positions - res.object_positions[0], axis=1).max() < 0.005
    _, res = run(scene, "can", "drop_from_height")
    assert res.first_event("drop") is not None


def test_principal_frame_does_not_depend_on_the_eigensolver():
    """Equal moments (a can) leave eigh free to return any axes in their plane, and the choice
    differed between machines; the backend's frame is fixed by a rule instead."""
    from photohoi_bench.sim.pybullet_backend import _principal

    inertia = np.diag([2.7e-4, 6.8e-4, 6.8e-4])
    ref = _principal(inertia)[1]
    for angle in (0.3, 1.1, 2.9):
        c, s = np.cos(angle), np.sin(angle)
        turn = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])  # about the odd axis: the same body
        moments, axes = _principal(turn @ inertia @ turn.T)
        assert np.allclose(axes, ref, atol=1e-9) and np.isclose(np.linalg.det(axes), 1.0)
        assert moments[1] == moments[2]


def test_good_grasp_is_the_same_under_hull_reordering(monkeypatch):
    """The same hulls in another order (CoACD's output order, cache hit against fresh build)
    give PyBullet the same input: the replay is identical, not just the verdict."""
    import dataclasses

    from photohoi_bench.sim import scene_model

    scene = tabletop_scene("can")
    seq, base = run(scene, "can")
    original = scene_model.body_spec

    def reordered(*args, **kwargs):
        body = original(*args, **kwargs)
        verts = tuple(v[::-1] for v in body.hull_vertices[::-1])
        faces = tuple((len(v) - 1 - f)[::-1] for v, f in zip(body.hull_vertices[::-1], body.hull_faces[::-1]))
        return dataclasses.replace(body, hull_vertices=verts, hull_faces=faces)

    monkeypatch.setattr(scene_model, "body_spec", reordered)
    res = replay(scene, seq, backend="pybullet", conditions=TrialConditions(mass_factor=mass_factor_for("can")))
    assert res.first_event("lift_off") is not None and res.first_event("drop") is None
    np.testing.assert_array_equal(res.object_positions, base.object_positions)


def test_pybullets_closed_loop_grip_is_opt_in():
    """PyBullet keeps the bias grip by default (its closed loop passed broken pinches: docs/controls.md);
    with ``grip_contact_backends`` naming it, the closed loop runs there, its per-chain forces the
    backend's hand-object contact force split by link."""
    from dataclasses import replace

    from photohoi_bench.hand.rig import rig_for
    from photohoi_bench.sim.contract import SimConfig
    from photohoi_bench.sim.grip import GripController, make_grip
    from photohoi_bench.sim.pybullet_backend import PybulletBackend
    from photohoi_bench.sim.replay import step_targets

    scene = tabletop_scene("can")
    seq = scripted_grasp_and_carry(scene, "obj", TARGET, obstacle_id="obstacle")
    both = replace(SimConfig(), grip_contact_backends=("mujoco", "pybullet"))
    sim = PybulletBackend.build(scene, seq, TrialConditions(), both)
    try:
        assert abs(sim.object_mass_kg - 0.4) < 0.3
        assert not isinstance(make_grip(sim, SimConfig(), sim.object_mass_kg), GripController)
        grip = make_grip(sim, both, sim.object_mass_kg)
        assert isinstance(grip, GripController)
        targets, _ = step_targets(seq, rig_for("right", float(seq.hand.scale)), sim.hinge_names, both)
        grasp = seq.phase("manipulation").start * int(round(1 / (seq.hand.fps * both.timestep)))
        sim.step(type(targets)(targets.wrist_pos[:grasp], targets.wrist_quat[:grasp], targets.fingers[:grasp]))
        forces = grip.reader.chain_forces()
        c = sim.contacts()
        assert c.hand_object > 0 and forces.sum() == pytest.approx(c.hand_object_force, rel=1e-9, abs=1e-12)
        assert grip.reader.lo.shape == grip.reader.hi.shape == (len(sim.hinge_names),)
        assert np.all(grip.reader.lo < grip.reader.hi)
    finally:
        sim.close()
    with pytest.raises(ValueError, match="grip_contact_backends"):
        make_grip(sim, replace(SimConfig(), grip_contact_backends=("bullet",)), 0.4)
