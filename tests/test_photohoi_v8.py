"""photohoi-v8's addition (issue 19: SP): a palm wrap's digits stop on the hand itself as well as
on the object, so that no fingertip curls through the palm and the thumb not through the fingers;
elsewhere v8 is v7."""

from __future__ import annotations

import numpy as np
import pytest

from photohoi_bench.hand import default_rig, make_params
from photohoi_bench.hand.collision import self_penetration
from photohoi_bench.hand.params import euler_to_hand_pose
from photohoi_bench.methods.photohoi.method import PhotoHOIV7, PhotoHOIV8, object_inputs, palm_wraps, power_placements, scaled_hull_vertices

UP = (np.array([0.0, 0.0, 1.0]), 0.0)


def _deepest_self_overlap_mm(rig, euler: np.ndarray) -> np.ndarray:
    """(K,) the SP measure's per-frame figure of K grasps: the deepest capsule-pair overlap, mm."""
    return 1e3 * self_penetration(rig, make_params(hand_pose=euler_to_hand_pose(rig, euler))).max(1)


def _wraps(object_id: str, self_contact: bool) -> np.ndarray:
    rig = default_rig("right")
    _, _, planes = object_inputs(object_id, (), 1.0)
    r, t = power_placements(rig, scaled_hull_vertices(object_id, (), 1.0), UP)
    assert len(r) > 0
    return palm_wraps(rig, r, t, planes, self_contact=self_contact)


@pytest.mark.parametrize("object_id", ["block", "banana"])
def test_self_contact_wraps_do_not_pass_through_the_hand(object_id):
    """v7's closing curls a digit that misses the object through the palm or the fingers; with
    self_contact no digit goes past touching the hand (the closing scan's step, 1/120 of the bend
    range, is the tolerance)."""
    rig = default_rig("right")
    old, new = _wraps(object_id, False), _wraps(object_id, True)
    sp_old, sp_new = _deepest_self_overlap_mm(rig, old), _deepest_self_overlap_mm(rig, new)
    assert sp_old.max() > 5.0  # the fault exists on these objects
    assert sp_new.max() < 2.0
    # the digits still close: no wrap is left open
    assert (new[..., 2].sum((1,)) > 0.5).all()
    # a finger's knuckle (MCP, closed first) stops no later than v7's; a distal joint may bend further
    mcp = np.array([1, 4, 7, 10]) - 1
    assert (new[:, mcp, 2] <= old[:, mcp, 2] + 1e-12).all()


def test_self_contact_off_is_the_old_closing():
    from photohoi_bench.hand.grasping import close_fingers

    rig = default_rig("right")
    _, _, planes = object_inputs("can", (), 1.0)
    r, t = power_placements(rig, scaled_hull_vertices("can", (), 1.0), UP)
    assert np.array_equal(close_fingers(rig, r[0], t[0], planes), close_fingers(rig, r[0], t[0], planes, self_contact=False))


def test_v8_is_v7_where_nothing_can_be_wrapped():
    args = ("tray", {}, 1.0, "place", UP, 4)
    a, b = PhotoHOIV7().grasp_in_object_frame(*args), PhotoHOIV8().grasp_in_object_frame(*args)
    assert a[3]["power_placements"] == 0
    assert all(np.array_equal(x, y) for x, y in zip(a[:3], b[:3])) and a[3] == b[3]


def test_v8_changes_only_the_wraps():
    """On a block the priors' candidates are v7's bit for bit; only the wraps' articulation differs."""
    from photohoi_bench.methods.registry import METHODS

    args = ("block", {}, 1.0, "place", UP, 4)
    a, b = PhotoHOIV7().candidates_in_object_frame(*args), PhotoHOIV8().candidates_in_object_frame(*args)
    assert list(a["kind"]) == list(b["kind"]) and "wrap" in set(a["kind"])
    prior = a["kind"] != "wrap"
    for key in ("euler", "wrist_r", "wrist_t", "depth"):
        assert np.array_equal(a[key][prior], b[key][prior]), key
    assert np.array_equal(a["wrist_r"], b["wrist_r"]) and np.array_equal(a["wrist_t"], b["wrist_t"])
    assert not np.array_equal(a["euler"][~prior], b["euler"][~prior])
    assert METHODS.metadata("photohoi-v7")["superseded_by"] == "photohoi-v8"


V8_ABLATIONS = {"photohoi-v8-no-contact-prior": "photohoi-v7-no-contact-prior",
                "photohoi-v8-no-hand-prior": "photohoi-v7-no-hand-prior",
                "photohoi-v8-no-latent-opt": "photohoi-v7-no-latent-opt"}


def test_v8_ablations_are_v7s_with_the_self_contact_wraps_and_supersede_them():
    from photohoi_bench.methods.registry import METHODS, current_methods

    v8 = METHODS.get("photohoi-v8")()
    for name, old in V8_ABLATIONS.items():
        a, b = METHODS.get(old)(), METHODS.get(name)()
        assert METHODS.metadata(old)["superseded_by"] == name and name in current_methods()
        assert b.variant == a.variant != v8.variant
        assert (b.weights, b.optim, b.motion, b.multistarts) == (v8.weights, v8.optim, v8.motion, v8.multistarts)
        assert not a.wrap_self_contact and b.wrap_self_contact


def test_v8_ablation_changes_only_the_wraps_of_v7s():
    """On a block the no-contact-prior ablation's prior candidates are v7's ablation's bit for bit;
    its wraps stop on the hand."""
    from photohoi_bench.methods.registry import METHODS

    args = ("block", {}, 1.0, "place", UP, 4)
    a = METHODS.get("photohoi-v7-no-contact-prior")().candidates_in_object_frame(*args)
    b = METHODS.get("photohoi-v8-no-contact-prior")().candidates_in_object_frame(*args)
    assert list(a["kind"]) == list(b["kind"]) and "wrap" in set(a["kind"])
    prior = a["kind"] != "wrap"
    assert np.array_equal(a["euler"][prior], b["euler"][prior])
    rig = default_rig("right")
    assert _deepest_self_overlap_mm(rig, b["euler"][~prior]).max() < 2.0

