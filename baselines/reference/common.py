"""Shared pieces of the reference re-implementations: the object as a point set, the grasp
vector, the world transform of a predicted grasp, the PointNet-style encoder, NPZ weights.

Frames. The learned models work in the *model frame* of an object: its canonical frame (z up,
support at z = 0, the scene's scale applied) shifted so that the xy centroid of its surface
samples is at the origin (so a model sees no absolute xy offset). A grasp there is the vector

    x = [hand_pose (45) axis-angle, wrist rot6d (6), wrist position (3) * POS_SCALE]   (54,)

(``hand.params`` conventions: wrist rotation and the wrist joint's position). The dataset's
grasps (``datagen.dataset``: canonical frame) are turned into it by :func:`grasp_vectors`, and a
predicted vector into a world :class:`~photohoi_bench.methods.motion.Grasp` at the object's first
trajectory pose by :func:`vector_to_world_grasp`.

Nothing here imports ``photohoi_bench.sim`` or ``photohoi_bench.metrics`` (the judge).
"""

from __future__ import annotations

import functools
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from photohoi_bench.core.types import ACTIONS
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import euler_to_hand_pose, hand_pose_to_euler

logger = logging.getLogger(__name__)

__all__ = [
    "GRASP_DIM", "N_POINTS", "POS_SCALE", "ObjectCloud", "PointEncoder", "WEIGHTS_DIR", "action_index",
    "clamp_to_limits", "contact_channel", "grasp_vectors", "load_state", "object_cloud", "save_state", "vector_to_world_grasp",
]

#: where the shipped weights and model cards live
WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
#: surface samples a model sees per object (a fixed subset of the dataset's M = 2048)
N_POINTS = 256
#: positions enter the networks in decimetres (object sizes ~ 0.5-3 dm: O(1) inputs)
POS_SCALE = 10.0
GRASP_DIM = 45 + 6 + 3
#: samples drawn on a scene object's surface before sub-sampling (as the data engine)
_SURFACE_SAMPLES = 2048


@dataclass(frozen=True)
class ObjectCloud:
    """A scene object as the models see it (model frame, see the module docstring).

    points (N, 3) metres, normals (N, 3) unit, affordance (6, N) int8 coarse classes per action
    (``objects.affordance``: 0 avoid, 1 neutral, 2 target), centre (3,) the model frame's origin in
    the scaled canonical frame (xy centroid, z = 0).
    """

    points: np.ndarray
    normals: np.ndarray
    affordance: np.ndarray
    centre: np.ndarray


def action_index(action: str) -> int:
    """Index of ``action`` in ``core.types.ACTIONS`` (the order of the one-hot code)."""
    return ACTIONS.index(action)


@functools.lru_cache(maxsize=64)
def _canonical_cloud(object_id: str, params_key: tuple, scale: float) -> ObjectCloud:
    from photohoi_bench.geometry.sampling import sample_surface
    from photohoi_bench.objects.affordance import affordance_classes
    from photohoi_bench.objects import get_object, object_geometry

    geom = object_geometry(object_id, dict(params_key))
    rng = np.random.default_rng(0)  # the cloud is part of the object, not of the trial
    pts, nrm, faces = sample_surface(geom.mesh, _SURFACE_SAMPLES, rng)
    parts = np.asarray(geom.face_labels, dtype=np.int32)[faces]
    pts = pts * scale
    try:
        grasp_parts = tuple(get_object(object_id).grasp_parts)
    except Exception:  # noqa: BLE001 - a user mesh has no part model: every non-bottom part
        grasp_parts = ()
    aff = np.stack([affordance_classes(a, pts, nrm, parts, geom.part_names, grasp_parts) for a in ACTIONS])
    idx = np.sort(rng.choice(len(pts), N_POINTS, replace=False))
    centre = np.array([pts[:, 0].mean(), pts[:, 1].mean(), 0.0])
    return ObjectCloud(points=pts[idx] - centre, normals=nrm[idx], affordance=aff[:, idx].astype(np.int8), centre=centre)


def object_cloud(obj) -> ObjectCloud:
    """The model-frame cloud of a scene object (its scale applied; cached per object and scale)."""
    return _canonical_cloud(obj.object_id, tuple(sorted((obj.params or {}).items())), float(obj.pose.scale))


