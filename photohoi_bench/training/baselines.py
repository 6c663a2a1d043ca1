"""Training of the three learned reference baselines: :func:`train_baselines`.

Data: the grasp data engine's shards (``datagen.dataset``; per shape M surface samples with
normals and coarse affordance labels, per kept grasp the MANO-style params in the canonical
frame, the action and the per-point contact probability). The set is small (hundreds to a few
thousand grasps), so every batch element is augmented: a random rotation about the vertical
through the object's xy centroid (points, normals, wrist rotation and position turn together)
and a fresh random subset of ``N_POINTS`` surface samples.

Models (:mod:`.models`), trained one after the other with fixed step counts (Adam):

- ``diffh2o``: :class:`~.models.GraspDiffusion` without extra channels;
- ``openhoi``: :class:`~.models.GraspDiffusion` with the affordance target mask of the grasp's
  action (``objects.affordance`` labels) as a per-point channel;
- ``text2hoi``: :class:`~.models.ContactNet` (BCE to the contact probabilities) and
  :class:`~.models.HandRegressor` (standardised MSE; fed the ground-truth contact map, teacher
  forcing, as ``common.contact_channel``: scaled to a maximum of 1 per object, because the
  predictor's maps are smoother and lower than the peaked ground truth and would otherwise be
  out of the regressor's training distribution).

Determinism: ``torch.manual_seed(seed)``, one ``torch.Generator`` and one numpy generator per
model seeded from ``seed``, shards read in sorted order, ``torch.set_num_threads(1)`` while
training (restored after). ``budget_s`` is a safety cap only: a model that reaches it stops
early and its card says so (then the weights depend on the machine's speed).

Outputs in ``out_dir``: ``{diffh2o,openhoi,text2hoi}.npz`` (float32 state_dict arrays, no
pickles) and ``{name}.json`` model cards (data, hyperparameters, losses, time).
"""

from __future__ import annotations

import glob
import hashlib
import json
import logging
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from photohoi_bench.geometry import rotations as rot

from baselines.reference.common import (
    N_POINTS, POS_SCALE, WEIGHTS_DIR, contact_channel, grasp_vectors, point_features, save_state,
)
from baselines.reference.models import ContactNet, GraspDiffusion, HandRegressor

logger = logging.getLogger(__name__)

__all__ = ["GraspData", "TrainConfig", "load_grasp_data", "train_baselines", "train_diffusion"]

_TARGET = 2  # affordance class TARGET (objects.affordance)


@dataclass(frozen=True)
class TrainConfig:
    """Steps, batch and learning rate of each model (fixed: training is a pure function of data and seed)."""

    diffusion_steps: int = 1000
    contact_steps: int = 400
    regressor_steps: int = 800
    batch: int = 32
    lr: float = 1e-3

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class GraspData:
    """The dataset in memory. Per shape s (S shapes, M samples each, model frame = xy centroid at 0):
    points (S, M, 3) m, normals (S, M, 3), affordance (S, 6, M) int8. Per grasp (K): shape (K,)
    index, action (K,), x (K, 54) grasp vectors, contact (K, M) probabilities. ``names`` (S,)."""

    points: np.ndarray
    normals: np.ndarray
    affordance: np.ndarray
    shape: np.ndarray
    action: np.ndarray
    x: np.ndarray
    contact: np.ndarray
    names: tuple[str, ...]
    digest: str

    @property
    def num_grasps(self) -> int:
        return len(self.action)


