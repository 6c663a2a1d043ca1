"""Training arrays for PhotoHOI's priors, read from a grasp dataset of the data engine.

:func:`load_training_set` reads every shard (``datagen.load_shard``) into one
:class:`TrainingSet`: per shape its M surface samples and coarse affordance labels, per kept
grasp its shape, action, contact map, articulation (rig Euler angles) and wrist pose (object
frame). Shapes are split into train / validation by a hash of their id (``val_fraction``), so the
split does not depend on how many shapes the dataset holds.

:func:`batch` draws a training batch: ``points_per_sample`` of the M samples per item and a
random rotation about the vertical (gravity and the support are invariant under it; it is the
only augmentation).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

__all__ = ["TrainingSet", "batch", "load_training_set"]


@dataclass(frozen=True)
class TrainingSet:
    """points / normals (S, M, 3) f32; affordance (S, A, M) i8; applicable (S, A) bool;
    shape_ids (S,); val (S,) bool; and per grasp (G): shape (G,) i64 index into S, action (G,),
    contact (G, M) f32, theta (G, 45) rig Euler angles, wrist_r (G, 3, 3), wrist_t (G, 3) m."""

    points: np.ndarray
    normals: np.ndarray
    affordance: np.ndarray
    applicable: np.ndarray
    shape_ids: tuple[str, ...]
    val: np.ndarray
    shape: np.ndarray
    action: np.ndarray
    contact: np.ndarray
    theta: np.ndarray
    wrist_r: np.ndarray
    wrist_t: np.ndarray
    manifest: dict

    @property
    def num_grasps(self) -> int:
        return len(self.shape)

    def grasp_split(self, val: bool) -> np.ndarray:
        return np.flatnonzero(self.val[self.shape] == val)


def _is_val(shape_id: str, fraction: float) -> bool:
    h = int(hashlib.sha256(shape_id.encode()).hexdigest()[:8], 16)
    return (h % 1000) < fraction * 1000


def load_training_set(dataset_dir: str | Path, *, val_fraction: float = 0.1, max_shapes: int | None = None) -> TrainingSet:
    """All shards of ``dataset_dir`` (in manifest order; ``max_shapes`` keeps the first ones, and
    the returned manifest then lists and counts those only)."""
    from photohoi_bench.datagen import load_shard
    from photohoi_bench.datagen.dataset import DatasetError, shard_counts
    from photohoi_bench.geometry import rotations as rot
    from photohoi_bench.hand import default_rig, hand_pose_to_euler

    d = Path(dataset_dir)
    man_path = d / "manifest.json"
    if not man_path.exists():
        raise DatasetError(f"{d}: no manifest.json (make one with `photohoi-bench data generate`)")
    manifest = json.loads(man_path.read_text())
    shards = manifest["shards"][:max_shapes] if max_shapes else manifest["shards"]
    if not shards:
        raise DatasetError(f"{d}: the dataset has no shards yet")
    if max_shapes and len(shards) < max_shapes:
        # fewer shapes than asked would silently give other weights than the command names
        raise DatasetError(f"{d}: {len(shards)} shapes, fewer than the {max_shapes} asked (extend it with "
                           "`photohoi-bench data generate --shapes N`)")
    if len(shards) < len(manifest["shards"]):
        manifest = {**manifest, "shards": shards, "counts": shard_counts(shards), "shapes_used": len(shards)}
    rig = default_rig()
    pts, nrm, aff, app, ids, val = [], [], [], [], [], []
    g_shape, g_action, g_contact, g_theta, g_r, g_t = [], [], [], [], [], []
    for i, s in enumerate(shards):
        z = load_shard(d / s["file"])
        sid = json.loads(str(z["shape"]))["shape_id"]
        pts.append(z["points"])
        nrm.append(z["normals"])
        aff.append(z["affordance"])
        app.append(z["actions_applicable"])
        ids.append(sid)
        val.append(_is_val(sid, val_fraction))
        k = len(z["action"])
        if k == 0:
            continue
        g_shape.append(np.full(k, i))
        g_action.append(z["action"])
        g_contact.append(z["contact_prob"])
        g_theta.append(hand_pose_to_euler(rig, z["hand_pose"]).reshape(k, 45))
        g_r.append(rot.axis_angle_to_matrix(z["global_orient"]))
        g_t.append(z["transl"])
    cat = lambda xs, shape, dt: np.concatenate(xs).astype(dt) if xs else np.zeros(shape, dt)
    m = pts[0].shape[0]
    return TrainingSet(
        np.stack(pts).astype(np.float32), np.stack(nrm).astype(np.float32), np.stack(aff).astype(np.int8),
        np.stack(app).astype(bool), tuple(ids), np.array(val, dtype=bool),
        cat(g_shape, (0,), np.int64), cat(g_action, (0,), np.int64), cat(g_contact, (0, m), np.float32),
        cat(g_theta, (0, 45), np.float32), cat(g_r, (0, 3, 3), np.float32), cat(g_t, (0, 3), np.float32), manifest,
    )


def _yaw_matrices(angles: np.ndarray) -> np.ndarray:
    c, s = np.cos(angles), np.sin(angles)
    r = np.zeros((len(angles), 3, 3), dtype=np.float32)
    r[:, 0, 0], r[:, 0, 1], r[:, 1, 0], r[:, 1, 1], r[:, 2, 2] = c, -s, s, c, 1.0
    return r


def batch(data: TrainingSet, shapes: np.ndarray, rng: np.random.Generator, points_per_sample: int, *,
          grasps: np.ndarray | None = None, augment: bool = True) -> dict[str, torch.Tensor]:
    """Tensors of one batch: ``shapes`` (B,) shape indices (and ``grasps`` (B,) grasp indices
    when the items are grasps). Keys: points, normals (B, P, 3); idx (B, P) the sampled point
    indices; and with grasps contact (B, P), theta (B, 45), wrist_r (B, 3, 3), wrist_t (B, 3)."""
    b = len(shapes)
    m = data.points.shape[1]
    idx = np.stack([rng.choice(m, size=points_per_sample, replace=False) for _ in range(b)])
    yaw = _yaw_matrices(rng.uniform(0, 2 * np.pi, size=b) if augment else np.zeros(b))
    p = np.einsum("bij,bpj->bpi", yaw, np.take_along_axis(data.points[shapes], idx[..., None], 1))
    n = np.einsum("bij,bpj->bpi", yaw, np.take_along_axis(data.normals[shapes], idx[..., None], 1))
    out = {"points": torch.from_numpy(p), "normals": torch.from_numpy(n), "idx": torch.from_numpy(idx), "yaw": torch.from_numpy(yaw)}
    if grasps is not None:
        out["contact"] = torch.from_numpy(np.take_along_axis(data.contact[grasps], idx, 1))
        out["theta"] = torch.from_numpy(data.theta[grasps])
        out["wrist_r"] = torch.from_numpy(yaw @ data.wrist_r[grasps])
        out["wrist_t"] = torch.from_numpy(np.einsum("bij,bj->bi", yaw, data.wrist_t[grasps]))
        out["action"] = torch.from_numpy(data.action[grasps])
    return out
