"""photohoi-v5's additions (issue 19 part 3, "the hand must not block the placement"): the release
and retreat planned against the scene, and the open hand at the grasp checked for feasibility."""

from __future__ import annotations

import numpy as np

from photohoi_bench.hand import default_rig
from photohoi_bench.hand.grasping import HullBounds
from photohoi_bench.methods.motion import MotionConfig, capsule_clearance, plan_release
from photohoi_bench.hand.grasping import posed_capsules


def _box_planes(lo, hi):
    """Halfspaces (normals (6, 3), offsets (6,)) of an axis-aligned box, as one hull."""
    n = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)
    off = np.array([hi[0], -lo[0], hi[1], -lo[1], hi[2], -lo[2]], dtype=np.float64)
    return [(n, off)]


def _obstacles(planes):
    return planes, HullBounds(np.zeros((len(planes), 3)), np.full(len(planes), np.inf), np.zeros(len(planes)))


NONE = ([], HullBounds(np.zeros((0, 3)), np.zeros(0), np.zeros(0)))
CONFIG = MotionConfig(preshape_fraction=0.0, plan_release=True)
CLOSED = np.zeros((15, 3))
CLOSED[:, 2] = 0.8  # every finger bent


def _unplanned_move(wrist_r, config):
    normal = -wrist_r[:, 1]
    return -config.retreat_distance * normal + np.array([0.0, 0.0, config.retreat_lift])


def test_a_clear_release_is_the_unplanned_one():
    rig = default_rig()
    wrist_r, wrist_t = np.eye(3), np.array([0.0, 0.0, 0.3])
    frac, move, info = plan_release(rig, CLOSED, wrist_r, wrist_t, NONE, NONE, 12, 18, CONFIG)
    assert frac == CONFIG.preshape_fraction
    assert np.allclose(move, _unplanned_move(wrist_r, CONFIG))
    assert info["release_candidates_tried"] == 1 and info["release_colliding_frames"] == 0


def test_the_retreat_leaves_another_way_around_a_neighbour():
    """A box right where the unplanned retreat goes: the planned one avoids it, and the hand
    along it is clear of the box at every frame."""
    rig = default_rig()
    wrist_r, wrist_t = np.eye(3), np.array([0.0, 0.0, 0.3])
    move0 = _unplanned_move(wrist_r, CONFIG)
    centre = wrist_t + move0
    planes = _box_planes(centre - 0.03, centre + 0.03)
    obstacles = _obstacles(planes)
    n_ret = 18
    pts = np.repeat(posed_capsules(rig, (CLOSED * CONFIG.preshape_fraction)[None]), n_ret, 0)
    rots = np.repeat(wrist_r[None], n_ret, 0)
    s = np.linspace(0.0, 1.0, n_ret)[:, None]
    assert capsule_clearance(rig, pts, rots, wrist_t + s * move0, *obstacles).min() < -CONFIG.clearance
    frac, move, info = plan_release(rig, CLOSED, wrist_r, wrist_t, obstacles, NONE, 12, n_ret, CONFIG)
    assert info["release_colliding_frames"] == 0 and info["release_candidates_tried"] > 1
    assert not np.allclose(move, move0)
    pts = np.repeat(posed_capsules(rig, (CLOSED * frac)[None]), n_ret, 0)
    assert capsule_clearance(rig, pts, rots, wrist_t + s * move, *obstacles).min() >= -CONFIG.clearance


def test_photohoi_v5_is_v4_with_the_release_planned():
    from photohoi_bench.methods.registry import METHODS

    v4, v5 = METHODS.get("photohoi-v4")(), METHODS.get("photohoi-v5")()
    assert v5.name == "photohoi-v5" and v5.weights == v4.weights and v5.optim == v4.optim
    assert v5.motion.plan_release and not v4.motion.plan_release and v5.open_hand_at_grasp and not v4.open_hand_at_grasp
    from dataclasses import replace

    assert replace(v5.motion, plan_release=False, surface_tolerance=None) == v4.motion
    assert v5.motion.surface_tolerance is not None and v4.motion.surface_tolerance is None


def test_a_digit_that_would_pass_through_the_object_stops_on_its_surface():
    """A 1 cm cube where the index fingertip passes halfway through its closure, clear of the
    finger at both ends: the index stops before the cube, within the tolerance; a grasp whose
    closure stays clear (the cube moved away) keeps its closed pose exactly."""
    from photohoi_bench.hand.constants import FINGER_JOINTS
    from photohoi_bench.hand.grasping import _radii, hull_sdf
    from photohoi_bench.methods.motion import stop_on_surface

    rig = default_rig()
    pre, closed = np.zeros((15, 3)), np.zeros((15, 3))
    rows = np.array(FINGER_JOINTS["index"]) - 1
    closed[rows, 2] = 1.2
    tip = int(max(i for i, c in enumerate(rig.capsules) if c.joint == FINGER_JOINTS["index"][-1]))
    centre = posed_capsules(rig, (0.5 * closed)[None])[0, tip, -1]  # the fingertip halfway
    planes = _box_planes(centre - 0.005, centre + 0.005)
    wrist_r, wrist_t, tol = np.eye(3), np.zeros(3), 0.004
    cap_joint = np.array([c.joint for c in rig.capsules])
    mask = np.isin(cap_joint, FINGER_JOINTS["index"])
    radii = _radii(rig)

    def depth(euler):
        pts = posed_capsules(rig, euler[None])[0][mask]
        return -(hull_sdf(pts.reshape(-1, 3), planes).reshape(mask.sum(), -1).min(1) - radii[mask]).min()

    assert depth(pre) < 0 and depth(closed) < 0 and depth(0.5 * closed) > tol  # clear at both ends only
    out, kept = stop_on_surface(rig, pre, closed, wrist_r, wrist_t, planes, tol)
    assert 0.0 < kept["index"] < 0.5 and depth(out) <= tol
    assert all(kept[d] == 1.0 for d in ("thumb", "ring", "pinky"))
    away = _box_planes(centre + 0.2, centre + 0.21)
    same, kept = stop_on_surface(rig, pre, closed, wrist_r, wrist_t, away, tol)
    assert np.array_equal(same, closed) and set(kept.values()) == {1.0}
