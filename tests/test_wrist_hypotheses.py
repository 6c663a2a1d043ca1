"""The grasp prior's multi-hypothesis wrist head (NetConfig.wrist_hypotheses) and the synthetic
wrist-head diagnostic (training.wrist_diagnosis.synthetic_set)."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from photohoi_bench.methods.photohoi.networks import POINT_SCALE, GraspCVAE, NetConfig, contact_weights, rot6d_to_matrix

SMALL = NetConfig(point_width=16, feature=16, contact_latent=4, grasp_latent=6, hidden=32)


def _inputs(b=3, m=40, seed=0):
    g = torch.Generator().manual_seed(seed)
    p = torch.randn(b, m, 3, generator=g) * 0.04
    n = torch.nn.functional.normalize(torch.randn(b, m, 3, generator=g), dim=-1)
    return p, n, torch.rand(b, m, generator=g)


def test_single_head_gives_the_wrists_of_the_shipped_expressions_bit_for_bit():
    """H = 1 (every shipped weights file): wrist_pose is the old head's value exactly, so
    photohoi-v1..v8 synthesise as before."""
    from photohoi_bench.methods.photohoi.method import V3_WEIGHTS
    from photohoi_bench.methods.photohoi.weights_io import load_weights

    _, net, _ = load_weights(V3_WEIGHTS)
    assert net.hypotheses == 1
    p, n, c = _inputs()
    with torch.no_grad():
        y = net.encode(p, n, c)
        r, t = net.wrist_pose(y, p, c)
        out = net.wrist(y)
        r_old = rot6d_to_matrix(out[:, :6])
        t_old = torch.einsum("bm,bmj->bj", contact_weights(c), p) + torch.einsum("bij,bj->bi", r_old, out[:, 6:]) * POINT_SCALE
        rs, ts = net.wrist_poses(y, p, c)
    assert torch.equal(r, r_old) and torch.equal(t, t_old)
    assert rs.shape == (3, 1, 3, 3) and torch.equal(rs[:, 0], r) and torch.equal(ts[:, 0], t)


def test_a_head_of_h_wrists_returns_h_distinct_rotations():
    torch.manual_seed(0)
    net = GraspCVAE(replace(SMALL, wrist_hypotheses=3))
    p, n, c = _inputs()
    with torch.no_grad():
        y = net.encode(p, n, c)
        r, t = net.wrist_poses(y, p, c)
        out = net(p, n, c, torch.zeros(3, 45))
    assert r.shape == (3, 3, 3, 3) and t.shape == (3, 3, 3)
    eye = torch.eye(3).expand(3, 3, 3, 3)
    assert torch.allclose(r.transpose(-1, -2) @ r, eye, atol=1e-5)
    assert not torch.allclose(r[:, 0], r[:, 1])
    assert torch.equal(out["wrist_r_all"], r) and torch.equal(out["wrist_r"], r[:, 0])
    with pytest.raises(ValueError, match="wrist_hypotheses"):
        GraspCVAE(replace(SMALL, wrist_hypotheses=0))


def test_winner_takes_all_loss_is_the_best_hypothesis_plus_a_share_of_the_mean():
    from photohoi_bench.training.photohoi import TrainConfig, _wrist_errors, _wrist_wta

    g = torch.Generator().manual_seed(1)
    truth_r = rot6d_to_matrix(torch.randn(2, 6, generator=g))
    truth_t = torch.randn(2, 3, generator=g) * 0.05
    wrong_r = rot6d_to_matrix(torch.randn(2, 6, generator=g))
    b = {"wrist_r": truth_r, "wrist_t": truth_t}
    # item 0: hypothesis 1 is the truth; item 1: hypothesis 0 is
    r = torch.stack([torch.stack([wrong_r[0], truth_r[0]]), torch.stack([truth_r[1], wrong_r[1]])])
    t = torch.stack([torch.stack([truth_t[0] + 0.03, truth_t[0]]), torch.stack([truth_t[1], truth_t[1] - 0.03])])
    kp = torch.randn(2, 21, 3, generator=g) * 0.05
    c = TrainConfig()
    loss, best = _wrist_wta(r, t, b, kp, c)
    for v in best.values():
        assert float(v) == pytest.approx(0.0, abs=1e-9)  # each item's winner is its exact hypothesis
    e = _wrist_errors(r, t, b, kp)
    per = c.w_rot * e["rot"] + c.w_transl * e["transl"] + c.w_hand_object * e["hand_object"]
    assert float(per[0, 0]) > 1.0 and float(per[1, 1]) > 1.0
    assert float(loss) == pytest.approx(c.wta_mean_weight * float(per.mean(1).mean()), rel=1e-5)


def test_training_a_multi_hypothesis_head_reports_its_best_hypothesis():
    from test_photohoi import TINY, _toy_set

    from photohoi_bench.training.photohoi import train_priors

    cfg = replace(TINY, contact_pretrain_steps=5, contact_finetune_steps=5, grasp_steps=30,
                  net=replace(TINY.net, wrist_hypotheses=2))
    _, grasp, report = train_priors("toy", cfg, data=_toy_set())
    assert grasp.hypotheses == 2 and report["config"]["net"]["wrist_hypotheses"] == 2
    fit = report["training_fit"]
    for k in ("wrist_translation_error_best_of_2_hypotheses_mm", "wrist_rotation_error_best_of_2_hypotheses_deg"):
        assert np.isfinite(fit[k]) and fit[k] > 0


def test_synthetic_wrists_face_their_patch_and_two_sided_maps_hold_the_opposite_patch():
    from photohoi_bench.training.wrist_diagnosis import synthetic_set

    for two in (False, True):
        s = synthetic_set(shapes=3, per_shape=3, two_sided=two, seed=2)
        assert s.num_grasps == 9 and s.val[0] and not s.val[1]
        for g in range(s.num_grasps):
            r = s.wrist_r[g].astype(np.float64)
            assert np.allclose(r.T @ r, np.eye(3), atol=1e-5) and np.linalg.det(r) > 0
            on = s.contact[g] > 0.5
            cos = s.normals[s.shape[g]][on] @ r[:, 1]  # the wrist's y axis is the drawn patch's normal
            assert on.any() and cos.max() > 0.99
            assert (cos.min() < -0.5) == two  # the opposite patch's normals face the other way


def test_photohoi_v4_optimises_a_candidate_per_map_hypothesis_and_draw(tmp_path):
    """Weights with a head of H wrists: v4's candidate generation starts from every hypothesis
    of every map (H x the head rows of a single head), the single head's rows unchanged in order."""
    from photohoi_bench.methods.photohoi.method import V4_CONTACT_MAPS, V4_LATENTS, PhotoHOIV4
    from photohoi_bench.methods.photohoi.networks import ContactCVAE
    from photohoi_bench.methods.photohoi.weights_io import save_weights

    up = (np.array([0.0, 0.0, 1.0]), 0.0)
    torch.manual_seed(0)
    net = replace(SMALL, wrist_hypotheses=2)
    path = tmp_path / "two-wrists.npz"
    save_weights(path, ContactCVAE(net), GraspCVAE(net), net, {"mean_theta": [0.0] * 45})
    two = PhotoHOIV4(weights=path).candidates_in_object_frame("can", {}, 1.0, "place", up, 4)
    heads = int((two["kind"] == "head").sum())
    assert heads == V4_CONTACT_MAPS * 2 * V4_LATENTS
    assert len(two["euler"]) == len(two["kind"]) and np.isfinite(two["wrist_t"]).all()
