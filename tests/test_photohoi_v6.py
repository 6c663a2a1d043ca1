"""photohoi-v6's addition (issue 19 part 3, "a grasp the physics can keep"): geometric palm wraps
among the candidates, ranked first where they pass v5's tests; v5's candidates otherwise."""

from __future__ import annotations

import numpy as np
import pytest

from photohoi_bench.hand import default_rig
from photohoi_bench.methods.photohoi.closure import closures
from photohoi_bench.methods.photohoi.method import (
    PENETRATION_BUCKET_M, V4_MAX_PENETRATION_M, PhotoHOIV5, PhotoHOIV6, object_inputs, palm_wraps, power_placements,
    select_candidate,
)
from photohoi_bench.methods.motion import canonical_hulls

UP = (np.array([0.0, 0.0, 1.0]), 0.0)


def _placements(object_id: str):
    rig = default_rig()
    verts, _ = canonical_hulls(object_id, ())
    r, t = power_placements(rig, np.vstack(verts), UP)
    return rig, r, t, object_inputs(object_id, (), 1.0)[2]


def test_a_palm_wrap_holds_the_can_with_palm_thumb_and_fingers():
    """At each of the can's power placements the wrap touches with the palm, the thumb and at
    least three fingers, is force closure by the method's own criterion, and sinks no deeper
    than the selection tolerates."""
    from photohoi_bench.methods.motion import hand_clearance

    rig, r, t, planes = _placements("can")
    assert len(r) == 4
    wraps = palm_wraps(rig, r, t, planes)
    assert wraps.shape == (4, 15, 3)
    for c in closures(rig, wraps, r, t, planes):
        assert {"palm", "thumb"} <= set(c.digits) and len(set(c.digits) - {"palm", "thumb"}) >= 3, c.digits
        assert c.epsilon > 0.0
    assert (-hand_clearance(rig, wraps, r, t, planes) <= V4_MAX_PENETRATION_M).all()
    # the open hand at the same placements touches with the palm (and thumb base) only and is no
    # closure: the closing makes the grasp
    for c in closures(rig, np.zeros_like(wraps), r, t, planes):
        assert not set(c.digits) & {"index", "middle", "ring", "pinky"} and c.epsilon <= 0.0


def test_v6_is_v5_with_palm_wraps():
    from photohoi_bench.methods.registry import METHODS

    v5, v6 = METHODS.get("photohoi-v5")(), METHODS.get("photohoi-v6")()
    assert (v6.weights, v6.optim, v6.motion, v6.open_hand_at_grasp) == (v5.weights, v5.optim, v5.motion, v5.open_hand_at_grasp)
    assert v6.palm_wraps and not v5.palm_wraps
    for name in ("photohoi-v6-no-contact-prior", "photohoi-v6-no-hand-prior", "photohoi-v6-no-latent-opt"):
        m = METHODS.get(name)()
        assert m.palm_wraps and m.motion == v6.motion and m.variant != v6.variant


@pytest.fixture(scope="module")
def can_candidates():
    """v5's and v6's candidates for a can on a table (one seed)."""
    args = ("can", {}, 1.0, "place", UP, 4)
    return PhotoHOIV5().candidates_in_object_frame(*args), PhotoHOIV6().candidates_in_object_frame(*args)


def test_v6_candidates_are_v5s_and_one_wrap_per_power_placement(can_candidates):
    a, b = can_candidates
    k = len(a["euler"])
    assert len(b["euler"]) == k + a["power_placements"] == k + 4
    for key in ("euler", "wrist_r", "wrist_t", "energies", "depth"):
        assert np.array_equal(b[key][:k], a[key][:k]), key
    assert list(b["kind"][k:]) == ["wrap"] * 4 and "wrap" not in set(a["kind"])
    assert np.isnan(b["energies"][k:]).all()
    assert [c.epsilon for c in b["closures"][:k]] == [c.epsilon for c in a["closures"]]


def test_v6_picks_a_feasible_wrap_and_falls_back_to_v5s_choice(can_candidates):
    """With every candidate feasible v6 takes a wrap (v5 never sees one); where the path test
    rejects every wrap, or they are all too deep, v6 takes the candidate v5 takes."""
    a, b = can_candidates
    k = len(a["euler"])
    every = np.ones(len(b["euler"]), bool)
    assert b["kind"][select_candidate(b, every, prefer_wraps=True)] == "wrap"
    v5_choice = select_candidate(a, every[:k])
    assert a["kind"][v5_choice] != "wrap" and select_candidate(b, every, prefer_wraps=False) in range(len(every))
    no_wrap = np.arange(len(every)) < k
    assert select_candidate(b, no_wrap, prefer_wraps=True) == v5_choice
    deep = dict(b, depth=np.concatenate([b["depth"][:k], np.full(len(every) - k, 0.05)]))
    # v5's choice is shallower than wraps sunk 5 cm deep: depth ranks before the wrap preference
    assert a["depth"][v5_choice] < 0.05 - PENETRATION_BUCKET_M
    assert select_candidate(deep, every, prefer_wraps=True) == v5_choice


def test_v6_is_v5_where_nothing_can_be_wrapped():
    """A 20 cm bin has no power placement: v6's grasp is v5's, bit for bit."""
    args = ("bin", {}, 1.0, "place", UP, 4)
    a, b = PhotoHOIV5().grasp_in_object_frame(*args), PhotoHOIV6().grasp_in_object_frame(*args)
    assert b[3]["power_placements"] == 0
    assert all(np.array_equal(x, y) for x, y in zip(a[:3], b[:3])) and a[3] == b[3]
