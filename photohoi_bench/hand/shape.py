"""Hand shape: the proportions a person's hand varies in, as a small named vector.

``shape`` (S,) = (B, S) with S = NUM_SHAPE, layout :data:`HAND_SHAPE_NAMES`; zeros = the default
procedural rig (:func:`photohoi_bench.hand.rig.default_rig`), so every record without a shape is
the hand it always was. Entries (right-hand frame: x distal, y dorsal, z ulnar; the left hand is
mirrored):

- ``palm_length``, ``palm_width``: log factors on the x (resp. z) coordinates of the finger bases
  (MCPs, thumb CMC) and of the palm slab;
- ``thickness``: log factor on every segment radius and on the palm's half-thickness;
- ``<finger><k>_length`` (finger in thumb, index, middle, ring, pinky; k = 1, 2, 3 proximal to
  distal; thumb1 = the metacarpal CMC->MCP, the third segment runs to the fingertip surface):
  log factors on the joint-to-joint lengths;
- ``<finger>_base_{x,y,z}``: offsets (metres) of the finger's base joint (MCP, thumb CMC) from
  where palm length and width put it. Real metacarpal heads lie on an arch, not a plane, and
  their spacing varies; the offsets say so. The whole finger moves with its base.

Prior (:func:`shape_prior_nll`): independent Gaussians, zero mean, sds :data:`SHAPE_PRIOR_SD`,
with hard bounds :data:`SHAPE_BOUNDS` (4 sd). The sds are on PROPORTIONS (the overall size is the
separate ``scale``) and come from published anthropometry:
- palm length / breadth: coefficient of variation about 5-6 % in adults (ANSUR II 2012: hand
  breadth sd 4.6 mm on a mean of 84 mm; palm length sd 5.5 mm on 108 mm; Greiner 1991,
  NATICK/TR-92/011); once the hand length is factored out the residual CV is smaller, we keep
  0.05;
- phalanx lengths: sd about 7-9 % of the mean per bone in radiographic measurements (Buryanov &
  Kotiuk 2010, Int. J. Morphol. 28(3):755-758; Alexander & Viktor 2010), we use 0.08;
- finger breadth / palm thickness: CV about 7-8 % (ANSUR II finger breadths at the PIP, sd
  1.1-1.3 mm on 17-21 mm), we use 0.08;
- base offsets: 4 mm (the spread of MCP head positions about the mean transverse arch, of the
  order of the metacarpal head radius; DeMonbrun & Pal 2016 arch studies report arch depth sds of
  3-5 mm).

The deformation of the rest buffers is a pure function (:func:`deform_rest`, numpy, and
:func:`shaped_skeleton_torch`, batched torch for the fit): every rest point owned by a segment is
moved by that segment's affine map (base translation, axial length factor, radial thickness
factor about the rest bone axis), blended with the rig's skinning weights, so the shaped surface
stays closed; palm points follow the palm's map plus a smooth (Gaussian RBF) interpolation of the
base offsets.
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.hand.constants import FINGER_JOINTS, NUM_JOINTS, TIP_NAMES

#: fingers in keypoint order (the order of the per-finger shape entries)
SHAPE_FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "pinky")

HAND_SHAPE_NAMES: tuple[str, ...] = (
    ("palm_length", "palm_width", "thickness")
    + tuple(f"{f}{k}_length" for f in SHAPE_FINGERS for k in (1, 2, 3))
    + tuple(f"{f}_base_{a}" for f in SHAPE_FINGERS for a in "xyz")
)
NUM_SHAPE = len(HAND_SHAPE_NAMES)

PALM_LENGTH, PALM_WIDTH, THICKNESS = 0, 1, 2
#: (5, 3) index of the length factor of each finger's segments (SHAPE_FINGERS order)
LENGTH_INDEX = np.arange(3, 18).reshape(5, 3)
#: (5, 3) index of each finger's base offset (x, y, z)
BASE_INDEX = np.arange(18, 33).reshape(5, 3)

LOG_FACTOR_SD_PALM = 0.05
LOG_FACTOR_SD_LENGTH = 0.08
LOG_FACTOR_SD_THICKNESS = 0.08
BASE_OFFSET_SD_M = 0.004
#: bounds of every entry about the prior mean, in prior sds
BOUND_SDS = 4.0

SHAPE_PRIOR_SD = np.concatenate([
    [LOG_FACTOR_SD_PALM, LOG_FACTOR_SD_PALM, LOG_FACTOR_SD_THICKNESS],
    np.full(15, LOG_FACTOR_SD_LENGTH),
    np.full(15, BASE_OFFSET_SD_M),
])

# The MANO mean hand in these terms (``hand.mano_frame.mano_rest_shape``, closed form from MANO's
# rest skeleton as measured on the DexYCB labels; a test keeps the two equal). MANO's mean shape
# is a population mean of hand scans (Romero et al. 2017), but its regressed joints are not
# anatomical joint centres: its DIP sits proximal (distal segments 10-35 % longer, proximal
# phalanges 13-36 % shorter than the rig's), its thumb CMC 10 mm more distal. So keypoints
# computed from MANO are best fitted with the prior centred here ("mano"); "rig" centres it on
# the rig's own anatomy (zeros). Up to 5.6 prior sds from the rig: the two conventions differ by
# more than people do.
MANO_MEAN_SHAPE = np.array([
    -0.0252, 0.23205, 0.0,
    -0.40156, -0.13451, 0.34639, -0.1924, -0.05743, 0.09408, -0.33817, -0.18454, 0.32109,
    -0.3759, -0.0855, 0.30519, -0.4468, -0.00272, 0.13223,
    0.00459, -0.01552, -0.00311, 0.00229, -0.0052, 0.00958, 0.00544, -0.00148, 0.0084,
    -0.00163, -0.00396, 0.00775, -0.00824, -0.00994, 0.00285,
])

#: named prior means (fit_keypoints(prior_mean=...))
PRIOR_MEANS = {"rig": np.zeros(len(MANO_MEAN_SHAPE)), "mano": MANO_MEAN_SHAPE}


def _box(m: np.ndarray) -> np.ndarray:
    return np.stack([m - BOUND_SDS * SHAPE_PRIOR_SD, m + BOUND_SDS * SHAPE_PRIOR_SD], -1)


def shape_bounds(prior_mean=None) -> np.ndarray:
    """(NUM_SHAPE, 2) box of plausible shapes about a prior mean: mean +- BOUND_SDS sd, within
    SHAPE_BOUNDS (the shapes a record may carry)."""
    b = _box(prior_mean_vector(prior_mean))
    return np.stack([np.maximum(b[:, 0], SHAPE_BOUNDS[:, 0]), np.minimum(b[:, 1], SHAPE_BOUNDS[:, 1])], -1)


def prior_mean_vector(prior_mean=None) -> np.ndarray:
    """A named prior mean ("rig", "mano"), an array (NUM_SHAPE,), or None (= "rig")."""
    if prior_mean is None:
        return PRIOR_MEANS["rig"]
    if isinstance(prior_mean, str):
        if prior_mean not in PRIOR_MEANS:
            raise SchemaError(f"prior_mean: expected one of {sorted(PRIOR_MEANS)} or a ({NUM_SHAPE},) array, got {prior_mean!r}")
        return PRIOR_MEANS[prior_mean]
    m = np.asarray(prior_mean, np.float64)
    if m.shape != (NUM_SHAPE,) or not np.all(np.isfinite(m)):
        raise SchemaError(f"prior_mean: expected shape ({NUM_SHAPE},) finite, got {m.shape}")
    return m


#: every shape a record may carry: the union of the boxes about the named prior means
SHAPE_BOUNDS = np.stack([np.minimum(*(_box(m)[:, 0] for m in PRIOR_MEANS.values())),
                         np.maximum(*(_box(m)[:, 1] for m in PRIOR_MEANS.values()))], -1)

#: width (m) of the Gaussian RBF that spreads the base offsets over the palm slab
PALM_RBF_WIDTH_M = 0.025
#: palm points at the wrist end that the base offsets never move (x, z), right hand
_PALM_FIXED_XZ = ((0.0, -0.016), (0.0, 0.018))

# finger -> (joint ids proximal to distal, tip index in TIP_NAMES order)
_FINGER_TIP = {f: TIP_NAMES.index(f"{f}_tip") for f in SHAPE_FINGERS}


def zero_shape() -> np.ndarray:
    """(NUM_SHAPE,) the default hand."""
    return np.zeros(NUM_SHAPE)


def check_shape(shape, name: str = "shape") -> np.ndarray:
    """Validate a (NUM_SHAPE,) or (B, NUM_SHAPE) shape vector (finite, within SHAPE_BOUNDS up to
    rounding) -> float64 array."""
    a = np.asarray(shape, np.float64)
    if a.shape[-1:] != (NUM_SHAPE,) or a.ndim > 2:
        raise SchemaError(f"{name}: expected shape ({NUM_SHAPE},) or (B, {NUM_SHAPE}) (HAND_SHAPE_NAMES), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise SchemaError(f"{name}: contains NaN or inf")
    tol = 1e-9
    bad = (a < SHAPE_BOUNDS[:, 0] - tol) | (a > SHAPE_BOUNDS[:, 1] + tol)
    if np.any(bad):
        k = int(np.nonzero(bad.reshape(-1, NUM_SHAPE).any(0))[0][0])
        raise SchemaError(f"{name}: {HAND_SHAPE_NAMES[k]} outside its anatomical bounds "
                          f"[{SHAPE_BOUNDS[k, 0]:.4g}, {SHAPE_BOUNDS[k, 1]:.4g}]")
    return a


def _is_torch(x) -> bool:
    return type(x).__module__.startswith("torch")  # torch is imported only where tensors are used


def clamp_shape(shape):
    """Project a shape (numpy or torch, (..., NUM_SHAPE)) into SHAPE_BOUNDS."""
    if _is_torch(shape):
        import torch

        b = torch.as_tensor(SHAPE_BOUNDS, dtype=shape.dtype, device=shape.device)
        return torch.maximum(torch.minimum(shape, b[:, 1]), b[:, 0])
    return np.clip(shape, SHAPE_BOUNDS[:, 0], SHAPE_BOUNDS[:, 1])


def shape_prior_nll(shape, prior_mean=None):
    """(..., NUM_SHAPE) -> (...,) 0.5 * sum(((shape - mean) / sd)^2), the Gaussian prior's negative
    log density up to a constant (numpy or torch)."""
    m = prior_mean_vector(prior_mean)
    if _is_torch(shape):
        import torch

        sd = torch.as_tensor(SHAPE_PRIOR_SD, dtype=shape.dtype, device=shape.device)
        return 0.5 * (((shape - torch.as_tensor(m, dtype=shape.dtype, device=shape.device)) / sd) ** 2).sum(-1)
    return 0.5 * (((np.asarray(shape) - m) / SHAPE_PRIOR_SD) ** 2).sum(-1)


def shape_dict(shape) -> dict[str, float]:
    """{name: value} of a (NUM_SHAPE,) shape (for reports)."""
    return {n: float(v) for n, v in zip(HAND_SHAPE_NAMES, np.asarray(shape, np.float64).reshape(-1))}


# ---- the skeleton (torch, batched; the fit's forward model) --------------------------------


def _finger_tables(rest_joints: np.ndarray, rest_tips: np.ndarray):
    """Per finger (SHAPE_FINGERS order): base (3,), unit rest direction (3,), lengths (3,)."""
    base, direction, lengths = [], [], []
    for f in SHAPE_FINGERS:
        jids = FINGER_JOINTS[f]
        pts = np.vstack([rest_joints[list(jids)], rest_tips[_FINGER_TIP[f]][None]])
        seg = np.diff(pts, axis=0)
        ln = np.linalg.norm(seg, axis=1)
        base.append(pts[0])
        direction.append(seg[0] / ln[0])
        lengths.append(ln)
    return np.array(base), np.array(direction), np.array(lengths)


def shaped_skeleton(shape: np.ndarray, rest_joints: np.ndarray, rest_tips: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Numpy twin of :func:`shaped_skeleton_torch` for one hand: shape (NUM_SHAPE,) ->
    joints (16, 3), tips (5, 3)."""
    base, direction, lengths = _finger_tables(np.asarray(rest_joints), np.asarray(rest_tips))
    shape = np.asarray(shape, np.float64)
    new_base = base * np.array([np.exp(shape[PALM_LENGTH]), 1.0, np.exp(shape[PALM_WIDTH])]) + shape[BASE_INDEX]
    along = np.cumsum(lengths * np.exp(shape[LENGTH_INDEX]), -1)
    joints = np.tile(np.asarray(rest_joints[0], np.float64), (NUM_JOINTS, 1))
    tips = np.zeros((5, 3))
    for k, f in enumerate(SHAPE_FINGERS):
        pts = np.vstack([new_base[k], new_base[k] + along[k][:, None] * direction[k]])
        joints[list(FINGER_JOINTS[f])] = pts[:3]
        tips[_FINGER_TIP[f]] = pts[3]
    return joints, tips


