"""MANO's frame and rest skeleton against the rig's, and the pose conversion between them.

Facts (measured on the 376 DexYCB grasps of ../shared/data/human-grasps, whose poses reproduce
their keypoints EXACTLY (0.000 mm, max 1e-12 m) under the conventions below; see docs/hand.md):

- MANO's template frame (right hand): fingers along -x, palm facing -y, thumb on +z. The rig's
  (``hand/anatomy.py``): fingers +x, palm -y, thumb -z. So ``x_rig = MANO_TO_RIG x_mano`` with
  MANO_TO_RIG = diag(-1, 1, -1), a half turn about y (the palm-to-palm angle of the data against
  the rig's palm, before the snap to this axis-aligned rotation, is 8 deg: the rig's palm is
  planar and its fingers fan differently, a shape difference, not a frame one).
- MANO's rest skeleton (mean shape; :data:`MANO_REST_POINTS`): 16 joints (MANO order) and the five
  fingertip vertices, relative to the wrist joint, in MANO's frame. It is estimated by linear least
  squares from the grasps' keypoints and poses (the keypoints are linear in the rest bones once
  the rotations are known); every bone length agrees across the 376 grasps to 0.01 mm. The
  labels' skeleton is the same hand for every grasp; it matches MANO's published mean-shape
  joint layout (wrist-to-index-MCP about 90 mm, etc.). Not MANO model data: no template, no
  regressor, no blend shapes.
- A MANO pose is relative to the FLAT template (``flat_hand_mean=True``: zeros = the straight
  template fingers). Poses stored with ``flat_hand_mean=False`` need MANO's ``hands_mean`` added
  first, which only the licensed file has.

Conversion of a MANO pose to the rig (:func:`mano_to_rig_rotations`): with C = MANO_TO_RIG,
``G_rig = G_mano C^T`` and, per joint j with parent p, ``R_rig_j = Q_p^T (C R_mano_j C^T) Q_j``,
where Q_j is the smallest rotation turning the rig's rest bone of j (straight along its finger's
fan direction) onto MANO's rest bone (in rig axes), Q_0 = I. Then the rig, shaped as MANO's hand
(:func:`mano_rest_shape`), reproduces MANO's keypoints exactly: every world bone is MANO's.
"""

from __future__ import annotations

import functools

import numpy as np

from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand.constants import (
    FINGER_JOINTS, KEYPOINT_FROM_JOINTS_AND_TIPS, NUM_JOINTS, PARENTS, TIP_NAMES, TIP_PARENT_JOINTS,
)

MANO_TO_RIG = np.diag([-1.0, 1.0, -1.0])
#: shape entries below this (log factor or metres) are rounding: set to 0
SNAP_ZERO = 1e-9

# (21, 3) mm, MANO frame, relative to the wrist: joints 0-15 (MANO order) then tips thumb, index,
# middle, ring, pinky (TIP_NAMES order); least-squares estimate from the DexYCB labels (module doc).
_MANO_REST_POINTS_MM = (
    (0.00, 0.00, 0.00),
    (-88.10, -5.20, 20.69), (-120.78, -1.19, 22.90), (-142.93, -2.49, 22.79),
    (-94.66, -1.48, -3.36), (-125.84, 0.38, -8.95), (-148.75, -0.87, -12.90),
    (-68.79, -9.94, -43.21), (-85.80, -9.88, -55.71), (-101.67, -10.57, -66.04),
    (-81.74, -3.96, -26.67), (-110.05, -1.89, -31.77), (-133.57, -3.58, -39.41),
    (-24.09, -15.52, 25.81), (-43.72, -14.63, 49.51), (-65.94, -20.06, 64.04),
    (-97.49, -26.59, 84.52), (-166.19, -1.77, 26.84), (-179.78, -2.28, -19.27),
    (-162.77, 0.16, -47.50), (-121.23, -7.98, -77.52),
)
MANO_REST_POINTS = np.array(_MANO_REST_POINTS_MM) * 1e-3

# D-Grasp's label layout (christsa/dgrasp ``dexycb_*_labels.pkl``, the grasps' ``mano_pose``):
# 48 = global + 15 joints, each three INTRINSIC x-y-z Euler angles (R = Rx Ry Rz, the revolute
# joints of its raisim hand) in MANO's frame, the joints in the order index, middle, RING, PINKY,
# thumb (MANO's own order has pinky before ring). Measured: only this reading reproduces the
# keypoints (axis-angle leaves 2.3 mm mean / 26 mm max, MANO's joint order 3.1 / 60 mm).
DGRASP_EULER_SEQUENCE = "XYZ"
#: for each MANO joint 1..15, the D-Grasp joint block it is stored in
DGRASP_JOINT_OF_MANO = (0, 1, 2, 3, 4, 5, 9, 10, 11, 6, 7, 8, 12, 13, 14)


