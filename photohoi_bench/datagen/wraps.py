"""Scripted wrap candidates: GraspIt-style "auto-grasps" aimed at an action's target surface.

The energy optimiser (:mod:`~photohoi_bench.datagen.synthesis`) finds precision grasps but few of
its candidates survive the hold test on objects a hand simply wraps (cups, bottles, fruit). This
second candidate source places the palm on a target point and closes every finger onto the
collision hulls (:func:`photohoi_bench.hand.grasping.close_fingers`), from randomised approaches:

- **side wraps** (target normals with |n_z| < ``TOP_NORMAL_Z``): the palm faces the horizontal
  component of the inward normal, yawed by up to ``yaw_jitter``, tilted by up to ``tilt_jitter``
  and rolled about the palm normal by up to ``roll_jitter`` (thumb up at roll 0);
- **top wraps** (target normals facing up): the palm faces down (tilted by up to
  ``tilt_jitter``), the fingers along a random horizontal direction.

In both, the point of the palm surface ``grasp_x`` along the fingers (behind the MCP line, as a
power grasp holds an object) and at the finger band's centre across it sits ``palm_gap`` off the
target point; a candidate whose hand dips below ``table_clearance`` or whose object is deeper
along the approach than ``max_depth`` (a hand wraps about 9 cm) is dropped before closing. The
physics (hold test, lift-and-shake) decides which are kept, exactly as for optimised candidates.
Everything is numpy; one call makes the candidates of one action.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand.constants import FINGER_JOINTS, NUM_JOINTS
from photohoi_bench.hand.grasping import _radii, close_fingers, posed_capsules

__all__ = ["TOP_NORMAL_Z", "WrapConfig", "WrapCandidates", "lowest_points", "support_plane", "wrap_candidates"]

#: target points with n_z above this are grasped from the top
TOP_NORMAL_Z = 0.7
_MCP_JOINTS = (1, 4, 7, 10)


@dataclass(frozen=True)
class WrapConfig:
    """Randomisation of the scripted wraps (m, rad)."""

    yaw_jitter: float = np.deg2rad(20.0)
    tilt_jitter: float = np.deg2rad(15.0)
    roll_jitter: float = np.deg2rad(30.0)
    palm_gap: tuple[float, float] = (0.0005, 0.003)
    grasp_x_behind_mcp: tuple[float, float] = (0.015, 0.035)
    min_grasp_x: float = 0.035
    max_depth: float = 0.09
    table_clearance: float = 0.004
    close_margin: float = 0.0
    #: top wraps are off by default: 0 of 47 held on the 24 categories of the first corpus round
    top_wraps: bool = False

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("palm_gap", "grasp_x_behind_mcp"):
            d[k] = list(d[k])
        return d


@dataclass(frozen=True)
class WrapCandidates:
    """n closed candidates (object frame): euler (n, 15, 3), global_orient (n, 3) axis-angle,
    transl (n, 3) wrist positions, templates (n,) ``"wrap_side"`` / ``"wrap_top"``, and
    ``dropped`` reason -> count of draws rejected before or after closing."""

    euler: np.ndarray
    global_orient: np.ndarray
    transl: np.ndarray
    templates: tuple[str, ...]
    dropped: dict[str, int]


def support_plane(clearance: float) -> tuple[np.ndarray, np.ndarray]:
    """The support as one more halfspace (z <= clearance is inside), so closed fingers stop above it."""
    return np.array([[0.0, 0.0, 1.0]]), np.array([float(clearance)])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def _rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    return rot.axis_angle_to_matrix(_unit(axis) * angle) @ v


def _frame(approach: np.ndarray, thumb_hint: np.ndarray, roll: float) -> np.ndarray:
    """Wrist rotation (3, 3): palm normal (hand -y) along ``approach``, hand z towards
    ``-thumb_hint`` rolled by ``roll`` about the palm normal, x = y cross z (the grasp_frame
    convention of hand.grasping: at roll 0 of a side wrap, hand z points down, the thumb up)."""
    y = -_unit(approach)
    z = thumb_hint - np.dot(thumb_hint, y) * y
    z = _rotate(_unit(z), y, roll)
    return np.stack([np.cross(y, z), y, z], axis=1)


def _hand_geometry(rig) -> tuple[float, float, float, float]:
    """(palm half-thickness, MCP line along the fingers, the four fingers' band centre across
    them (hand z), lowest capsule point offset) of the open hand, hand frame."""
    sign = rig.mirror_sign
    palm_half = max(c.radius for c in rig.capsules if c.joint == 0)
    mcp_x = float(np.mean([rig.joints[j][0] * sign for j in _MCP_JOINTS]))
    caps0 = posed_capsules(rig, np.zeros((1, NUM_JOINTS - 1, 3)))[0]
    radii = _radii(rig)
    fingers = np.array([c.joint not in FINGER_JOINTS["thumb"] for c in rig.capsules])
    z_band = 0.5 * (float((caps0[fingers][..., 2] + radii[fingers, None]).max())
                    + float((caps0[fingers][..., 2] - radii[fingers, None]).min()))
    return palm_half, mcp_x, z_band, sign


def _lowest_point(rig, euler: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray) -> float:
    return float(lowest_points(rig, euler[None], wrist_r[None], wrist_t[None])[0])


def lowest_points(rig, euler: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray) -> np.ndarray:
    """(n,) the lowest point (z) of the collision capsules of n posed hands: euler (n, 15, 3),
    wrist rotations (n, 3, 3), wrist translations (n, 3)."""
    pts = np.einsum("nij,ncsj->ncsi", wrist_r, posed_capsules(rig, euler)) + wrist_t[:, None, None]  # (n, C, S, 3)
    return (pts[..., 2] - _radii(rig)[None, :, None]).min(axis=(1, 2))


def wrap_candidates(rig, hull_vertices: np.ndarray, planes, points: np.ndarray, normals: np.ndarray,
                    target_mask: np.ndarray, n: int, rng: np.random.Generator,
                    config: WrapConfig = WrapConfig()) -> WrapCandidates:
    """``n`` scripted wraps aimed at ``points[target_mask]`` (module docstring).

    Args:
        rig: the hand rig.
        hull_vertices: (N, 3) all collision-hull vertices (object frame, the support at z = 0).
        planes: the hulls' halfspaces (``hand.grasping.hull_planes``) and the support's
            (``support_plane``), for the closing.
        points, normals: (M, 3) surface samples; target_mask (M,) bool, the action's targets.
        n: candidates to make; rng: the shape's generator.
    """
    idx = np.flatnonzero(target_mask & (normals[:, 2] > -0.5))
    if len(idx) == 0:
        idx = np.flatnonzero(target_mask)
    palm_half, mcp_x, z_band, sign = _hand_geometry(rig)
    eulers, gos, trs, templates = [], [], [], []
    dropped: dict[str, int] = {}

    def drop(reason: str) -> None:
        dropped[reason] = dropped.get(reason, 0) + 1

    for _ in range(n):
        if len(idx) == 0:
            drop("no_target")
            continue
        j = int(idx[rng.integers(0, len(idx))])
        p, nrm = points[j], normals[j]
        top = nrm[2] > TOP_NORMAL_Z
        if top and not config.top_wraps:
            drop("top_disabled")
            continue
        if top:
            approach = _rotate(np.array([0.0, 0.0, -1.0]), np.r_[rng.normal(size=2), 0.0],
                               rng.uniform(0.0, config.tilt_jitter))
            yaw = rng.uniform(0.0, 2 * np.pi)
            hint = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        else:
            horiz = -np.array([nrm[0], nrm[1], 0.0])
            if np.linalg.norm(horiz) < 1e-6:
                horiz = np.array([1.0, 0.0, 0.0])
            approach = _rotate(_unit(horiz), np.array([0.0, 0.0, 1.0]), rng.uniform(-1, 1) * config.yaw_jitter)
            approach = _rotate(approach, np.cross(approach, [0.0, 0.0, 1.0]), rng.uniform(-1, 1) * config.tilt_jitter)
            hint = np.array([0.0, 0.0, 1.0])  # hand z down: thumb up
        wrist_r = _frame(approach, hint, rng.uniform(-1, 1) * config.roll_jitter)
        a = -wrist_r[:, 1]
        depth = float(np.ptp(hull_vertices @ a))
        if depth > config.max_depth and not top:
            drop("too_deep")
            continue
        # the palm point that lands on the target: grasp_x along the fingers, the finger band's centre
        grasp_x = max(mcp_x - rng.uniform(*config.grasp_x_behind_mcp), config.min_grasp_x)
        hand_point = np.array([grasp_x * sign, -(palm_half + rng.uniform(*config.palm_gap)), z_band])
        # the palm touches the object's near face along a, not the sampled point's depth
        near = float((hull_vertices @ a).min())
        target = p + (near - float(p @ a)) * a
        wrist_t = target - wrist_r @ hand_point
        if _lowest_point(rig, np.zeros((NUM_JOINTS - 1, 3)), wrist_r, wrist_t) < config.table_clearance:
            # lift until the open hand clears the table (short objects are held high on their side)
            wrist_t = wrist_t + np.array([0.0, 0.0, config.table_clearance
                                          - _lowest_point(rig, np.zeros((NUM_JOINTS - 1, 3)), wrist_r, wrist_t)])
            if float(wrist_t[2] + (wrist_r @ hand_point)[2]) > float(hull_vertices[:, 2].max()):
                drop("above_object")  # the palm would sit above the object: not a wrap
                continue
        euler = close_fingers(rig, wrist_r, wrist_t, planes, margin=config.close_margin)
        if _lowest_point(rig, euler, wrist_r, wrist_t) < config.table_clearance * 0.5:
            drop("under_table")  # closed under the table top (the closing treats the table as a hull)
            continue
        eulers.append(euler)
        gos.append(rot.matrix_to_axis_angle(wrist_r[None])[0])
        trs.append(wrist_t)
        templates.append("wrap_top" if top else "wrap_side")
    k = len(eulers)
    return WrapCandidates(np.array(eulers).reshape(k, NUM_JOINTS - 1, 3), np.array(gos).reshape(k, 3),
                          np.array(trs).reshape(k, 3), tuple(templates), dropped)
