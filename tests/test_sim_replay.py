"""Physics replay in MuJoCo: scripted controls, events, divergence, determinism, the wrist weld."""

import dataclasses

import numpy as np
import pytest

from photohoi_bench.core.errors import RegistryError
from photohoi_bench.core.types import TrialConditions
from photohoi_bench.hand import JOINT_NAMES, default_rig, forward, make_params, rig_body_name, sample_pose_within_limits
from photohoi_bench.objects import build_object
from photohoi_bench.sim import BACKENDS, SimConfig, get_backend, replay
from photohoi_bench.sim.controls import scripted_grasp_and_carry
from photohoi_bench.sim.mujoco_backend import MujocoBackend

from photohoi_bench.sim.controls import control_scene as tabletop_scene
from photohoi_bench.sim.controls import static_hand_sequence, write_box_mesh

CARRY_MASS_KG = 0.5  # issue #3: a good grasp carries a 0.5 kg object without slipping

mujoco = pytest.importorskip("mujoco")

TARGET = np.array([0.30, 0.0, 0.75])
FINAL_TOLERANCE_M = 0.02


@pytest.fixture(scope="module")
def box_id(tmp_path_factory):
    return "mesh:" + write_box_mesh(tmp_path_factory.mktemp("box"))


@pytest.fixture(scope="module")
def can_scene():
    return tabletop_scene("can")


def mass_factor_for(object_id: str, mass_kg: float = CARRY_MASS_KG) -> float:
    return mass_kg / build_object(object_id).mass_kg


def carry(scene, object_id, variant="good", **kw):
    seq = scripted_grasp_and_carry(scene, "obj", TARGET, variant=variant, obstacle_id="obstacle", **kw)
    conditions = TrialConditions(mass_factor=mass_factor_for(object_id))
    return seq, replay(scene, seq, conditions=conditions)


def in_hand_slip(seq, res) -> float:
    """Largest change (m) of the object's position in the wrist frame while it is carried (in the
    manipulation phase and off the support)."""
    from photohoi_bench.geometry import rotations as rot

    ph = seq.phase("manipulation")
    fps = seq.hand.fps
    m = (res.times >= ph.start / fps) & (res.times <= ph.end / fps) & (res.object_support_contacts == 0)
    r = rot.quat_to_matrix(res.wrist_quat_wxyz[m])
    rel = np.einsum("nji,nj->ni", r, res.object_positions[m] - res.wrist_positions[m])
    return float(np.linalg.norm(rel - rel[0], axis=1).max())


@pytest.mark.parametrize("shape", ["cylinder", "box"])
def test_good_grasp_carries_half_kilo_at_1g_tenth(shape, can_scene, box_id):
    object_id = "can" if shape == "cylinder" else box_id
    scene = can_scene if shape == "cylinder" else tabletop_scene(box_id)
    seq, res = carry(scene, object_id)
    assert not res.diverged, res.message
    kinds = [e.kind for e in res.events]
    assert "first_contact" in kinds and "lift_off" in kinds
    assert "drop" not in kinds
    final = np.asarray(seq.metadata["planned_final_position"])
    assert np.linalg.norm(res.object_positions[-1] - final) < FINAL_TOLERANCE_M
    assert in_hand_slip(seq, res) < 0.01
    assert res.object_positions[:, 2].max() > 0.75 + 0.08  # carried over the lifted path
    assert seq.metadata["peak_acceleration_m_s2"] == 1.0
    # contacts were recorded while carrying, with force
    ph = seq.phase("manipulation")
    mid = np.argmin(np.abs(res.times - (ph.start + ph.end) / 2 / seq.hand.fps))
    assert res.hand_object_contacts[mid] > 0 and res.hand_object_force[mid] > 1.0
    assert res.object_support_contacts[mid] == 0
    assert res.first_event("settled") is not None


def test_offset_hand_never_moves_the_object(can_scene):
    seq, res = carry(can_scene, "can", "offset")
    assert not res.diverged
    # judge-v2's grip closes the fingers up to 0.47 rad past the pose: a fingertip may graze the
    # can, but the hand never lifts or moves it
    assert res.first_event("lift_off") is None
    assert np.linalg.norm(res.object_positions - res.object_positions[0], axis=1).max() < 0.005


def test_loose_grasp_never_lifts(can_scene):
    seq, res = carry(can_scene, "can", "loose")
    assert res.first_event("lift_off") is None
    assert np.linalg.norm(res.object_positions[-1] - np.asarray(seq.metadata["planned_final_position"])) > 0.1


def test_release_from_20cm_drops(can_scene):
    seq, res = carry(can_scene, "can", "drop_from_height")
    assert not res.diverged
    drop = res.first_event("drop")
    assert drop is not None and res.first_event("lift_off") is not None
    assert drop.time > res.first_event("lift_off").time
    assert res.object_positions[-1, 2] < 0.75 + 0.05  # it fell back down


