"""photohoi-v7's addition (issue 19 part 3): where nothing can be wrapped, wrists spread round the
object start the latent optimisation beside the wrist head's; elsewhere v7 is v6."""

from __future__ import annotations

import numpy as np
import pytest

from photohoi_bench.methods.photohoi.method import (
    PALM_POINT, V7_ELEVATION_DEG, V7_MIN_HEIGHT_M, V7_MULTISTARTS, PhotoHOIV6, PhotoHOIV7, multistart_wrists,
)

UP = (np.array([0.0, 0.0, 1.0]), 0.0)


def _tilted_support():
    """A support whose normal is not the object's z (an object lying on its side), offset -2 cm."""
    n = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
    return n, -0.02


@pytest.mark.parametrize("support", [UP, _tilted_support()], ids=["upright", "tilted"])
def test_multistart_wrists_face_the_object_from_above_the_horizon(support):
    rng = np.random.default_rng(3)
    box = np.array([[x, y, z] for x in (-0.04, 0.04) for y in (-0.02, 0.02) for z in (-0.02, 0.02)])
    r, t = multistart_wrists(box, support, 50, rng)
    assert r.shape == (50, 3, 3) and t.shape == (50, 3)
    assert np.allclose(np.einsum("kji,kjl->kil", r, r), np.eye(3), atol=1e-9) and np.allclose(np.linalg.det(r), 1.0)
    normal = np.asarray(support[0]) / np.linalg.norm(support[0])
    palm = np.einsum("kij,j->ki", r, PALM_POINT) + t
    centre = 0.5 * (box.min(0) + box.max(0))
    facing = -r[:, :, 1]  # the palm's normal (hand -y)
    to_centre = (centre - palm) / np.linalg.norm(centre - palm, axis=1, keepdims=True)
    # the palm faces the object's centre, from no lower than the horizon and no higher than the bound
    elevation = np.degrees(np.arcsin(np.clip(-facing @ normal, -1, 1)))
    assert (elevation >= V7_ELEVATION_DEG[0] - 1e-6).all() and (elevation <= V7_ELEVATION_DEG[1] + 1e-6).all()
    # raised palms (V7_MIN_HEIGHT_M) look past the centre; all others at it
    height = palm @ normal - support[1]
    assert (height >= V7_MIN_HEIGHT_M - 1e-9).all()
    at_centre = np.einsum("ki,ki->k", facing, to_centre) > 0.999
    assert at_centre.sum() >= 25
    # outside the box along the approach: the palm is off the object
    assert (np.einsum("ki,ki->k", palm - centre, -facing) > 0.02).all()
    # spread: every quadrant of azimuth is used
    az = np.arctan2(*(-facing @ np.linalg.svd(np.eye(3) - np.outer(normal, normal))[0][:, :2]).T[::-1])
    assert len(np.unique(np.floor((az + np.pi) / (np.pi / 2)))) == 4


def test_v7_is_v6_with_more_starts():
    from photohoi_bench.methods.registry import METHODS

    v6, v7 = METHODS.get("photohoi-v6")(), METHODS.get("photohoi-v7")()
    assert (v7.weights, v7.optim, v7.motion, v7.palm_wraps) == (v6.weights, v6.optim, v6.motion, v6.palm_wraps)
    assert v6.multistarts == 0 and v7.multistarts == V7_MULTISTARTS


def test_v7_on_a_tray_is_v6s_candidates_and_the_starts():
    """A tray has no power placement: v6's candidates first, bit for bit, then the optimised starts."""
    args = ("tray", {}, 1.0, "place", UP, 4)
    a, b = PhotoHOIV6().candidates_in_object_frame(*args), PhotoHOIV7().candidates_in_object_frame(*args)
    assert a["power_placements"] == 0 and "wrap" not in set(a["kind"])
    k = len(a["euler"])
    assert len(b["euler"]) == k + V7_MULTISTARTS and list(b["kind"][k:]) == ["start"] * V7_MULTISTARTS
    for key in ("euler", "wrist_r", "wrist_t", "energies", "depth"):
        assert np.array_equal(b[key][:k], a[key][:k]), key
    assert np.isfinite(b["energies"][k:]).all()  # the starts are optimised
    # distinct grasps round the tray, none of them one of v6's
    ends = np.round(b["wrist_t"][k:], 3)
    assert len(np.unique(ends, axis=0)) == V7_MULTISTARTS
    assert not any(np.allclose(e, t, atol=1e-3) for e in b["wrist_t"][k:] for t in a["wrist_t"])


def test_v7_is_v6_where_a_wrap_exists():
    """The can has power placements: v7's grasp is v6's, bit for bit."""
    args = ("can", {}, 1.0, "place", UP, 4)
    a, b = PhotoHOIV6().grasp_in_object_frame(*args), PhotoHOIV7().grasp_in_object_frame(*args)
    assert a[3]["power_placements"] > 0
    assert all(np.array_equal(x, y) for x, y in zip(a[:3], b[:3])) and a[3] == b[3]


def test_the_placement_census_finds_where_v7_can_differ():
    """The census script's P per trial: the can has 4 placements, the tray none (v7 adds starts)."""
    from photohoi_bench.methods.photohoi.placements import placement_census

    assert placement_census(("can", "tray"), 1) == {"real-photo-v1/can/000": 4, "real-photo-v1/tray/000": 0}


ABLATIONS = {"photohoi-v7-no-contact-prior": "photohoi-v6-no-contact-prior",
             "photohoi-v7-no-hand-prior": "photohoi-v6-no-hand-prior",
             "photohoi-v7-no-latent-opt": "photohoi-v6-no-latent-opt"}


def test_v7_ablations_are_v6s_with_the_starts_and_supersede_them():
    from photohoi_bench.methods.registry import METHODS

    v7 = METHODS.get("photohoi-v7")()
    for name, old in ABLATIONS.items():
        a, b = METHODS.get(old)(), METHODS.get(name)()
        assert METHODS.metadata(old)["superseded_by"] == name
        assert METHODS.metadata(name)["superseded_by"] == name.replace("-v7-", "-v8-")  # test_photohoi_v8.py
        assert b.variant == a.variant != v7.variant
        assert (b.weights, b.optim, b.motion, b.palm_wraps) == (v7.weights, v7.optim, v7.motion, v7.palm_wraps)
        assert a.multistarts == 0 and b.multistarts == V7_MULTISTARTS


@pytest.mark.parametrize("name", ["photohoi-v7-no-contact-prior", "photohoi-v7-no-hand-prior"])
def test_v7_ablation_on_a_tray_adds_the_starts_to_v6s_ablation(name):
    """The switch acts on the starts too: without the grasp prior they begin at the mean articulation."""
    from photohoi_bench.methods.registry import METHODS

    args = ("tray", {}, 1.0, "place", UP, 4)
    a = METHODS.get(ABLATIONS[name])().candidates_in_object_frame(*args)
    b = METHODS.get(name)().candidates_in_object_frame(*args)
    k = len(a["euler"])
    assert len(b["euler"]) == k + V7_MULTISTARTS and list(b["kind"][k:]) == ["start"] * V7_MULTISTARTS
    for key in ("euler", "wrist_r", "wrist_t", "energies"):
        assert np.array_equal(b[key][:k], a[key][:k]), key
    full = PhotoHOIV7().candidates_in_object_frame(*args)
    # the starts are optimised under the ablation, not copied from v7
    assert not np.array_equal(b["euler"][k:], full["euler"][k:])
