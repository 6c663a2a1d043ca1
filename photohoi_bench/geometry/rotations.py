"""Rotation conversions and interpolation, in numpy and in torch.

Naming scheme (used throughout the package): ``foo`` takes and returns numpy arrays,
``foo_torch`` takes and returns torch tensors (batched, differentiable, any float dtype).
Both accept any number of leading batch dimensions ``(...)``.

Conventions
-----------
- Matrices act on column vectors: ``x_world = R @ x_local``.
- Axis-angle ``(..., 3)``: unit axis times angle in radians; returned angles lie in ``[0, pi]``.
- Quaternions ``(..., 4)`` are ``(w, x, y, z)``, unit norm; ``matrix_to_quat`` returns ``w >= 0``.
- rot6d ``(..., 6)`` (Zhou et al., "On the Continuity of Rotation Representations in Neural
  Networks", CVPR 2019): the first two COLUMNS ``c0, c1`` of ``R``, flattened as ``[c0; c1]``,
  i.e. ``(R00, R10, R20, R01, R11, R21)``. (pytorch3d uses the first two rows instead.)
  ``rot6d_to_matrix`` orthonormalises by Gram-Schmidt, so any non-degenerate 6-vector is valid.
- Euler angles ``(..., 3)`` with an axis sequence as in scipy: upper case (``"XYZ"``) is
  intrinsic (rotate about the moving axes: ``R = R_X(a0) @ R_Y(a1) @ R_Z(a2)``), lower case
  (``"xyz"``) extrinsic (fixed axes: ``R = R_z(a2) @ R_y(a1) @ R_x(a0)``). Only Tait-Bryan
  sequences (three distinct axes) are supported; the middle angle lies in ``[-pi/2, pi/2]``.
  At gimbal lock (middle angle = +-pi/2) the last angle is set to 0.
"""

from __future__ import annotations

import numpy as np
import torch

from photohoi_bench.core.errors import SchemaError

__all__ = [
    "axis_angle_to_matrix",
    "matrix_to_axis_angle",
    "axis_angle_to_quat",
    "quat_to_axis_angle",
    "quat_to_matrix",
    "matrix_to_quat",
    "rot6d_to_matrix",
    "matrix_to_rot6d",
    "euler_to_matrix",
    "matrix_to_euler",
    "slerp_quat",
    "slerp_matrix",
    "quat_multiply",
    "axis_angle_to_matrix_torch",
    "matrix_to_axis_angle_torch",
    "axis_angle_to_quat_torch",
    "quat_to_axis_angle_torch",
    "quat_to_matrix_torch",
    "matrix_to_quat_torch",
    "rot6d_to_matrix_torch",
    "matrix_to_rot6d_torch",
    "euler_to_matrix_torch",
    "matrix_to_euler_torch",
    "slerp_quat_torch",
    "slerp_matrix_torch",
]

# Below this angle (rad) the Taylor series replace sin(t)/t and (1-cos t)/t^2.
_SMALL_ANGLE = 1e-4
_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def _check_last(x, size: int, name: str) -> None:
    if x.shape[-1] != size:
        raise SchemaError(f"{name}: expected shape (..., {size}), got {tuple(x.shape)}")


def _check_matrix(x, name: str) -> None:
    if x.ndim < 2 or tuple(x.shape[-2:]) != (3, 3):
        raise SchemaError(f"{name}: expected shape (..., 3, 3), got {tuple(x.shape)}")


def _parse_sequence(seq: str) -> tuple[tuple[int, int, int], bool]:
    """Axis indices in application order of an intrinsic product, and intrinsic flag."""
    if len(seq) != 3 or not (seq.isupper() or seq.islower()) or set(seq.lower()) - set("xyz"):
        raise SchemaError(f"euler sequence: expected e.g. 'XYZ' (intrinsic) or 'xyz' (extrinsic), got {seq!r}")
    axes = tuple(_AXIS_INDEX[c] for c in seq.lower())
    if len(set(axes)) != 3:
        raise SchemaError(f"euler sequence {seq!r}: only Tait-Bryan sequences (three distinct axes) are supported")
    return axes, seq.isupper()  # type: ignore[return-value]


# ----------------------------------------------------------------------------------------
# numpy
# ----------------------------------------------------------------------------------------


