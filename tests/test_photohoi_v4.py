"""photohoi-v4's additions (issue 19 part 3): the closure criterion, the synchronous closing,
the power placements, the opposition term; and the wrist head that reads the latent (part 2)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from photohoi_bench.hand import default_rig
from photohoi_bench.methods.photohoi.closure import closure, wrench_epsilon
from photohoi_bench.methods.photohoi.networks import GraspCVAE, NetConfig

SMALL = NetConfig(point_width=16, feature=32, contact_latent=4, grasp_latent=6, hidden=32)


def _sphere_contacts(directions):
    d = np.asarray(directions, dtype=np.float64)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return 0.03 * d, -d  # points on a 3 cm sphere, inward normals


def test_wrench_epsilon_separates_closure_from_one_sided_contacts():
    tetra = [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]
    eps_closed = wrench_epsilon(*_sphere_contacts(tetra))
    assert eps_closed > 0.05
    one_side = [[1, 0.1, 0], [1, -0.1, 0], [1, 0, 0.1], [1, 0, -0.1]]
    assert wrench_epsilon(*_sphere_contacts(one_side)) <= 0.0
    assert wrench_epsilon(*_sphere_contacts([[1, 0, 0]])) == -1.0
    # more friction can only enlarge the wrench space
    assert wrench_epsilon(*_sphere_contacts(tetra), friction=1.0) > eps_closed


def _box_planes(half):
    """One convex piece: a box of half extents ``half`` (scalar or (3,)) about the origin."""
    h = np.broadcast_to(np.asarray(half, dtype=np.float64), (3,))
    n = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)
    return [(n, np.repeat(h, 2))]


def test_closure_of_a_hand_far_from_the_object_has_no_contact():
    rig = default_rig()
    c = closure(rig, np.zeros((15, 3)), np.eye(3), np.array([1.0, 0.0, 0.0]), _box_planes(0.02))
    assert c.epsilon == -1.0 and c.digits == () and not c.opposed


def test_closure_finds_the_palm_on_a_box_it_rests_on():
    rig = default_rig()
    # the palm faces -y: a box whose +y face is 1 mm below the palm capsules' surface
    half = 0.02  # along y; wide in x and z so that no capsule ends over an edge
    t = np.array([-0.045, half + 0.012 + 0.001, 0.0])
    c = closure(rig, np.zeros((15, 3)), np.eye(3), t, _box_planes([0.2, half, 0.2]))
    assert "palm" in c.digits
    assert np.allclose(c.normals[:, 1], -1.0, atol=1e-3)  # inward normals of the +y face
    assert c.epsilon <= 0.0  # one face alone is no closure


def test_closing_schedule_makes_all_digits_touch_at_once():
    from photohoi_bench.hand.constants import FINGER_JOINTS
    from photohoi_bench.methods.motion import closing_schedule

    rng = np.random.default_rng(0)
    pre, closed = np.zeros((15, 3)), rng.uniform(0.2, 1.0, size=(15, 3))
    touch = {"thumb": 0.2, "index": 0.9, "middle": 0.5, "ring": 1.0, "pinky": 0.0}
    n, tt = 31, 0.7
    out = closing_schedule(pre, closed, touch, n, tt)
    assert np.allclose(out[0], pre) and np.allclose(out[-1], closed)
    u = np.linspace(0, 1, n)
    from photohoi_bench.hand.grasping import min_jerk

    k = int(np.argmin(np.abs(min_jerk(u) - tt)))
    for digit, joints in FINGER_JOINTS.items():
        rows = np.array(joints) - 1
        share = (out[k, rows] - pre[rows]) / (closed[rows] - pre[rows])
        assert np.allclose(share, touch[digit], atol=0.05), digit
        assert np.all(np.diff(out[:, rows], axis=0) >= -1e-12)  # closing never reopens


def test_power_placements_face_the_object_and_skip_what_cannot_be_wrapped():
    from photohoi_bench.methods.photohoi.method import power_placements

    rig = default_rig()
    corners = lambda hx, hy, h: np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (0.0, h)])
    up = (np.array([0.0, 0.0, 1.0]), 0.0)
    r, t = power_placements(rig, corners(0.03, 0.03, 0.12), up)
    assert len(r) == 4
    for ri, ti in zip(r, t):
        palm_normal = -ri[:, 1]
        assert abs(palm_normal[2]) < 1e-9  # a side grasp
        # the object's centre lies in front of the palm: its near face (3 cm off the centre) at the
        # palm capsules' surface (12 mm off the wrist's plane) plus a 1 mm gap
        assert (np.zeros(3) - ti) @ palm_normal == pytest.approx(0.03 + 0.012 + 0.001, abs=1e-3)
        assert ti[2] > 0.0
    r, _ = power_placements(rig, corners(0.03, 0.15, 0.12), up)  # 30 cm long along y: only along x
    assert len(r) == 2


def test_opposition_term_is_zero_when_the_object_lies_between_thumb_and_finger():
    from photohoi_bench.methods.photohoi.optimize import FINGER_PADS, THUMB_PADS, _addition_terms

    radius = 0.03
    depth = lambda v: v.norm(dim=-1) - radius  # a sphere's SDF
    nt, nf = len(THUMB_PADS), len(FINGER_PADS)

    def anchors(thumb_x):
        a = torch.zeros(1, nt + nf + 1, 3)
        a[0, :nt, 0] = thumb_x
        a[0, nt:nt + nf, 0] = radius
        a[0, -1] = torch.tensor([0.0, radius + 0.02, 0.0])
        return a

    flag = torch.ones(1)
    held = _addition_terms(anchors(-radius), depth, flag)
    assert float(held["opp"]) < 1e-6
    loose = _addition_terms(anchors(-radius - 0.02), depth, flag)
    assert float(loose["opp"]) > 1.0
    assert float(held["palm"]) > 1.0  # palm 2 cm off
    assert float(_addition_terms(anchors(-radius), depth, torch.zeros(1))["palm"]) == 0.0


def test_wrist_latent_head_reads_z_and_needs_the_true_wrist_to_train():
    torch.manual_seed(0)
    net = GraspCVAE(replace(SMALL, wrist_latent=True))
    p = torch.randn(2, 32, 3) * 0.04
    n = torch.nn.functional.normalize(torch.randn(2, 32, 3), dim=-1)
    c = torch.rand(2, 32)
    y = net.encode(p, n, c)
    _, t1 = net.wrist_pose(y, p, c, torch.zeros(2, SMALL.grasp_latent))
    _, t2 = net.wrist_pose(y, p, c, torch.ones(2, SMALL.grasp_latent))
    assert not torch.allclose(t1, t2)
    with pytest.raises(ValueError, match="true wrist"):
        net(p, n, c, torch.zeros(2, 45))
    out = net(p, n, c, torch.zeros(2, 45), (torch.tensor([[1.0, 0, 0, 0, 1, 0]] * 2), torch.zeros(2, 3)))
    assert out["wrist_t"].shape == (2, 3)
    # the shipped design stays loadable: a head of y alone ignores z
    plain = GraspCVAE(SMALL)
    ya = plain.encode(p, n, c)
    assert torch.allclose(plain.wrist_pose(ya, p, c, torch.zeros(2, 6))[1], plain.wrist_pose(ya, p, c, torch.ones(2, 6))[1])


def test_photohoi_v4_is_registered_on_v3s_weights():
    from photohoi_bench.methods.registry import METHODS

    m = METHODS.get("photohoi-v4")()
    assert m.name == "photohoi-v4" and m.weights.endswith("photohoi-v3.npz")
    assert m.optim.w_opp > 0 and m.optim.w_palm > 0 and m.motion.synchronous_close and m.motion.preshape_fraction == 0.0


def test_next_training_recipe_runs_and_reports_the_best_of_draws_wrist():
    from test_photohoi import TINY, _toy_set

    from photohoi_bench.training.photohoi import BEST_OF, train_priors

    cfg = replace(TINY, contact_pretrain_steps=20, contact_finetune_steps=20, grasp_steps=40, decoded_contact_share=1.0,
                  net=replace(TINY.net, wrist_latent=True))
    contact, grasp, report = train_priors("toy", cfg, data=_toy_set())
    assert grasp.wrist_latent
    fit = report["training_fit"]
    best = fit[f"wrist_translation_error_best_of_{BEST_OF}_mm"]
    assert np.isfinite(best) and best > 0
    assert report["config"]["decoded_contact_share"] == 1.0 and report["config"]["net"]["wrist_latent"] is True


def test_best_of_draws_equals_the_mode_for_a_head_that_ignores_z():
    from test_photohoi import SMALL as TEST_NET, TINY, _toy_set

    from photohoi_bench.methods.photohoi.networks import ContactCVAE
    from photohoi_bench.training.photohoi import BEST_OF, validation_figures

    torch.manual_seed(0)
    f = validation_figures(default_rig(), ContactCVAE(TEST_NET), GraspCVAE(TEST_NET), _toy_set(), TINY, False)
    assert f[f"wrist_translation_error_best_of_{BEST_OF}_mm"] == pytest.approx(f["wrist_translation_error_mm"], rel=1e-5)


def test_v4_ablations_switch_off_one_part_each():
    """The paper's three ablations at photohoi-v4: each synthesises deterministically, optimises
    in the space its variant names, and changes the grasp v4 chooses (same scene, task, seed)."""
    from photohoi_bench.methods.contract import get_method
    from photohoi_bench.parse import parse_instruction
    from photohoi_bench.plan.planner import plan_task
    from photohoi_bench.recover.scene_files import load_scene

    scene = load_scene("kitchen-01")
    task = parse_instruction(scene.instructions[0].text, scene)
    traj = plan_task(scene, task).trajectory
    full = get_method("photohoi-v4").synthesize(scene, task, traj, seed=3)
    assert full.metadata["mode"] == "latent"
    for name, mode in (("photohoi-v4-no-contact-prior", "latent"), ("photohoi-v4-no-hand-prior", "direct"),
                       ("photohoi-v4-no-latent-opt", "direct")):
        m = get_method(name)
        assert m.weights == get_method("photohoi-v4").weights and m.optim == get_method("photohoi-v4").optim
        a = m.synthesize(scene, task, traj, seed=3)
        b = m.synthesize(scene, task, traj, seed=3)
        assert np.array_equal(a.hand.hand_pose, b.hand.hand_pose) and np.array_equal(a.hand.transl, b.hand.transl)
        assert a.metadata["mode"] == mode and a.method == name
        assert not (np.array_equal(a.hand.hand_pose, full.hand.hand_pose) and np.array_equal(a.hand.transl, full.hand.transl))