def shaped_skeleton_torch(shape, rest_joints: np.ndarray, rest_tips: np.ndarray):
    """Rest joints and tips of shaped RIGHT hands at scale 1 (batched, differentiable).

    shape (B, NUM_SHAPE); rest_joints (16, 3), rest_tips (5, 3): the default right rig at scale 1
    (straight fingers, as built by ``anatomy.rest_skeleton``) -> joints (B, 16, 3),
    tips (B, 5, 3) in TIP_NAMES order.
    """
    import torch

    dt, dev = shape.dtype, shape.device
    base, direction, lengths = (torch.as_tensor(np.array(a), dtype=dt, device=dev)
                               for a in _finger_tables(np.asarray(rest_joints), np.asarray(rest_tips)))
    bsz = shape.shape[0]
    palm = torch.stack([shape[:, PALM_LENGTH].exp(), torch.ones_like(shape[:, 0]), shape[:, PALM_WIDTH].exp()], -1)
    new_base = base[None] * palm[:, None] + shape[:, BASE_INDEX.reshape(-1)].reshape(bsz, 5, 3)
    seg = lengths[None] * shape[:, LENGTH_INDEX.reshape(-1)].reshape(bsz, 5, 3).exp()  # (B, 5, 3)
    along = torch.cumsum(seg, -1)  # distance of joints 2, 3 and the tip from the base
    pts = torch.cat([new_base[:, :, None], new_base[:, :, None] + along[..., None] * direction[None, :, None]], 2)
    joints = [torch.as_tensor(np.array(rest_joints[0]), dtype=dt, device=dev).expand(bsz, 3)] * NUM_JOINTS
    tips = [None] * 5
    for k, f in enumerate(SHAPE_FINGERS):
        for i, jid in enumerate(FINGER_JOINTS[f]):
            joints[jid] = pts[:, k, i]
        tips[_FINGER_TIP[f]] = pts[:, k, 3]
    return torch.stack(joints, 1), torch.stack(tips, 1)


