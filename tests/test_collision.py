"""Convex-set collision, distance and penetration depth against analytic cases and an oracle."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from photohoi_bench.core.errors import MeshError
from photohoi_bench.geometry.collision import (
    CollisionWorld,
    ConvexSet,
    convex_pair_depth,
    distance,
    in_collision,
    penetration_depth,
)


def pose(t=(0.0, 0.0, 0.0), rot: np.ndarray | None = None) -> np.ndarray:
    p = np.eye(4)
    p[:3, 3] = t
    if rot is not None:
        p[:3, :3] = rot
    return p


def box_set(ext=(1.0, 1.0, 1.0), name="box") -> ConvexSet:
    return ConvexSet.from_hulls([trimesh.creation.box(ext)], name=name)


RZ45 = Rotation.from_euler("z", 45, degrees=True).as_matrix()


@pytest.mark.parametrize("gap", [0.5, 0.1, 1e-3])
def test_axis_aligned_boxes_separated(gap: float) -> None:
    a, b = box_set(), box_set()
    pb = pose((1.0 + gap, 0.3, -0.2))
    assert distance(a, pose(), b, pb) == pytest.approx(gap, abs=1e-9)
    assert not in_collision(a, pose(), b, pb)
    assert penetration_depth(a, pose(), b, pb) == 0.0


def test_rotated_box_distance_where_fcl_gjk_fails() -> None:
    a, b = box_set(), box_set()
    for x in (2.0, 1.3, 3.7):
        expected = x - 0.5 - np.sqrt(0.5)
        assert distance(a, pose(), b, pose((x, 0, 0), RZ45)) == pytest.approx(expected, abs=1e-9)


def test_both_rotated_boxes() -> None:
    # turn the whole configuration: distances are invariant
    a, b = box_set((0.2, 0.1, 0.05)), box_set((0.1, 0.1, 0.1))
    rot = Rotation.from_euler("xyz", [20, -35, 70], degrees=True).as_matrix()
    world = pose(rot=rot)
    world[:3, 3] = [0.3, -0.1, 0.7]
    pa, pb = pose(), pose((0.1 + 0.05 + 0.02, 0.0, 0.0))
    assert distance(a, world @ pa, b, world @ pb) == pytest.approx(0.02, abs=1e-9)
    pb_in = pose((0.1 + 0.05 - 0.03, 0.01, 0.0))
    assert penetration_depth(a, world @ pa, b, world @ pb_in) == pytest.approx(0.03, abs=1e-9)


def test_touching_boxes_distance_zero() -> None:
    a, b = box_set(), box_set()
    assert distance(a, pose(), b, pose((1.0, 0.2, 0.1))) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("overlap", [0.05, 0.2, 0.45])
def test_overlapping_boxes_depth(overlap: float) -> None:
    a, b = box_set(), box_set()
    pb = pose((1.0 - overlap, 0.1, -0.05))
    assert in_collision(a, pose(), b, pb)
    assert distance(a, pose(), b, pb) == 0.0
    assert penetration_depth(a, pose(), b, pb) == pytest.approx(overlap, abs=1e-9)


def test_rotated_corner_into_face_depth() -> None:
    a, b = box_set(), box_set()
    x = 1.1
    assert penetration_depth(a, pose(), b, pose((x, 0, 0), RZ45)) == pytest.approx(
        0.5 - (x - np.sqrt(0.5)), abs=1e-9
    )


def test_depth_direction_separates() -> None:
    ha = trimesh.creation.box((1, 1, 1)).vertices
    hb = trimesh.creation.box((1, 1, 1)).vertices + [0.9, 0.2, 0.0]
    depth, direction = convex_pair_depth(ha, hb)
    assert depth == pytest.approx(0.1) and direction == pytest.approx([1, 0, 0])


def _sphere_set(r: float, name: str = "s") -> ConvexSet:
    return ConvexSet.from_hulls([trimesh.creation.icosphere(3, radius=r)], name=name)


def test_sphere_sphere() -> None:
    r1, r2 = 0.05, 0.03
    a, b = _sphere_set(r1), _sphere_set(r2)
    tol = 5e-4  # the icospheres are inscribed polyhedra (faces up to ~0.2 mm inside)
    rng = np.random.default_rng(0)
    for _ in range(10):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        ra = Rotation.random(random_state=rng.integers(1 << 30)).as_matrix()
        rb = Rotation.random(random_state=rng.integers(1 << 30)).as_matrix()
        c = rng.normal(size=3) * 0.1
        for gap in (0.02, -0.01):
            pa, pb = pose(c, ra), pose(c + d * (r1 + r2 + gap), rb)
            got = distance(a, pa, b, pb)
            if gap > 0:
                assert got == pytest.approx(gap, abs=tol)
                assert not in_collision(a, pa, b, pb)
            else:
                assert got == 0.0 and in_collision(a, pa, b, pb)
                assert penetration_depth(a, pa, b, pb) == pytest.approx(-gap, abs=tol)


def _oracle(va: np.ndarray, vb: np.ndarray) -> float:
    """Signed distance between convex polytopes: >0 gap, <0 minus the penetration depth."""
    diff = (va[:, None] - vb[None]).reshape(-1, 3)
    hull = ConvexHull(diff)
    off = hull.equations[:, 3]
    if np.all(off <= 0):
        return float(off.max())
    mink = trimesh.Trimesh(diff, hull.simplices, process=False)
    _, dist, _ = trimesh.proximity.closest_point(mink, np.zeros((1, 3)))
    return float(dist[0])


def test_random_hulls_against_minkowski_oracle() -> None:
    rng = np.random.default_rng(1)
    for k in range(40):
        ha = trimesh.convex.convex_hull(rng.normal(size=(15, 3)) * rng.uniform(0.2, 1.0, 3))
        hb = trimesh.convex.convex_hull(rng.normal(size=(15, 3)) * rng.uniform(0.2, 1.0, 3))
        a, b = ConvexSet.from_hulls([ha]), ConvexSet.from_hulls([hb])
        pa = pose(rng.normal(size=3) * 0.1, Rotation.random(random_state=k).as_matrix())
        pb = pose(rng.normal(size=3) * 1.5, Rotation.random(random_state=100 + k).as_matrix())
        truth = _oracle(a.world_vertices(0, pa), b.world_vertices(0, pb))
        if abs(truth) < 1e-6:
            continue
        assert in_collision(a, pa, b, pb) == (truth < 0)
        if truth > 0:
            assert distance(a, pa, b, pb) == pytest.approx(truth, abs=1e-9)
        else:
            assert penetration_depth(a, pa, b, pb) == pytest.approx(-truth, abs=1e-9)


def test_multi_hull_set_uses_nearest_hull() -> None:
    two = ConvexSet.from_hulls(
        [
            trimesh.creation.box((0.1, 0.1, 0.1), transform=pose((0.0, 0, 0))),
            trimesh.creation.box((0.1, 0.1, 0.1), transform=pose((0.5, 0, 0))),
        ],
        name="two",
    )
    probe = box_set((0.1, 0.1, 0.1), name="probe")
    assert len(two) == 2
    assert distance(two, None, probe, pose((0.5 + 0.1 + 0.03, 0, 0))) == pytest.approx(0.03, abs=1e-9)
    assert penetration_depth(two, None, probe, pose((0.5 + 0.1 - 0.02, 0, 0))) == pytest.approx(0.02, abs=1e-9)
    # the set's own pose is used when None is passed
    two.set_pose(pose((1.0, 0, 0)))
    assert distance(two, None, probe, pose((1.5 + 0.1 + 0.03, 0, 0))) == pytest.approx(0.03, abs=1e-9)


def test_bad_pose_and_empty_set() -> None:
    a = box_set()
    scaled = np.diag([2.0, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="pose_b.*rotation"):
        distance(a, pose(), a, scaled)
    with pytest.raises(ValueError, match="pose_a.*\\(4, 4\\)"):
        in_collision(a, np.eye(3), a, pose())
    with pytest.raises(MeshError, match="hull"):
        ConvexSet([], [], name="empty")


def test_collision_world_pairs_by_name() -> None:
    world = CollisionWorld()
    world.add(box_set(name="table"), pose((0, 0, -0.5)))
    world.add(box_set((0.1, 0.1, 0.1), name="mug"), pose((0, 0, 0.04)))  # sinks 1 cm into the table
    world.add(box_set((0.1, 0.1, 0.1), name="bowl"), pose((0.3, 0, 0.06)))  # 1 cm above
    # an object whose own hulls overlap must not collide with itself
    world.add(
        ConvexSet.from_hulls(
            [trimesh.creation.box((0.1, 0.1, 0.1)), trimesh.creation.box((0.1, 0.1, 0.1), transform=pose((0.05, 0, 0)))],
            name="drill",
        ),
        pose((2.0, 2.0, 2.0)),
    )
    assert world.colliding_pairs() == [("mug", "table")]
    world.set_pose("bowl", pose((0.05, 0, 0.05)))
    assert world.colliding_pairs() == [("bowl", "mug"), ("bowl", "table"), ("mug", "table")]
    world.remove("table")
    assert world.colliding_pairs() == [("bowl", "mug")]
    with pytest.raises(KeyError, match="mug"):
        world.add(box_set(name="mug"))
    with pytest.raises(KeyError, match="nothing"):
        world.set_pose("nothing", pose())
    # the same ConvexSet registered twice under different names
    shared = box_set((0.1, 0.1, 0.1), name="cube")
    world.add(shared, pose((5, 5, 5)), name="cube1")
    world.add(shared, pose((5.05, 5, 5)), name="cube2")
    assert ("cube1", "cube2") in world.colliding_pairs()