def load_grasp_data(dataset_dir: str | os.PathLike) -> GraspData:
    """Every shard of ``dataset_dir/shards`` (sorted by name) with at least one kept grasp."""
    from photohoi_bench.datagen import load_shard

    files = sorted(glob.glob(os.path.join(os.fspath(dataset_dir), "shards", "*.npz")))
    pts, nrm, aff, shape, action, xs, contact, names = [], [], [], [], [], [], [], []
    h = hashlib.sha256()
    for f in files:
        d = load_shard(f)
        k = len(d["action"])
        if k == 0:
            continue
        p = np.asarray(d["points"], np.float64)
        centre = np.array([p[:, 0].mean(), p[:, 1].mean(), 0.0])
        s = len(pts)
        pts.append(p - centre)
        nrm.append(np.asarray(d["normals"], np.float64))
        aff.append(np.asarray(d["affordance"], np.int8))
        shape.append(np.full(k, s))
        action.append(np.asarray(d["action"], np.int64))
        xs.append(grasp_vectors(d["global_orient"], d["hand_pose"], d["transl"], centre))
        contact.append(np.asarray(d["contact_prob"], np.float32))
        names.append(Path(f).stem)
        h.update(Path(f).name.encode())
        h.update(np.ascontiguousarray(d["transl"]).tobytes())
    if not pts:
        raise FileNotFoundError(f"{dataset_dir}: no shard with kept grasps under shards/ (run `photohoi-bench data generate`)")
    return GraspData(np.stack(pts), np.stack(nrm), np.stack(aff), np.concatenate(shape), np.concatenate(action),
                     np.concatenate(xs), np.concatenate(contact), tuple(names), h.hexdigest()[:16])


def _z_rotations(angles: np.ndarray) -> np.ndarray:
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((len(angles), 3, 3))
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1], out[:, 2, 2] = c, -s, s, c, 1.0
    return out


def _batch(data: GraspData, idx: np.ndarray, rng: np.random.Generator, channel: str | None):
    """(x (B, 54), features (B, N, C), actions (B,), contact (B, N)) of grasps ``idx``, augmented."""
    b = len(idx)
    m = data.points.shape[1]
    sub = np.stack([rng.choice(m, N_POINTS, replace=False) for _ in range(b)])
    rz = _z_rotations(rng.uniform(0.0, 2 * np.pi, b))
    s = data.shape[idx]
    p = np.einsum("bij,bnj->bni", rz, data.points[s[:, None], sub])
    n = np.einsum("bij,bnj->bni", rz, data.normals[s[:, None], sub])
    x = data.x[idx].copy()
    r = rot.rot6d_to_matrix(x[:, 45:51])
    x[:, 45:51] = rot.matrix_to_rot6d(rz @ r).reshape(b, 6)
    x[:, 51:54] = np.einsum("bij,bj->bi", rz, x[:, 51:54])
    contact = data.contact[idx[:, None], sub]
    a = data.action[idx]
    extra = []
    if channel == "affordance":
        extra = [(data.affordance[s[:, None], a[:, None], sub] == _TARGET).astype(np.float32)]
    elif channel == "contact":
        extra = [contact_channel(contact)]
    feats = point_features(p, n, *extra)
    return (torch.as_tensor(x, dtype=torch.float32), feats, torch.as_tensor(a), torch.as_tensor(contact, dtype=torch.float32))