# ---- the rest buffers (numpy; builds a shaped rig) -----------------------------------------


def _segment_affines(shape: np.ndarray, joints: np.ndarray, tips: np.ndarray) -> np.ndarray:
    """Per joint j: (A_j (3, 3), J_j, J'_j) with x' = A_j (x - J_j) + J'_j for rest points owned by
    segment j (joint 0: the palm's linear part about the wrist)."""
    _, direction, _ = _finger_tables(joints, tips)
    th = np.exp(shape[THICKNESS])
    a = np.zeros((NUM_JOINTS, 3, 3))
    a[0] = np.diag([np.exp(shape[PALM_LENGTH]), th, np.exp(shape[PALM_WIDTH])])
    for k, f in enumerate(SHAPE_FINGERS):
        u = direction[k]
        uu = np.outer(u, u)
        for i, jid in enumerate(FINGER_JOINTS[f]):
            a[jid] = np.exp(shape[LENGTH_INDEX[k, i]]) * uu + th * (np.eye(3) - uu)
    return a


def _palm_offsets(points: np.ndarray, shape: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(N, 3) displacement of palm points: Gaussian-RBF interpolation (in the palm's x-z plane,
    exact at the centres) of the five base offsets, pinned to zero at the wrist end of the palm."""
    bases = np.array([joints[FINGER_JOINTS[f][0]] for f in SHAPE_FINGERS])[:, [0, 2]]
    centres = np.vstack([bases, np.array(_PALM_FIXED_XZ)])
    values = np.vstack([shape[BASE_INDEX], np.zeros((len(_PALM_FIXED_XZ), 3))])

    def kernel(p: np.ndarray) -> np.ndarray:
        d2 = ((p[:, None] - centres[None]) ** 2).sum(-1)
        return np.exp(-0.5 * d2 / PALM_RBF_WIDTH_M**2)

    coeffs = np.linalg.solve(kernel(centres), values)
    return kernel(np.asarray(points)[:, [0, 2]]) @ coeffs


def deform_rest(shape, joints: np.ndarray, tips: np.ndarray, vertices: np.ndarray, weights: np.ndarray,
                radii: np.ndarray):
    """Shaped rest buffers of the RIGHT hand at scale 1 (pure numpy).

    shape (NUM_SHAPE,); joints (16, 3), tips (5, 3), vertices (V, 3), weights (V, 16), radii (16,)
    of the default right rig at scale 1 -> (joints', tips', vertices', radii', palm_map) where
    ``palm_map(points (N, 3)) -> (N, 3)`` moves palm-owned points (used for the palm capsules).
    Vertices: x' = sum_j w_j (A_j (x - J_j) + J'_j), the palm term plus its RBF offsets.
    """
    shape = check_shape(shape).reshape(NUM_SHAPE)
    new_joints, new_tips = shaped_skeleton(shape, joints, tips)
    a = _segment_affines(shape, joints, tips)

    def palm_map(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, np.float64)
        return (p - joints[0]) @ a[0].T + new_joints[0] + _palm_offsets(p, shape, joints)

    per_joint = np.einsum("jik,jvk->jvi", a, vertices[None] - joints[:, None]) + new_joints[:, None]  # (16, V, 3)
    per_joint[0] = palm_map(vertices)
    new_vertices = np.einsum("vj,jvi->vi", weights, per_joint)
    new_radii = radii * np.exp(shape[THICKNESS])
    return new_joints, new_tips, new_vertices, new_radii, palm_map


def _check_layout() -> None:
    from photohoi_bench.core.types import NUM_HAND_SHAPE

    if NUM_HAND_SHAPE != NUM_SHAPE:
        raise RuntimeError(f"core.types.NUM_HAND_SHAPE = {NUM_HAND_SHAPE} but hand.shape has {NUM_SHAPE} entries")


_check_layout()
