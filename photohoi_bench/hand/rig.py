"""The rig: a frozen holder of the rest geometry buffers (no maths beyond building them)."""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass, field

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.hand import anatomy, mesh
from photohoi_bench.hand.constants import BONE_END, JOINT_NAMES, NUM_JOINTS, PARENTS, SIDES
from photohoi_bench.hand.shape import NUM_SHAPE, THICKNESS, check_shape, deform_rest

logger = logging.getLogger(__name__)

# Reflection across the x = 0 plane of the hand frame (right <-> left).
MIRROR = np.diag([-1.0, 1.0, 1.0])


@dataclass(frozen=True, eq=False)
class Capsule:
    """A self-collision capsule attached to ``joint``: segment start/end (3,) in the REST hand
    frame (metres, scale applied) and radius (m)."""

    joint: int
    start: np.ndarray
    end: np.ndarray
    radius: float
    name: str


@dataclass(frozen=True, eq=False)
class HandRig:
    """Rest-pose buffers of a MANO-like hand (all at the rig's ``scale``; read-only arrays).

    side: "right" or "left". scale: hand size factor (1 = mean adult), already applied to every
    length below; ``forward`` applies a further per-sample scale from the params.
    joints (16, 3), tips (5, 3) [thumb, index, middle, ring, pinky], vertices (V, 3),
    faces (F, 3) outward winding, weights (V, 16), radii (16,) segment tube radii,
    frames (16, 3, 3) anatomical joint frames (columns twist, spread, bend axes, in the hand
    frame), limits (16, 3, 2) radians (lo, hi) per (twist, spread, bend), euler_sequence, capsules,
    ignore_pairs (pairs of capsule indices never tested for self-collision), anchors
    (name -> vertex ids), shape (NUM_SHAPE,) the hand shape the buffers were built for
    (``hand.shape.HAND_SHAPE_NAMES``; zeros = the default hand).
    """

    side: str
    scale: float
    joints: np.ndarray
    tips: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    weights: np.ndarray
    radii: np.ndarray
    frames: np.ndarray
    limits: np.ndarray
    euler_sequence: str
    capsules: tuple[Capsule, ...]
    ignore_pairs: tuple[tuple[int, int], ...]
    anchors: dict[str, np.ndarray] = field(default_factory=dict)
    shape: np.ndarray = field(default_factory=lambda: _readonly(np.zeros(NUM_SHAPE)))

    @property
    def num_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def mirror_sign(self) -> float:
        """+1 for right, -1 for left (the sign of x of the fingers)."""
        return 1.0 if self.side == "right" else -1.0


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _build_capsules(joints: np.ndarray, tips: np.ndarray, radii: np.ndarray, scale: float, mirror: bool,
                    palm_capsules=None):
    ends = np.concatenate([joints, tips], 0)
    reflect = MIRROR if mirror else np.eye(3)
    caps = []
    for k, (a, b, r) in enumerate(anatomy.palm_capsules() if palm_capsules is None else palm_capsules):
        caps.append(Capsule(0, reflect @ a * scale, reflect @ b * scale, r * scale, f"palm{k}"))
    for jid in range(1, NUM_JOINTS):
        caps.append(Capsule(jid, joints[jid], ends[BONE_END[jid]], float(radii[jid]), JOINT_NAMES[jid]))
    # never tested: capsules on the same or on parent/child segments (they touch at the joint)
    ignore = []
    for i in range(len(caps)):
        for k in range(i + 1, len(caps)):
            ji, jk = caps[i].joint, caps[k].joint
            if ji == jk or PARENTS[ji] == jk or PARENTS[jk] == ji:
                ignore.append((i, k))
    return tuple(caps), tuple(ignore)