def test_sunk_hand_replays(can_scene):
    seq, res = carry(can_scene, "can", "sunk")
    assert not res.diverged, res.message
    assert res.first_event("first_contact").time < seq.phase("grasp").start / seq.hand.fps + 0.05
    assert res.num_samples > 100


def test_path_through_obstacle_collides():
    scene = tabletop_scene("can", obstacle_xy=(0.15, 0.0))
    seq = scripted_grasp_and_carry(scene, "obj", TARGET, variant="through_obstacle", obstacle_id="obstacle",
                                   approach_direction=(0.0, 1.0, 0.0))
    res = replay(scene, seq)
    hits = [e for e in res.events if e.kind == "collision" and e.other == "obstacle"]
    assert hits
    assert np.linalg.norm(res.other_positions[-1, 0] - res.other_positions[0, 0]) > 0.01


def test_diverging_config_is_flagged(can_scene):
    seq = static_hand_sequence(can_scene, transl=(0.0, -0.06, 0.80))
    # explicit Euler at 10 ms with servo gains x 1e4: unstable by construction
    config = SimConfig(integrator="Euler", timestep=0.01, record_dt=0.01, finger_gain_scale=1e4, finger_force_scale=1e4)
    res = replay(can_scene, seq, config=config)
    assert res.diverged
    assert np.all(np.isfinite(res.object_positions))
    assert res.message
    assert res.first_event("divergence") is not None


def test_determinism(can_scene):
    seq = scripted_grasp_and_carry(can_scene, "obj", TARGET)
    a = replay(can_scene, seq)
    b = replay(can_scene, seq)
    for f in dataclasses.fields(a):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            assert np.array_equal(va, vb), f.name
    assert a.events == b.events


def test_backends_by_name():
    assert set(BACKENDS.names()) >= {"mujoco", "pybullet"}
    assert get_backend("mujoco") is MujocoBackend
    with pytest.raises(RegistryError, match="did you mean"):
        get_backend("mujuco")


def test_wrist_weld_reproduces_forward_kinematics(can_scene):
    rig = default_rig("right")
    rng = np.random.default_rng(3)
    hp = sample_pose_within_limits(rig, rng, 1)[0]
    go = np.array([0.4, -0.3, 1.2])
    seq = static_hand_sequence(can_scene, transl=(0.25, 0.1, 1.0), global_orient=go, hand_pose=hp)
    sim = MujocoBackend.build(can_scene, seq, TrialConditions(), SimConfig())
    out = forward(rig, make_params(hp[None], go[None], np.array([[0.25, 0.1, 1.0]])))
    ids = [mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, rig_body_name(j)) for j in range(len(JOINT_NAMES))]
    assert min(ids) > 0
    assert np.abs(sim.data.xpos[ids] - out.joints[0]).max() < 1e-6
    assert np.abs(sim.data.xmat[ids].reshape(-1, 3, 3) - out.joint_transforms[0, :, :3, :3]).max() < 1e-5
    # held under gravity for 1 s: the weld keeps the wrist within 0.1 mm, the servos the fingers within 1 cm
    from photohoi_bench.sim.replay import step_targets

    targets, _ = step_targets(seq, rig, sim.hinge_names, SimConfig(settle_time=0.0))
    sim.step(targets)
    err = np.linalg.norm(sim.data.xpos[ids] - out.joints[0], axis=1)
    assert err[0] < 1e-4 and err.max() < 1e-2
    sim.close()


def test_left_hand_carry(can_scene):
    seq = scripted_grasp_and_carry(can_scene, "obj", TARGET, side="left")
    res = replay(can_scene, seq, conditions=TrialConditions(mass_factor=mass_factor_for("can")))
    assert res.first_event("lift_off") is not None and res.first_event("drop") is None
    assert np.linalg.norm(res.object_positions[-1] - TARGET) < FINAL_TOLERANCE_M


def test_replay_judges_the_sequence_hands_own_shape(can_scene):
    """A sequence that carries a fitted hand shape is simulated with that hand's bones, not the
    default rig's: the physics scene's rig is the shaped one, and its longer fingers reach farther."""
    from photohoi_bench.hand.rig import rig_for
    from photohoi_bench.hand.shape import HAND_SHAPE_NAMES
    from photohoi_bench.sim.scene_model import physics_scene

    seq = static_hand_sequence(can_scene)
    # a hand with 5 % longer finger segments (log-factors; the offsets and palm stay default)
    shape = np.array([0.05 if n.endswith("_length") and not n.startswith("palm") else 0.0 for n in HAND_SHAPE_NAMES])
    shaped = dataclasses.replace(seq, hand=dataclasses.replace(seq.hand, shape=shape))
    default_ps = physics_scene(can_scene, seq, TrialConditions(), SimConfig())
    shaped_ps = physics_scene(can_scene, shaped, TrialConditions(), SimConfig())
    assert default_ps.rig is default_rig("right")
    assert shaped_ps.rig is rig_for("right", 1.0, shaped.hand.shape)
    assert not np.allclose(shaped_ps.rig.tips, default_ps.rig.tips)