def _stats(x: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    mean = x.mean(0)
    std = np.maximum(x.std(0), 0.05)  # a joint that never moves in the data keeps a usable scale
    return torch.as_tensor(mean, dtype=torch.float32), torch.as_tensor(std, dtype=torch.float32)


def _loop(name: str, params, steps: int, lr: float, step_fn, deadline: float) -> dict:
    opt = torch.optim.Adam(params, lr=lr)
    losses = []
    t0 = time.perf_counter()
    stopped = False
    for i in range(steps):
        loss = step_fn()
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        if time.perf_counter() > deadline:
            stopped = True
            logger.warning("%s: time budget reached after %d of %d steps", name, i + 1, steps)
            break
    w = max(len(losses) // 10, 1)
    return {"steps_run": len(losses), "stopped_by_budget": stopped, "loss_first": float(np.mean(losses[:w])),
            "loss_last": float(np.mean(losses[-w:])), "train_time_s": round(time.perf_counter() - t0, 1)}


def train_diffusion(data: GraspData, *, extra: str | None, steps: int, batch: int, lr: float, seed: int,
                    deadline: float = float("inf")) -> tuple[GraspDiffusion, dict]:
    """Train a :class:`GraspDiffusion` (extra channel None or ``"affordance"``); returns it and its figures."""
    torch.manual_seed(seed)
    model = GraspDiffusion(extra_channels=0 if extra is None else 1)
    model.mean.copy_(_stats(data.x)[0])
    model.std.copy_(_stats(data.x)[1])
    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)

    def step():
        idx = rng.integers(0, data.num_grasps, batch)
        x, feats, a, _ = _batch(data, idx, rng, extra)
        return model.loss(x, feats, a, gen)

    info = _loop("diffusion", model.parameters(), steps, lr, step, deadline)
    model.eval()
    return model, info


def _train_text2hoi(data: GraspData, cfg: TrainConfig, seed: int, deadline: float):
    torch.manual_seed(seed)
    contact_net, regressor = ContactNet(), HandRegressor()
    regressor.mean.copy_(_stats(data.x)[0])
    regressor.std.copy_(_stats(data.x)[1])
    rng = np.random.default_rng(seed)

    def step_contact():
        x, feats, a, c = _batch(data, rng.integers(0, data.num_grasps, cfg.batch), rng, None)
        return torch.nn.functional.binary_cross_entropy_with_logits(contact_net(feats, a), c)

    def step_reg():
        x, feats, a, _ = _batch(data, rng.integers(0, data.num_grasps, cfg.batch), rng, "contact")
        return regressor.loss(x, feats, a)

    info_c = _loop("contact", contact_net.parameters(), cfg.contact_steps, cfg.lr, step_contact, deadline)
    info_r = _loop("regressor", regressor.parameters(), cfg.regressor_steps, cfg.lr, step_reg, deadline)
    contact_net.eval()
    regressor.eval()
    return contact_net, regressor, info_c, info_r


def train_baselines(dataset_dir: str | os.PathLike, out_dir: str | os.PathLike = WEIGHTS_DIR, *, seed: int = 0,
                    budget_s: float = 600.0, config: TrainConfig | None = None) -> dict:
    """Train ``diffh2o-ref``, ``openhoi-ref`` and ``text2hoi-ref`` on ``dataset_dir`` and write their
    weights and model cards into ``out_dir`` (module docstring). Returns a summary dict."""
    cfg = config or TrainConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    deadline = t0 + budget_s
    try:
        data = load_grasp_data(dataset_dir)
        card_data = {"dataset_dir": os.fspath(dataset_dir), "num_grasps": int(data.num_grasps),
                     "num_shapes": len(data.names), "digest": data.digest,
                     "grasps_per_action": {int(a): int((data.action == a).sum()) for a in np.unique(data.action)}}
        common = {"seed": seed, "data": card_data, "n_points": N_POINTS, "pos_scale": POS_SCALE,
                  "augmentation": "random rotation about z + random point subset per sample",
                  "note": "reference re-implementation of the core idea, not the published model"}
        summary = {"data": card_data, "models": {}}
        for name, extra, peer in (("diffh2o", None, "DiffH2O"), ("openhoi", "affordance", "OpenHOI")):
            model, info = train_diffusion(data, extra=extra, steps=cfg.diffusion_steps, batch=cfg.batch, lr=cfg.lr,
                                          seed=seed, deadline=deadline)
            save_state(model, out / f"{name}.npz")
            card = {**common, "model": f"GraspDiffusion(extra_channels={model.extra_channels})", "peer": peer,
                    "hyperparameters": {"steps": cfg.diffusion_steps, "batch": cfg.batch, "lr": cfg.lr},
                    "loss": "DDPM noise-prediction MSE (standardised grasp)", **info}
            (out / f"{name}.json").write_text(json.dumps(card, indent=1) + "\n")
            summary["models"][name] = info
        contact_net, regressor, info_c, info_r = _train_text2hoi(data, cfg, seed, deadline)
        state = torch.nn.ModuleDict({"contact": contact_net, "regressor": regressor})
        save_state(state, out / "text2hoi.npz")
        card = {**common, "model": "ContactNet + HandRegressor", "peer": "Text2HOI",
                "hyperparameters": {"contact_steps": cfg.contact_steps, "regressor_steps": cfg.regressor_steps,
                                    "batch": cfg.batch, "lr": cfg.lr},
                "loss": "contact: BCE to contact_prob; regressor: standardised MSE (teacher-forced contact)",
                "contact": info_c, "regressor": info_r}
        (out / "text2hoi.json").write_text(json.dumps(card, indent=1) + "\n")
        summary["models"]["text2hoi"] = {"contact": info_c, "regressor": info_r}
    finally:
        torch.set_num_threads(threads)
    summary["train_time_s"] = round(time.perf_counter() - t0, 1)
    logger.info("trained the reference baselines in %.0f s on %d grasps", summary["train_time_s"], data.num_grasps)
    return summary