@functools.lru_cache(maxsize=8)
def default_rig(side: str = "right", scale: float = 1.0) -> HandRig:
    """The procedural MANO-like rig. Cached: the returned rig and its arrays are read-only.

    side: "right" or "left" (the left hand is the right mirrored across x = 0, faces flipped).
    scale: hand size factor, 1.0 = mean adult (hand length ~0.187 m).
    """
    if side not in SIDES:
        raise SchemaError(f"side: expected one of {SIDES}, got {side!r}")
    if not (0.3 <= float(scale) <= 3.0):
        raise SchemaError(f"scale: expected a hand size factor in [0.3, 3], got {scale}")
    scale = float(scale)
    joints, tips = anatomy.rest_skeleton()
    radii = anatomy.segment_radii()
    palm = anatomy.palm_centres()
    vertices, faces = mesh.build_surface(joints, tips, radii, palm, anatomy.PALM_RADIUS)
    weights = mesh.skinning_weights(vertices, joints, tips, radii, palm, anatomy.PALM_RADIUS)
    anchors = mesh.contact_anchors(vertices, joints, tips)
    frames = anatomy.anatomical_frames()
    joints, tips, vertices, radii = joints * scale, tips * scale, vertices * scale, radii * scale
    joints, tips, vertices, faces, frames = _to_side(side, joints, tips, vertices, faces, frames)
    capsules, ignore = _build_capsules(joints, tips, radii, scale, mirror=side == "left")
    logger.debug("built %s hand rig: %d vertices, %d faces", side, len(vertices), len(faces))
    return HandRig(
        side=side,
        scale=scale,
        joints=_readonly(joints),
        tips=_readonly(tips),
        vertices=_readonly(vertices),
        faces=_readonly(faces.astype(np.int64)),
        weights=_readonly(weights),
        radii=_readonly(radii),
        frames=_readonly(frames),
        limits=_readonly(np.deg2rad(anatomy.joint_limits_deg())),
        euler_sequence=anatomy.EULER_SEQUENCE,
        capsules=capsules,
        ignore_pairs=ignore,
        anchors={k: _readonly(v) for k, v in anchors.items()},
    )


def _to_side(side: str, joints, tips, vertices, faces, frames):
    """The right hand's rest buffers, or their mirror image for the left hand (the default and the
    shaped rigs mirror alike)."""
    if side != "left":
        return joints, tips, vertices, faces, frames
    faces = faces[:, ::-1]  # a reflection flips orientation; keep normals outward
    # -M A keeps the frame right-handed and makes mirrored poses have the same Euler angles
    frames = -MIRROR[None] @ frames
    frames[0] = np.eye(3)
    return joints @ MIRROR, tips @ MIRROR, vertices @ MIRROR, faces, frames


@functools.lru_cache(maxsize=64)
def _shaped_rig(side: str, scale: float, shape: tuple[float, ...]) -> HandRig:
    base = default_rig("right", 1.0)
    sh = np.asarray(shape, np.float64)
    joints, tips, vertices, radii, palm_map = deform_rest(sh, base.joints, base.tips, base.vertices, base.weights,
                                                          base.radii)
    thick = float(np.exp(sh[THICKNESS]))
    palm_caps = [(palm_map(a[None])[0], palm_map(b[None])[0], r * thick) for a, b, r in anatomy.palm_capsules()]
    faces, frames = np.array(base.faces), np.array(base.frames)
    joints, tips, vertices, radii = joints * scale, tips * scale, vertices * scale, radii * scale
    joints, tips, vertices, faces, frames = _to_side(side, joints, tips, vertices, faces, frames)
    capsules, ignore = _build_capsules(joints, tips, radii, scale, mirror=side == "left", palm_capsules=palm_caps)
    return HandRig(
        side=side,
        scale=scale,
        joints=_readonly(joints),
        tips=_readonly(tips),
        vertices=_readonly(vertices),
        faces=_readonly(faces.astype(np.int64)),
        weights=base.weights,
        radii=_readonly(radii),
        frames=_readonly(frames),
        limits=base.limits,
        euler_sequence=base.euler_sequence,
        capsules=capsules,
        ignore_pairs=ignore,
        anchors=dict(base.anchors),
        shape=_readonly(sh.copy()),
    )


def rig_for(side: str = "right", scale: float = 1.0, shape=None) -> HandRig:
    """The rig of a hand of the given shape (``hand.shape``; None or zeros: ``default_rig`` itself,
    the very same object). Cached per (side, scale, shape); read-only like ``default_rig``.

    The shaped rig has the default's topology, skinning weights, joint frames, limits and anchor
    vertex ids; its joints, tips, vertices, radii and capsules follow the shape
    (``hand.shape.deform_rest``)."""
    if shape is None or not np.any(check_shape(shape)):
        # the same cache entry as the usual default_rig(side) call when the scale is 1
        return default_rig(side) if float(scale) == 1.0 else default_rig(side, scale)
    sh = check_shape(shape).reshape(-1)
    if side not in SIDES:
        raise SchemaError(f"side: expected one of {SIDES}, got {side!r}")
    if not (0.3 <= float(scale) <= 3.0):
        raise SchemaError(f"scale: expected a hand size factor in [0.3, 3], got {scale}")
    return _shaped_rig(side, float(scale), tuple(float(x) for x in sh))