def _skew(v: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) cross-product matrix."""
    zero = np.zeros_like(v[..., 0])
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2
    )


def axis_angle_to_matrix(axis_angle: np.ndarray) -> np.ndarray:
    """Rodrigues' formula. (..., 3) -> (..., 3, 3)."""
    aa = np.asarray(axis_angle, dtype=np.float64)
    _check_last(aa, 3, "axis_angle")
    theta2 = np.sum(aa * aa, axis=-1)
    theta = np.sqrt(theta2)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    k = _skew(aa)
    eye = np.broadcast_to(np.eye(3), k.shape)
    return eye + a[..., None, None] * k + b[..., None, None] * (k @ k)


def axis_angle_to_quat(axis_angle: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 4) wxyz."""
    aa = np.asarray(axis_angle, dtype=np.float64)
    _check_last(aa, 3, "axis_angle")
    theta = np.linalg.norm(aa, axis=-1)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    half_sinc = np.where(small, 0.5 - theta * theta / 48.0, np.sin(0.5 * safe) / safe)
    return np.concatenate([np.cos(0.5 * theta)[..., None], aa * half_sinc[..., None]], -1)


def quat_to_axis_angle(quat: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz -> (..., 3), angle in [0, pi] (q and -q give the same result)."""
    q = np.asarray(quat, dtype=np.float64)
    _check_last(q, 4, "quat")
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    w, v = q[..., 0], q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, w)
    small = s < _SMALL_ANGLE
    w_safe = np.maximum(w, 1e-12)
    # 2*atan(s/w)/s = (2/w)(1 - s^2/(3w^2) + ...) near s = 0
    factor = np.where(small, 2.0 / w_safe * (1.0 - s * s / (3.0 * w_safe * w_safe)), angle / np.where(small, 1.0, s))
    return v * factor[..., None]


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz (normalised here) -> (..., 3, 3)."""
    q = np.asarray(quat, dtype=np.float64)
    _check_last(q, 4, "quat")
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat(matrix: np.ndarray) -> np.ndarray:
    """Shepperd's method (branch on the largest of w, x, y, z): (..., 3, 3) -> (..., 4), w >= 0."""
    m = np.asarray(matrix, dtype=np.float64)
    _check_matrix(m, "matrix")
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    tr = m00 + m11 + m22
    # 4*q_i^2 for i = w, x, y, z
    four_sq = np.stack([1 + tr, 1 + 2 * m00 - tr, 1 + 2 * m11 - tr, 1 + 2 * m22 - tr], -1)
    r21, r12 = m[..., 2, 1], m[..., 1, 2]
    r02, r20 = m[..., 0, 2], m[..., 2, 0]
    r10, r01 = m[..., 1, 0], m[..., 0, 1]
    # row i: 4*q_i*q, from the off-diagonal sums and differences
    cand = np.stack(
        [
            np.stack([four_sq[..., 0], r21 - r12, r02 - r20, r10 - r01], -1),
            np.stack([r21 - r12, four_sq[..., 1], r01 + r10, r02 + r20], -1),
            np.stack([r02 - r20, r01 + r10, four_sq[..., 2], r12 + r21], -1),
            np.stack([r10 - r01, r02 + r20, r12 + r21, four_sq[..., 3]], -1),
        ],
        -2,
    )
    best = np.argmax(four_sq, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def matrix_to_axis_angle(matrix: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 3), via the quaternion (stable near 0 and near pi)."""
    return quat_to_axis_angle(matrix_to_quat(matrix))


def rot6d_to_matrix(rot6d: np.ndarray) -> np.ndarray:
    """(..., 6) = [c0; c1] -> (..., 3, 3) by Gram-Schmidt (columns c0, c1, c0 x c1)."""
    d = np.asarray(rot6d, dtype=np.float64)
    _check_last(d, 6, "rot6d")
    a, b = d[..., :3], d[..., 3:]
    c0 = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b - np.sum(c0 * b, -1, keepdims=True) * c0
    c1 = b / np.linalg.norm(b, axis=-1, keepdims=True)
    c2 = np.cross(c0, c1)
    return np.stack([c0, c1, c2], -1)


def matrix_to_rot6d(matrix: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 6) = [first column; second column]."""
    m = np.asarray(matrix, dtype=np.float64)
    _check_matrix(m, "matrix")
    return np.concatenate([m[..., :, 0], m[..., :, 1]], -1)


def _elementary(axis: int, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    if axis == 0:
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == 1:
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    else:
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return np.stack([np.stack(r, -1) for r in rows], -2)


def euler_to_matrix(angles: np.ndarray, seq: str = "XYZ") -> np.ndarray:
    """(..., 3) angles in the order of ``seq`` -> (..., 3, 3). See module docstring."""
    a = np.asarray(angles, dtype=np.float64)
    _check_last(a, 3, "angles")
    axes, intrinsic = _parse_sequence(seq)
    mats = [_elementary(ax, a[..., i]) for i, ax in enumerate(axes)]
    return mats[0] @ mats[1] @ mats[2] if intrinsic else mats[2] @ mats[1] @ mats[0]


def _tait_bryan_from_matrix(m, axes, lib):
    """Intrinsic Tait-Bryan angles for R = R_i(a) R_j(b) R_k(c); lib is np or torch."""
    i, j, k = axes
    sign = 1.0 if (j - i) % 3 == 1 else -1.0  # +1 for cyclic (even) permutations
    clamp = (lambda x: np.clip(x, -1.0, 1.0)) if lib is np else (lambda x: x.clamp(-1.0, 1.0))
    sin_b = clamp(sign * m[..., i, k])
    if lib is np:
        b = np.arcsin(sin_b)
    else:
        # keep the gradient finite at +-1 (gimbal lock)
        b = torch.asin(sin_b.clamp(-1.0 + 1e-12, 1.0 - 1e-12)) if m.requires_grad else torch.asin(sin_b)
    a = lib.arctan2(-sign * m[..., j, k], m[..., k, k]) if lib is np else torch.atan2(-sign * m[..., j, k], m[..., k, k])
    c = lib.arctan2(-sign * m[..., i, j], m[..., i, i]) if lib is np else torch.atan2(-sign * m[..., i, j], m[..., i, i])
    # gimbal lock: only a +- c is defined; put it all in a, c = 0
    locked = lib.abs(sin_b) > 1.0 - 1e-9
    sign_b = lib.where(sin_b < 0, -lib.ones_like(sin_b), lib.ones_like(sin_b))
    atan2 = np.arctan2 if lib is np else torch.atan2
    a_locked = atan2(sign_b * m[..., j, i], m[..., j, j])
    a = lib.where(locked, a_locked, a)
    c = lib.where(locked, lib.zeros_like(c), c)
    return a, b, c


def matrix_to_euler(matrix: np.ndarray, seq: str = "XYZ") -> np.ndarray:
    """(..., 3, 3) -> (..., 3) angles in the order of ``seq`` (inverse of ``euler_to_matrix``)."""
    m = np.asarray(matrix, dtype=np.float64)
    _check_matrix(m, "matrix")
    axes, intrinsic = _parse_sequence(seq)
    if intrinsic:
        a, b, c = _tait_bryan_from_matrix(m, axes, np)
        return np.stack([a, b, c], -1)
    # extrinsic 'ijk' == intrinsic 'kji' with the angles reversed
    a, b, c = _tait_bryan_from_matrix(m, axes[::-1], np)
    return np.stack([c, b, a], -1)


def quat_multiply(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Hamilton product, (..., 4) wxyz each; ``quat_to_matrix(q1*q2) = R1 @ R2``."""
    w1, x1, y1, z1 = np.moveaxis(np.asarray(q1, dtype=np.float64), -1, 0)
    w2, x2, y2, z2 = np.moveaxis(np.asarray(q2, dtype=np.float64), -1, 0)
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        -1,
    )


def slerp_quat(q0: np.ndarray, q1: np.ndarray, t) -> np.ndarray:
    """Spherical linear interpolation along the shortest arc.

    q0, q1: (..., 4) wxyz; t: scalar or array broadcastable to (...). Returns (..., 4), unit.
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    _check_last(q0, 4, "q0")
    _check_last(q1, 4, "q1")
    t = np.asarray(t, dtype=np.float64)[..., None]
    q0 = q0 / np.linalg.norm(q0, axis=-1, keepdims=True)
    q1 = q1 / np.linalg.norm(q1, axis=-1, keepdims=True)
    dot = np.sum(q0 * q1, -1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)  # shortest path: q and -q are the same rotation
    dot = np.clip(np.abs(dot), -1.0, 1.0)
    omega = np.arccos(dot)
    sin_omega = np.sin(omega)
    near = sin_omega < 1e-6
    safe = np.where(near, 1.0, sin_omega)
    w0 = np.where(near, 1.0 - t, np.sin((1.0 - t) * omega) / safe)
    w1 = np.where(near, t, np.sin(t * omega) / safe)
    out = w0 * q0 + w1 * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def slerp_matrix(r0: np.ndarray, r1: np.ndarray, t) -> np.ndarray:
    """Geodesic interpolation ``R0 @ exp(t * log(R0^T R1))``: (..., 3, 3) each -> (..., 3, 3)."""
    r0 = np.asarray(r0, dtype=np.float64)
    r1 = np.asarray(r1, dtype=np.float64)
    rel = matrix_to_axis_angle(np.swapaxes(r0, -1, -2) @ r1)
    t = np.asarray(t, dtype=np.float64)[..., None]
    return r0 @ axis_angle_to_matrix(t * rel)


# ----------------------------------------------------------------------------------------
# torch
# ----------------------------------------------------------------------------------------


def _skew_torch(v: torch.Tensor) -> torch.Tensor:
    zero = torch.zeros_like(v[..., 0])
    x, y, z = v.unbind(-1)
    return torch.stack(
        [torch.stack([zero, -z, y], -1), torch.stack([z, zero, -x], -1), torch.stack([-y, x, zero], -1)], -2
    )


def axis_angle_to_matrix_torch(axis_angle: torch.Tensor) -> torch.Tensor:
    """Rodrigues' formula, differentiable at 0. (..., 3) -> (..., 3, 3)."""
    _check_last(axis_angle, 3, "axis_angle")
    theta2 = (axis_angle * axis_angle).sum(-1)
    small = theta2 < _SMALL_ANGLE**2
    safe2 = torch.where(small, torch.ones_like(theta2), theta2)
    safe = safe2.sqrt()
    a = torch.where(small, 1.0 - theta2 / 6.0, torch.sin(safe) / safe)
    b = torch.where(small, 0.5 - theta2 / 24.0, (1.0 - torch.cos(safe)) / safe2)
    k = _skew_torch(axis_angle)
    eye = torch.eye(3, dtype=axis_angle.dtype, device=axis_angle.device).expand(k.shape)
    return eye + a[..., None, None] * k + b[..., None, None] * (k @ k)


def axis_angle_to_quat_torch(axis_angle: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 4) wxyz."""
    _check_last(axis_angle, 3, "axis_angle")
    theta2 = (axis_angle * axis_angle).sum(-1)
    small = theta2 < _SMALL_ANGLE**2
    safe = torch.where(small, torch.ones_like(theta2), theta2).sqrt()
    theta = torch.where(small, torch.zeros_like(theta2), safe)
    half_sinc = torch.where(small, 0.5 - theta2 / 48.0, torch.sin(0.5 * safe) / safe)
    return torch.cat([torch.cos(0.5 * theta)[..., None], axis_angle * half_sinc[..., None]], -1)


def quat_to_axis_angle_torch(quat: torch.Tensor) -> torch.Tensor:
    """(..., 4) wxyz -> (..., 3), angle in [0, pi]."""
    _check_last(quat, 4, "quat")
    q = quat / quat.norm(dim=-1, keepdim=True)
    q = torch.where(q[..., :1] < 0, -q, q)
    w, v = q[..., 0], q[..., 1:]
    s2 = (v * v).sum(-1)
    small = s2 < _SMALL_ANGLE**2
    s = torch.where(small, torch.ones_like(s2), s2).sqrt()
    angle = 2.0 * torch.atan2(s, w)
    w_safe = w.clamp_min(1e-12)
    factor = torch.where(small, 2.0 / w_safe * (1.0 - s2 / (3.0 * w_safe * w_safe)), angle / s)
    return v * factor[..., None]


def quat_to_matrix_torch(quat: torch.Tensor) -> torch.Tensor:
    """(..., 4) wxyz (normalised here) -> (..., 3, 3)."""
    _check_last(quat, 4, "quat")
    q = quat / quat.norm(dim=-1, keepdim=True)
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        [
            torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            torch.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat_torch(matrix: torch.Tensor) -> torch.Tensor:
    """Shepperd's method, differentiable: (..., 3, 3) -> (..., 4) wxyz, w >= 0."""
    _check_matrix(matrix, "matrix")
    m = matrix
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    tr = m00 + m11 + m22
    four_sq = torch.stack([1 + tr, 1 + 2 * m00 - tr, 1 + 2 * m11 - tr, 1 + 2 * m22 - tr], -1)
    r21, r12 = m[..., 2, 1], m[..., 1, 2]
    r02, r20 = m[..., 0, 2], m[..., 2, 0]
    r10, r01 = m[..., 1, 0], m[..., 0, 1]
    cand = torch.stack(
        [
            torch.stack([four_sq[..., 0], r21 - r12, r02 - r20, r10 - r01], -1),
            torch.stack([r21 - r12, four_sq[..., 1], r01 + r10, r02 + r20], -1),
            torch.stack([r02 - r20, r01 + r10, four_sq[..., 2], r12 + r21], -1),
            torch.stack([r10 - r01, r02 + r20, r12 + r21, four_sq[..., 3]], -1),
        ],
        -2,
    )
    best = four_sq.argmax(-1)
    idx = best[..., None, None].expand(*best.shape, 1, 4)
    q = torch.gather(cand, -2, idx)[..., 0, :]
    q = q / q.norm(dim=-1, keepdim=True)
    return torch.where(q[..., :1] < 0, -q, q)


def matrix_to_axis_angle_torch(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 3), via the quaternion."""
    return quat_to_axis_angle_torch(matrix_to_quat_torch(matrix))


def rot6d_to_matrix_torch(rot6d: torch.Tensor) -> torch.Tensor:
    """(..., 6) = [c0; c1] -> (..., 3, 3) by Gram-Schmidt."""
    _check_last(rot6d, 6, "rot6d")
    a, b = rot6d[..., :3], rot6d[..., 3:]
    c0 = a / a.norm(dim=-1, keepdim=True)
    b = b - (c0 * b).sum(-1, keepdim=True) * c0
    c1 = b / b.norm(dim=-1, keepdim=True)
    c2 = torch.linalg.cross(c0, c1, dim=-1)
    return torch.stack([c0, c1, c2], -1)


def matrix_to_rot6d_torch(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 6) = [first column; second column]."""
    _check_matrix(matrix, "matrix")
    return torch.cat([matrix[..., :, 0], matrix[..., :, 1]], -1)


def _elementary_torch(axis: int, angle: torch.Tensor) -> torch.Tensor:
    c, s = torch.cos(angle), torch.sin(angle)
    one, zero = torch.ones_like(angle), torch.zeros_like(angle)
    if axis == 0:
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == 1:
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    else:
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return torch.stack([torch.stack(r, -1) for r in rows], -2)


def euler_to_matrix_torch(angles: torch.Tensor, seq: str = "XYZ") -> torch.Tensor:
    """(..., 3) -> (..., 3, 3); see module docstring for ``seq``."""
    _check_last(angles, 3, "angles")
    axes, intrinsic = _parse_sequence(seq)
    mats = [_elementary_torch(ax, angles[..., i]) for i, ax in enumerate(axes)]
    return mats[0] @ mats[1] @ mats[2] if intrinsic else mats[2] @ mats[1] @ mats[0]


def matrix_to_euler_torch(matrix: torch.Tensor, seq: str = "XYZ") -> torch.Tensor:
    """(..., 3, 3) -> (..., 3), differentiable away from gimbal lock."""
    _check_matrix(matrix, "matrix")
    axes, intrinsic = _parse_sequence(seq)
    if intrinsic:
        a, b, c = _tait_bryan_from_matrix(matrix, axes, torch)
        return torch.stack([a, b, c], -1)
    a, b, c = _tait_bryan_from_matrix(matrix, axes[::-1], torch)
    return torch.stack([c, b, a], -1)


def slerp_quat_torch(q0: torch.Tensor, q1: torch.Tensor, t) -> torch.Tensor:
    """Shortest-arc SLERP. q0, q1: (..., 4); t: float or tensor broadcastable to (...)."""
    _check_last(q0, 4, "q0")
    _check_last(q1, 4, "q1")
    t = torch.as_tensor(t, dtype=q0.dtype, device=q0.device)[..., None]
    q0 = q0 / q0.norm(dim=-1, keepdim=True)
    q1 = q1 / q1.norm(dim=-1, keepdim=True)
    dot = (q0 * q1).sum(-1, keepdim=True)
    q1 = torch.where(dot < 0, -q1, q1)
    dot = dot.abs().clamp(max=1.0 - 1e-12)
    omega = torch.acos(dot)
    sin_omega = torch.sin(omega)
    near = sin_omega < 1e-6
    safe = torch.where(near, torch.ones_like(sin_omega), sin_omega)
    w0 = torch.where(near, 1.0 - t, torch.sin((1.0 - t) * omega) / safe)
    w1 = torch.where(near, t.expand_as(w0), torch.sin(t * omega) / safe)
    out = w0 * q0 + w1 * q1
    return out / out.norm(dim=-1, keepdim=True)


def slerp_matrix_torch(r0: torch.Tensor, r1: torch.Tensor, t) -> torch.Tensor:
    """``R0 @ exp(t * log(R0^T R1))``: (..., 3, 3) each -> (..., 3, 3)."""
    rel = matrix_to_axis_angle_torch(r0.transpose(-1, -2) @ r1)
    t = torch.as_tensor(t, dtype=r0.dtype, device=r0.device)[..., None]
    return r0 @ axis_angle_to_matrix_torch(t * rel)