def grasp_vectors(global_orient: np.ndarray, hand_pose: np.ndarray, transl: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Dataset grasps (canonical frame: (K, 3) axis-angle, (K, 45), (K, 3) m) -> (K, 54) model-frame
    vectors of an object whose model-frame origin is ``centre`` (3,)."""
    r6 = rot.matrix_to_rot6d(rot.axis_angle_to_matrix(np.asarray(global_orient, np.float64)))
    pos = (np.asarray(transl, np.float64) - centre) * POS_SCALE
    return np.concatenate([np.asarray(hand_pose, np.float64), r6.reshape(len(pos), 6), pos], axis=1)


def clamp_to_limits(rig, hand_pose: np.ndarray) -> np.ndarray:
    """(B, 45) axis-angle -> (B, 15, 3) rig Euler angles projected into the joint-limit boxes
    (a network's raw output may leave them; the rig's joints cannot)."""
    euler = hand_pose_to_euler(rig, np.asarray(hand_pose, np.float64).reshape(-1, 45))
    lim = np.asarray(rig.limits[1:])
    return np.clip(euler, lim[None, :, :, 0], lim[None, :, :, 1])


def vector_to_world_grasp(rig, x: np.ndarray, cloud: ObjectCloud, r0: np.ndarray, p0: np.ndarray):
    """A model-frame grasp vector (54,) -> :class:`~photohoi_bench.methods.motion.Grasp` in the world
    for the object at rotation ``r0`` (3, 3) and position ``p0`` (3,) (its canonical origin)."""
    from photohoi_bench.methods.motion import Grasp

    x = np.asarray(x, np.float64)
    euler = clamp_to_limits(rig, x[None, :45])[0]
    r_m = rot.rot6d_to_matrix(x[45:51][None])[0]
    t_obj = x[51:54] / POS_SCALE + cloud.centre
    return Grasp(wrist_rotation=r0 @ r_m, wrist_position=r0 @ t_obj + p0, euler=euler)


def euler_vector(rig, euler: np.ndarray) -> np.ndarray:
    """(15, 3) rig Euler angles -> (45,) axis-angle (the grasp vector's articulation part)."""
    return euler_to_hand_pose(rig, np.asarray(euler, np.float64)[None])[0]


class PointEncoder(nn.Module):
    """PointNet-style set encoder: a shared per-point MLP and a max-pool.

    Input (B, N, C) per-point features (position * POS_SCALE, normal, extra channels);
    output (B, N, local) per-point features and (B, width) the pooled global code.
    """

    def __init__(self, in_channels: int, local: int = 64, width: int = 128) -> None:
        super().__init__()
        self.local = nn.Sequential(nn.Linear(in_channels, 64), nn.ReLU(), nn.Linear(64, local), nn.ReLU())
        self.glob = nn.Sequential(nn.Linear(local, width), nn.ReLU(), nn.Linear(width, width))

    def forward(self, feats: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.local(feats)
        return h, self.glob(h).max(dim=1).values


def point_features(points: np.ndarray | torch.Tensor, normals, *extra) -> torch.Tensor:
    """(B, N, 6 + len(extra)) float32 network input from (B, N, 3) points (m), normals and (B, N) channels."""
    t = lambda a: torch.as_tensor(np.asarray(a) if not isinstance(a, torch.Tensor) else a, dtype=torch.float32)
    cols = [t(points) * POS_SCALE, t(normals)] + [t(e)[..., None] for e in extra]
    return torch.cat(cols, dim=-1)


def contact_channel(contact: np.ndarray | torch.Tensor):
    """Per-point contact (B, N) scaled to a maximum of 1 per object (the regressor's input; ``train``)."""
    if isinstance(contact, torch.Tensor):
        return contact / contact.max(dim=-1, keepdim=True).values.clamp_min(1e-6)
    return contact / np.maximum(contact.max(-1, keepdims=True), 1e-6)


def save_state(module: nn.Module, path: Path, extra: dict[str, np.ndarray] | None = None) -> None:
    """Write a state_dict (and extra arrays, e.g. normalisation statistics) as float32 NPZ (no pickles)."""
    arrays = {f"param/{k}": v.detach().cpu().numpy().astype(np.float32) for k, v in module.state_dict().items()}
    arrays.update({f"extra/{k}": np.asarray(v, np.float32) for k, v in (extra or {}).items()})
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)


def load_state(module: nn.Module, path: Path) -> dict[str, np.ndarray]:
    """Load the NPZ of :func:`save_state` into ``module``; returns the extra arrays."""
    with np.load(path, allow_pickle=False) as z:
        state = {k[len("param/"):]: torch.from_numpy(z[k].copy()) for k in z.files if k.startswith("param/")}
        extra = {k[len("extra/"):]: z[k].copy() for k in z.files if k.startswith("extra/")}
    module.load_state_dict(state)
    module.eval()
    return extra


def read_card(path: Path) -> dict:
    """The JSON model card next to a weights file (empty when missing)."""
    return json.loads(path.read_text()) if path.exists() else {}