def dgrasp_pose_to_mano(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """D-Grasp label pose (B, 48) -> MANO axis-angle (global (B, 3), hand_pose (B, 45), MANO joint
    order, flat-hand mean)."""
    p = np.asarray(pose, np.float64).reshape(-1, 16, 3)
    mats = rot.euler_to_matrix(p, DGRASP_EULER_SEQUENCE)
    joints = mats[:, 1:][:, list(DGRASP_JOINT_OF_MANO)]
    return rot.matrix_to_axis_angle(mats[:, 0]), rot.matrix_to_axis_angle(joints).reshape(-1, 45)


def _points_rig(points_mano: np.ndarray, c: np.ndarray = MANO_TO_RIG) -> np.ndarray:
    return np.asarray(points_mano, np.float64) @ np.asarray(c, np.float64).T


def _rig_rest_points() -> np.ndarray:
    from photohoi_bench.hand.rig import default_rig

    rig = default_rig("right", 1.0)
    return np.vstack([rig.joints, rig.tips])


def _bone_end_point(j: int) -> int:
    """Index (in the 21 points) of the far end of joint j's bone: its child joint or its tip."""
    if j in TIP_PARENT_JOINTS:
        return NUM_JOINTS + TIP_PARENT_JOINTS.index(j)
    return next(c for c in range(NUM_JOINTS) if PARENTS[c] == j)


def _min_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotation taking unit direction a onto b."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(a @ b)
    if s < 1e-12:
        return np.eye(3)
    return rot.axis_angle_to_matrix(axis / s * np.arctan2(s, c))


@functools.lru_cache(maxsize=8)
def _alignment(points_key: bytes, c_key: bytes) -> np.ndarray:
    points = np.frombuffer(points_key).reshape(21, 3)
    rig_pts = _rig_rest_points()
    mano_pts = _points_rig(points, np.frombuffer(c_key).reshape(3, 3))
    q = np.tile(np.eye(3), (NUM_JOINTS, 1, 1))
    for j in range(1, NUM_JOINTS):
        e = _bone_end_point(j)
        q[j] = _min_rotation(rig_pts[e] - rig_pts[j], mano_pts[e] - mano_pts[j])
    q.setflags(write=False)
    return q


def rest_alignment(points_mano: np.ndarray | None = None, c: np.ndarray = MANO_TO_RIG) -> np.ndarray:
    """(16, 3, 3) Q_j: the rig's rest bone directions onto MANO's (rig axes); Q_0 = I.

    points_mano: (21, 3) a MANO rest skeleton (16 joints + 5 tips, MANO frame; default
    :data:`MANO_REST_POINTS`); c: the frame change x_rig = c x_mano."""
    pts = MANO_REST_POINTS if points_mano is None else np.asarray(points_mano, np.float64)
    pts = pts - pts[0]
    return _alignment(np.ascontiguousarray(pts).tobytes(), np.ascontiguousarray(c, np.float64).tobytes())


_MIRROR = np.diag([-1.0, 1.0, 1.0])
_MIRROR_AA = np.array([1.0, -1.0, -1.0])  # axis-angle of M R M, M the x = 0 reflection


def _as_right(side: str, go, hp, points, c):
    """A left hand is converted as its mirror image (the rig's and MANO's left hands are both
    their right hands reflected across x = 0)."""
    go = np.asarray(go, np.float64).reshape(-1, 3)
    hp = np.asarray(hp, np.float64).reshape(-1, NUM_JOINTS - 1, 3)
    c = np.asarray(c, np.float64)
    if side == "left":
        go, hp = go * _MIRROR_AA, hp * _MIRROR_AA
        points = None if points is None else np.asarray(points, np.float64) @ _MIRROR
        c = _MIRROR @ c @ _MIRROR
    return go, hp, points, c


def _from_right(side: str, g: np.ndarray, h: np.ndarray):
    """Rotation matrices of the right-hand result (B, 3, 3), (B, 15, 3, 3) -> axis-angle of ``side``."""
    g, h = rot.matrix_to_axis_angle(g), rot.matrix_to_axis_angle(h)
    if side == "left":
        g, h = g * _MIRROR_AA, h * _MIRROR_AA
    return g, h.reshape(-1, 45)


def mano_to_rig_rotations(global_orient: np.ndarray, hand_pose: np.ndarray, points_mano: np.ndarray | None = None,
                          c: np.ndarray = MANO_TO_RIG, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """MANO axis-angle (B, 3) global, (B, 45) joints (MANO order, flat-hand mean) -> rig axis-angle
    (B, 3), (B, 45) (module docstring). c: the frame change (x_rig = c x_mano); points_mano: the
    MANO rest skeleton of that side (default the mean right hand, mirrored for a left one)."""
    go, hp, pts, c = _as_right(side, global_orient, hand_pose, points_mano, c)
    r = rot.axis_angle_to_matrix(hp)
    q = rest_alignment(pts, c)
    parents = np.array(PARENTS[1:])
    out = np.swapaxes(q[parents], -1, -2) @ (c @ r @ c.T) @ q[1:]
    g = rot.axis_angle_to_matrix(go) @ c.T
    return _from_right(side, g, out)


def rig_to_mano_rotations(global_orient: np.ndarray, hand_pose: np.ndarray, points_mano: np.ndarray | None = None,
                          c: np.ndarray = MANO_TO_RIG, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`mano_to_rig_rotations`."""
    go, hp, pts, c = _as_right(side, global_orient, hand_pose, points_mano, c)
    r = rot.axis_angle_to_matrix(hp)
    q = rest_alignment(pts, c)
    parents = np.array(PARENTS[1:])
    out = c.T @ (q[parents] @ r @ np.swapaxes(q[1:], -1, -2)) @ c
    g = rot.axis_angle_to_matrix(go) @ c
    return _from_right(side, g, out)


def mano_rest_shape(points_mano: np.ndarray | None = None, c: np.ndarray = MANO_TO_RIG, side: str = "right") -> np.ndarray:
    """(NUM_SHAPE,) the rig shape whose rest bone lengths and finger bases are MANO's (closed
    form): segment length log-ratios; palm length / width as the least-squares scale of the base
    x (resp. z) coordinates; the rest of each base position as its offset; thickness 0 (keypoints
    say nothing about it)."""
    from photohoi_bench.hand.shape import BASE_INDEX, LENGTH_INDEX, NUM_SHAPE, PALM_LENGTH, PALM_WIDTH, SHAPE_FINGERS

    pts = MANO_REST_POINTS if points_mano is None else np.asarray(points_mano, np.float64)
    c = np.asarray(c, np.float64)
    if side == "left" and points_mano is not None:  # shapes are of the right hand (mirrored rig)
        pts, c = pts @ _MIRROR, _MIRROR @ c @ _MIRROR
    mano = _points_rig(pts - pts[0], c)
    rig = _rig_rest_points()
    shape = np.zeros(NUM_SHAPE)
    bases = [FINGER_JOINTS[f][0] for f in SHAPE_FINGERS]
    rb, mb = rig[bases], mano[bases]
    ax = float((mb[:, 0] * rb[:, 0]).sum() / (rb[:, 0] ** 2).sum())
    az = float((mb[:, 2] * rb[:, 2]).sum() / (rb[:, 2] ** 2).sum())
    shape[PALM_LENGTH], shape[PALM_WIDTH] = np.log(ax), np.log(az)
    for k, f in enumerate(SHAPE_FINGERS):
        jids = FINGER_JOINTS[f]
        tip = NUM_JOINTS + TIP_NAMES.index(f"{f}_tip")
        chain = list(jids) + [tip]
        for i in range(3):
            lm = np.linalg.norm(mano[chain[i + 1]] - mano[chain[i]])
            lr = np.linalg.norm(rig[chain[i + 1]] - rig[chain[i]])
            shape[LENGTH_INDEX[k, i]] = np.log(lm / lr)
        shape[BASE_INDEX[k]] = mb[k] - rb[k] * np.array([ax, 1.0, az])
    shape[np.abs(shape) < SNAP_ZERO] = 0.0  # the rig's own skeleton gives exactly the default hand
    return shape


def mano_rest_keypoints(points_mano: np.ndarray | None = None) -> np.ndarray:
    """(21, 3) MANO's rest keypoints (KEYPOINT_NAMES order) in the RIG frame, wrist at 0."""
    pts = MANO_REST_POINTS if points_mano is None else np.asarray(points_mano, np.float64)
    return _points_rig(pts - pts[0])[list(KEYPOINT_FROM_JOINTS_AND_TIPS)]
