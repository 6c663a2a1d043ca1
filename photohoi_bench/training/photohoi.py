"""Training of PhotoHOI's priors from a grasp dataset (``photohoi-bench train``).

It lives in the training stage, not in ``methods/``: it reads the data engine's datasets, and a
method sees only the weights (``methods.photohoi.weights_io``, re-exported here).

Schedule (paper Sec. "Task-conditioned Contact Prior": coarse-to-fine):

1. **contact pre-training** on the coarse affordance labels of every training shape and every
   applicable action (a TARGET point is 1, others 0): BCE (``contact_pos_weight`` on the positives)
   + ``kl_contact`` x KL(q || N(0, I));
2. **contact fine-tuning** on the physics-validated contact maps of the kept grasps (the same
   loss, the grasp's action);
3. **grasp prior** on the kept grasps (conditioned on their true contact maps, Eq. grasp_cvae):
   ``w_theta`` x |theta_hat - theta|^2 (rad^2, mean over the 45) + ``w_joints`` x |J(theta_hat) -
   J(theta)|^2 (the rig's 16 joints and 5 tips in the hand frame, in cm^2) + ``kl_grasp`` x
   KL(q(z | theta, y) || p(z | y)) (ramped in over ``kl_ramp`` of the steps) + the wrist head:
   ``w_rot`` x |R_hat - R|_F^2 + ``w_transl`` x |t_hat - t|^2 (cm^2) + ``w_hand_object`` x the
   keypoints placed by the predicted wrist against the true ones (cm^2, object frame). A head of
   H > 1 wrists (``NetConfig.wrist_hypotheses``) is trained winner-takes-all on the sum of those
   three terms: (1 - ``wta_mean_weight``) x the best hypothesis' + ``wta_mean_weight`` x their
   mean (so that no hypothesis is left untrained; multiple-hypothesis prediction, Rupprecht et
   al., ICCV 2017).

Adam, batch ``batch`` of ``points`` of the M surface samples, a random yaw per item. Everything
is seeded (``seed``) and runs on ``threads`` CPU threads, so a run is repeatable on a machine.
Validation figures on the held-out shapes (``data.load_training_set``'s split) go into the model
card.
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from photohoi_bench.methods.photohoi.networks import ContactCVAE, GraspCVAE, NetConfig, geometry_input
from photohoi_bench.methods.photohoi.weights_io import WEIGHTS_FORMAT, load_weights, model_card_path, save_weights
from photohoi_bench.training.photohoi_data import TrainingSet, batch, load_training_set

logger = logging.getLogger(__name__)

BEST_OF = 8  # prior draws of validation_figures' best-of wrist figure

__all__ = ["WEIGHTS_FORMAT", "TrainConfig", "contact_ranking", "load_weights", "model_card_path", "save_weights", "train_priors"]

@dataclass(frozen=True)
class TrainConfig:
    """Hyperparameters of :func:`train_priors` (module docstring)."""

    seed: int = 0
    threads: int = 1  # one thread: repeatable, and faster than two on a loaded 2-core machine
    points: int = 256
    batch: int = 32
    lr: float = 1e-3
    contact_pretrain_steps: int = 800
    contact_finetune_steps: int = 1200
    grasp_steps: int = 5000
    contact_pos_weight: float = 3.0
    kl_contact: float = 0.01
    kl_grasp: float = 0.02
    kl_ramp: float = 0.3
    w_theta: float = 1.0
    w_joints: float = 0.05
    w_rot: float = 1.0
    w_transl: float = 0.05
    w_hand_object: float = 0.02
    val_fraction: float = 0.1
    augment_yaw: bool = True  # a random rotation about the vertical per item (off: a diagnostic)
    #: share of the grasp prior's items conditioned on the contact prior's decoded map of their
    #: own contact (:func:`decoded_contact`) instead of the true map (0: v1-v3's training)
    decoded_contact_share: float = 0.0
    #: a head of H > 1 wrists: the weight of the hypotheses' mean error beside the best one's
    wta_mean_weight: float = 0.05
    net: NetConfig = field(default_factory=NetConfig)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["net"] = self.net.to_dict()
        return d


#: the recipe for the next full training run (issue 19 "Priors"; not yet trained at scale): a
#: head of 4 wrists trained winner-takes-all (on the synthetic two-sided set it fits within 19-23 mm
#: / 11-15 deg where one head stays at 54-68 mm and a head reading z at 28-37 mm with the best of
#: 8 draws: docs/photohoi-v4.md), and half the grasp prior's items see decoded contact maps
NEXT_TRAIN = replace(TrainConfig(), decoded_contact_share=0.5, net=NetConfig(wrist_hypotheses=4))
#: training recipes by name (``photohoi-bench train --recipe``): "v1" trained photohoi-v1-v3
RECIPES = {"v1": TrainConfig(), "next": NEXT_TRAIN}
#: step counts of ``train --quick`` (a smoke test of a recipe, not weights to ship)
QUICK_STEPS = {"contact_pretrain_steps": 50, "contact_finetune_steps": 50, "grasp_steps": 100}


def recipe_config(recipe: str = "v1", *, seed: int = 0, quick: bool = False) -> TrainConfig:
    """The TrainConfig of a named recipe (:data:`RECIPES`) with ``seed``; ``quick`` keeps its
    model and data settings but only :data:`QUICK_STEPS` steps."""
    if recipe not in RECIPES:
        raise ValueError(f"training recipe: expected one of {sorted(RECIPES)}, got {recipe!r}")
    config = replace(RECIPES[recipe], seed=seed)
    return replace(config, **QUICK_STEPS) if quick else config


def _rig_keypoints(rig, theta: torch.Tensor) -> torch.Tensor:
    """(B, 21, 3) hand-frame keypoints of articulations theta (B, 45) (identity wrist)."""
    from photohoi_bench.hand import HandParams, euler_to_hand_pose_torch, forward_torch

    b = theta.shape[0]
    hp = euler_to_hand_pose_torch(rig, theta.reshape(b, 15, 3))
    z = theta.new_zeros(b, 3)
    out = forward_torch(rig, HandParams(z, hp, z, theta.new_ones(b)), with_vertices=False)
    return out.keypoints


def _contact_loss(net: ContactCVAE, b: dict, target: torch.Tensor, action: torch.Tensor, config: TrainConfig):
    logits, kl = net(b["points"], b["normals"], action, target)
    pw = torch.tensor(config.contact_pos_weight)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(logits, target, pos_weight=pw)
    return bce + config.kl_contact * kl.mean() / target.shape[1], bce


def _train_contact(net, data: TrainingSet, rng, config: TrainConfig, opt, steps: int, *, coarse: bool, log: list):
    train_shapes = np.flatnonzero(~data.val)
    grasps = data.grasp_split(False)
    pairs = np.argwhere(data.applicable[train_shapes])  # (n, 2): (row in train_shapes, action)
    for step in range(steps):
        if coarse:
            pick = pairs[rng.integers(0, len(pairs), size=config.batch)]
            shapes, action = train_shapes[pick[:, 0]], pick[:, 1]
            b = batch(data, shapes, rng, config.points, augment=config.augment_yaw)
            aff = np.take_along_axis(data.affordance[shapes, action], b["idx"].numpy(), 1)
            target = torch.from_numpy((aff == 2).astype(np.float32))
            act = torch.from_numpy(action.astype(np.int64))
        else:
            g = grasps[rng.integers(0, len(grasps), size=config.batch)]
            b = batch(data, data.shape[g], rng, config.points, grasps=g, augment=config.augment_yaw)
            target, act = b["contact"], b["action"]
        loss, bce = _contact_loss(net, b, target, act, config)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step % 200 == 0 or step == steps - 1:
            log.append({"stage": "contact_pretrain" if coarse else "contact_finetune", "step": step,
                        "loss": float(loss.detach()), "bce": float(bce.detach())})
            logger.info("%s step %d loss %.4f", log[-1]["stage"], step, log[-1]["loss"])


def _grasp_losses(rig, net: GraspCVAE, b: dict, config: TrainConfig, kl_weight: float) -> tuple[torch.Tensor, dict]:
    wrist = (b["wrist_r"].transpose(1, 2).reshape(-1, 9)[:, :6], b["wrist_t"]) if net.wrist_latent else None
    out = net(b["points"], b["normals"], b["contact"], b["theta"], wrist)
    kp_hat, kp = _rig_keypoints(rig, out["theta"]), _rig_keypoints(rig, b["theta"])
    cm2 = 1e4
    place = lambda r, t, k: torch.einsum("bij,bkj->bki", r, k) + t[:, None]
    terms = {
        "theta": ((out["theta"] - b["theta"]) ** 2).mean(),
        "joints": cm2 * ((kp_hat - kp) ** 2).sum(-1).mean(),
        "kl": out["kl"].mean(),
    }
    c = config
    if net.hypotheses > 1:  # winner-takes-all; the reported terms are each item's best hypothesis'
        wrist, best = _wrist_wta(out["wrist_r_all"], out["wrist_t_all"], b, kp.detach(), c)
        terms.update(best)
        return c.w_theta * terms["theta"] + c.w_joints * terms["joints"] + kl_weight * terms["kl"] + wrist, terms
    # the single head's terms and sum in v1-v3's order, so that their cards' commands reproduce them
    terms.update({
        "rot": ((out["wrist_r"] - b["wrist_r"]) ** 2).sum((-1, -2)).mean(),
        "transl": cm2 * ((out["wrist_t"] - b["wrist_t"]) ** 2).sum(-1).mean(),
        "hand_object": cm2 * ((place(out["wrist_r"], out["wrist_t"], kp.detach())
                               - place(b["wrist_r"], b["wrist_t"], kp.detach())) ** 2).sum(-1).mean(),
    })
    total = (c.w_theta * terms["theta"] + c.w_joints * terms["joints"] + kl_weight * terms["kl"] + c.w_rot * terms["rot"]
             + c.w_transl * terms["transl"] + c.w_hand_object * terms["hand_object"])
    return total, terms


def _wrist_errors(r: torch.Tensor, t: torch.Tensor, b: dict, kp: torch.Tensor) -> dict[str, torch.Tensor]:
    """Per item and hypothesis (B, H): the wrist head's three loss terms (rot: |R_hat - R|_F^2;
    transl and hand_object in cm^2) of rotations r (B, H, 3, 3), translations t (B, H, 3) against
    the batch's wrists, keypoints kp (B, 21, 3) hand frame."""
    cm2 = 1e4
    rt, tt = b["wrist_r"][:, None], b["wrist_t"][:, None]
    placed = lambda r, t: torch.einsum("bhij,bkj->bhki", r, kp) + t[:, :, None]
    return {"rot": ((r - rt) ** 2).sum((-1, -2)), "transl": cm2 * ((t - tt) ** 2).sum(-1),
            "hand_object": cm2 * ((placed(r, t) - placed(rt, tt)) ** 2).sum(-1).mean(-1)}


def _wrist_wta(r, t, b, kp, c: TrainConfig) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The winner-takes-all wrist loss (module docstring) of H hypotheses, and the mean terms
    of each item's best hypothesis."""
    e = _wrist_errors(r, t, b, kp)
    per = c.w_rot * e["rot"] + c.w_transl * e["transl"] + c.w_hand_object * e["hand_object"]  # (B, H)
    best = per.argmin(1)
    loss = ((1 - c.wta_mean_weight) * per.min(1).values + c.wta_mean_weight * per.mean(1)).mean()
    rows = torch.arange(len(best))
    return loss, {k: v[rows, best].mean() for k, v in e.items()}


@torch.no_grad()
def decoded_contact(contact_net: ContactCVAE, b: dict) -> torch.Tensor:
    """(B, P) the contact prior's decoder output for each item's own map (the posterior's mean
    latent): a map as smooth and as calibrated as the ones the method is given, still of this grasp."""
    f, g, e = contact_net.condition(b["points"], b["normals"], b["action"])
    _, stats = contact_net.posterior(torch.cat([geometry_input(b["points"], b["normals"]), b["contact"][..., None]], dim=-1))
    mu, _ = stats.chunk(2, dim=-1)
    return torch.sigmoid(contact_net.decode(f, g, e, mu))


def _train_grasp(rig, net: GraspCVAE, data: TrainingSet, rng, config: TrainConfig, opt, log: list,
                 contact_net: ContactCVAE | None = None) -> None:
    grasps = data.grasp_split(False)
    ramp = max(1, int(config.kl_ramp * config.grasp_steps))
    for step in range(config.grasp_steps):
        g = grasps[rng.integers(0, len(grasps), size=config.batch)]
        b = batch(data, data.shape[g], rng, config.points, grasps=g, augment=config.augment_yaw)
        if config.decoded_contact_share > 0 and contact_net is not None:
            swap = torch.from_numpy(rng.random(len(g)) < config.decoded_contact_share)
            b["contact"] = torch.where(swap[:, None], decoded_contact(contact_net, b), b["contact"])
        loss, terms = _grasp_losses(rig, net, b, config, config.kl_grasp * min(1.0, step / ramp))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step % 250 == 0 or step == config.grasp_steps - 1:
            log.append({"stage": "grasp", "step": step, "loss": float(loss.detach()),
                        **{k: float(v.detach()) for k, v in terms.items()}})
            logger.info("grasp step %d loss %.4f", step, float(loss.detach()))


def contact_ranking(predicted: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
    """How well a predicted contact map ranks the true contacts, mean over the maps with any.

    predicted, target: (B, M) in [0, 1]; a target point > 0.5 is a contact. PhotoHOI uses the
    map only as relative weights (E_contact of Eq. latent_optimization_energy normalises it), so
    its ranking is what matters, not a 0.5 threshold that a prior averaging over grasps never
    reaches:

    - ``ap``: average precision of the points sorted by predicted probability (chance: the
      positive rate);
    - ``topk_iou``: IoU of the k highest-ranked points with the k true contacts;
    - ``positive_rate``: the share of contact points (what ``ap`` is by chance).
    """
    pos = target > 0.5
    n_pos = pos.sum(1)
    keep = n_pos > 0
    if not bool(keep.any()):
        return {"ap": float("nan"), "topk_iou": float("nan"), "positive_rate": 0.0}
    pred, pos, n_pos = predicted[keep], pos[keep], n_pos[keep]
    order = torch.argsort(pred, dim=1, descending=True, stable=True)
    hits = pos.gather(1, order).to(pred.dtype)
    rank = torch.arange(1, pred.shape[1] + 1, dtype=pred.dtype)
    ap = ((hits.cumsum(1) / rank) * hits).sum(1) / n_pos
    in_top = rank[None] <= n_pos[:, None]
    inter = (hits * in_top).sum(1)
    return {"ap": float(ap.mean()), "topk_iou": float((inter / (2 * n_pos - inter)).mean()),
            "positive_rate": float((n_pos / pred.shape[1]).mean())}


@torch.no_grad()
def validation_figures(rig, contact: ContactCVAE, grasp: GraspCVAE, data: TrainingSet, config: TrainConfig,
                       split_val: bool = True) -> dict:
    """Figures on the first 512 held-out grasps (or training ones): contact BCE, IoU at 0.5 and
    the ranking figures (:func:`contact_ranking`) of the prior's mode (z = 0) against the validated
    map; from the true contact map, the grasp prior's mode (z = mu_p): articulation error (deg),
    keypoint error (mm, hand frame), wrist translation (mm) and rotation (deg) errors."""
    g = data.grasp_split(split_val)
    if len(g) == 0:
        return {"grasps": 0}
    rng = np.random.default_rng(12345)
    g = g[:512]
    b = batch(data, data.shape[g], rng, config.points, grasps=g, augment=False)
    c_hat = contact.sample(b["points"], b["normals"], b["action"], torch.zeros(len(g), contact.latent))
    tgt = b["contact"]
    bce = torch.nn.functional.binary_cross_entropy(c_hat.clamp(1e-6, 1 - 1e-6), tgt)
    inter = ((c_hat > 0.5) & (tgt > 0.5)).sum(1).float()
    union = ((c_hat > 0.5) | (tgt > 0.5)).sum(1).float().clamp(min=1)
    y = grasp.encode(b["points"], b["normals"], tgt)
    mu, _ = grasp.prior_stats(y)
    theta = grasp.decode(mu, y)
    r_all, t_all = grasp.wrist_poses(y, b["points"], tgt)
    r, t = r_all[:, 0], t_all[:, 0]  # the head's first wrist (wrist_pose's)
    kp_hat, kp = _rig_keypoints(rig, theta), _rig_keypoints(rig, b["theta"])
    cos = _rotation_cos(r, b["wrist_r"])
    # the best of BEST_OF draws z ~ p(z | y) (what a sampling method can reach; the mode's
    # figure for a head of y alone, which ignores z)
    mu_p, lv_p = grasp.prior_stats(y)
    gen = torch.Generator().manual_seed(0)
    best_t = torch.full((len(g),), float("inf"))
    for _ in range(BEST_OF):
        zs = mu_p + (0.5 * lv_p).exp() * torch.randn(mu_p.shape, generator=gen)
        _, t_s = grasp.wrist_pose(y, b["points"], tgt, zs) if grasp.wrist_latent else (r, t)
        best_t = torch.minimum(best_t, (t_s - b["wrist_t"]).norm(dim=-1))
    return {
        "grasps": int(len(g)),
        "contact_bce": float(bce), "contact_iou": float((inter / union).mean()),
        **{f"contact_{k}": v for k, v in contact_ranking(c_hat, tgt).items()},
        "theta_error_deg": float(np.rad2deg((theta - b["theta"]).abs().mean())),
        "keypoint_error_mm": float(1e3 * (kp_hat - kp).norm(dim=-1).mean()),
        "wrist_translation_error_mm": float(1e3 * (t - b["wrist_t"]).norm(dim=-1).mean()),
        "wrist_rotation_error_deg": float(np.rad2deg(torch.arccos(cos)).mean()),
        f"wrist_translation_error_best_of_{BEST_OF}_mm": float(1e3 * best_t.mean()),
        **(_best_hypothesis_figures(r_all, t_all, b, kp) if grasp.hypotheses > 1 else {}),
    }


def _rotation_cos(r: torch.Tensor, r_true: torch.Tensor) -> torch.Tensor:
    """(B,) cosine of the angle between rotations r and r_true (B, 3, 3), clamped to [-1, 1]."""
    return ((torch.einsum("bii->b", r.transpose(1, 2) @ r_true) - 1) / 2).clamp(-1, 1)


def _best_hypothesis_figures(r: torch.Tensor, t: torch.Tensor, b: dict, kp) -> dict[str, float]:
    """A head of H wrists (r (B, H, 3, 3), t (B, H, 3)): the errors (mm, deg) of each item's best
    hypothesis (the smallest training loss of the three wrist terms at unit weights but
    translation at ``w_transl``'s default share): what a method that tries all H wrists can reach."""
    e = _wrist_errors(r, t, b, kp)
    pick = (e["rot"] + TrainConfig.w_transl * e["transl"]).argmin(1)
    rows = torch.arange(len(pick))
    rb, tb = r[rows, pick], t[rows, pick]
    cos = _rotation_cos(rb, b["wrist_r"])
    h = r.shape[1]
    return {f"wrist_translation_error_best_of_{h}_hypotheses_mm": float(1e3 * (tb - b["wrist_t"]).norm(dim=-1).mean()),
            f"wrist_rotation_error_best_of_{h}_hypotheses_deg": float(torch.rad2deg(torch.arccos(cos)).mean())}


def train_priors(dataset_dir: str | Path, config: TrainConfig = TrainConfig(), *, data: TrainingSet | None = None
                 ) -> tuple[ContactCVAE, GraspCVAE, dict]:
    """Train both priors (module docstring); returns the networks and a report (losses, figures, data)."""
    from photohoi_bench.datagen.dataset import DatasetError
    from photohoi_bench.hand import default_rig

    t0 = time.perf_counter()
    torch.manual_seed(config.seed)
    torch.set_num_threads(config.threads)
    rng = np.random.default_rng(config.seed)
    data = data or load_training_set(dataset_dir, val_fraction=config.val_fraction)
    if len(data.grasp_split(False)) == 0:
        raise DatasetError(f"{dataset_dir}: no kept grasps on the training shapes")
    rig = default_rig()
    contact, grasp = ContactCVAE(config.net), GraspCVAE(config.net)
    log: list[dict] = []
    opt = torch.optim.Adam(contact.parameters(), lr=config.lr)
    _train_contact(contact, data, rng, config, opt, config.contact_pretrain_steps, coarse=True, log=log)
    opt = torch.optim.Adam(contact.parameters(), lr=0.5 * config.lr)
    _train_contact(contact, data, rng, config, opt, config.contact_finetune_steps, coarse=False, log=log)
    opt = torch.optim.Adam(grasp.parameters(), lr=config.lr)
    contact.eval()
    _train_grasp(rig, grasp, data, rng, config, opt, log, contact)
    contact.eval()
    grasp.eval()
    report = {
        "train_seconds": time.perf_counter() - t0,
        "data": {"dataset": str(dataset_dir), "shapes": len(data.shape_ids), "val_shapes": int(data.val.sum()),
                 "grasps": data.num_grasps, "train_grasps": int(len(data.grasp_split(False))),
                 "val_grasps": int(len(data.grasp_split(True))),
                 "generator_config": data.manifest.get("config", {}), "dataset_counts": data.manifest.get("counts", {}),
                 **({"first_shapes_only": True} if "shapes_used" in data.manifest else {})},
        "config": config.to_dict(),
        "log": log,
        "validation": validation_figures(rig, contact, grasp, data, config, True),
        "training_fit": validation_figures(rig, contact, grasp, data, config, False),
    }
    return contact, grasp, report


def train_and_save(dataset_dir: str | Path, out_path: str | Path, config: TrainConfig = TrainConfig(), *,
                   command: str = "", max_shapes: int | None = None) -> dict:
    """Train both priors, write the weights NPZ and the model card beside it; returns the report.
    ``max_shapes`` keeps the dataset's first shapes only (``load_training_set``)."""
    data = load_training_set(dataset_dir, val_fraction=config.val_fraction, max_shapes=max_shapes)
    contact, grasp, report = train_priors(dataset_dir, config, data=data)
    train = data.grasp_split(False)
    meta = {"mean_theta": data.theta[train].mean(0).astype(float).tolist(), "command": command,
            **{k: report[k] for k in ("train_seconds", "data", "config", "validation", "training_fit")}}
    save_weights(out_path, contact, grasp, config.net, meta)
    model_card_path(out_path).write_text(model_card(report, out_path, command))
    return report


def _limits(by_category: dict) -> str:
    """The model card's limits, from the data's yield per category."""
    none = sorted(k for k, r in by_category.items() if r.get("kept", 0) == 0)
    few = sorted(k for k, r in by_category.items() if 0 < r.get("kept", 0) < 0.05 * max(1, r.get("attempted", 0)))
    parts = []
    if none:
        parts.append(f"The priors have seen no valid grasp of {', '.join(none)}")
    if few:
        parts.append(f"{'and' if none else 'The priors have seen'} few of {', '.join(few)} (under 5 % of the "
                     "candidates kept)")
    text = " ".join(parts) + ("; PhotoHOI's grasps of those rely on the optimisation alone. " if parts else "")
    return text + ("The grasp types are those the data engine's candidate sources make and the hold test keeps "
                   "(`photohoi-bench data stats DIR`: grasp types by action).")


def model_card(report: dict, weights_path: str | Path, command: str) -> str:
    """The Markdown model card of a training run."""
    d, c, v, f = report["data"], report["config"], report["validation"], report["training_fit"]
    size = Path(weights_path).stat().st_size / 1e6 if Path(weights_path).exists() else float("nan")
    counts = d.get("dataset_counts", {})
    by_cat = counts.get("by_category", {})
    lines = [
        "# PhotoHOI priors: model card",
        "",
        f"Weights: `{Path(weights_path).name}` ({size:.1f} MB, float32 NPZ, no pickles). Regenerate with:",
        "",
        "```",
        command or "photohoi-bench train",
        "```",
        "",
        "## Data",
        "",
        f"The grasp data engine's dataset `{d['dataset']}`"
        f"{' (its first shapes in generation order)' if d.get('first_shapes_only') else ''}: {d['shapes']} shapes "
        f"({d['val_shapes']} held out for "
        f"validation by a hash of the shape id), {d['grasps']} physics-validated grasps ({d['train_grasps']} train, "
        f"{d['val_grasps']} validation). The protocol's object instances are not in the corpus.",
        "",
        "| category | attempted | kept |",
        "| :--- | ---: | ---: |",
        *[f"| {k} | {r.get('attempted', 0)} | {r.get('kept', 0)} |" for k, r in sorted(by_cat.items())],
        "",
        "## Networks and losses",
        "",
        f"Contact prior (Eq. contact_prior): a CVAE over per-point contact on {c['points']} surface samples, "
        f"latent {c['net']['contact_latent']}; pre-trained {c['contact_pretrain_steps']} steps on the coarse "
        f"affordance labels, fine-tuned {c['contact_finetune_steps']} steps on validated contact maps "
        f"(BCE, positive weight {c['contact_pos_weight']}, KL weight {c['kl_contact']}).",
        "",
        f"Grasp prior (Eq. grasp_cvae): PointNet encoder of (x, n, c), conditional prior / posterior / decoder "
        f"(latent {c['net']['grasp_latent']}, hidden {c['net']['hidden']}) and a wrist head; {c['grasp_steps']} steps; "
        f"losses: articulation L2 (x{c['w_theta']}), rig keypoints (cm^2, x{c['w_joints']}), KL (x{c['kl_grasp']}, ramped), "
        f"wrist rotation (x{c['w_rot']}), translation (cm^2, x{c['w_transl']}), placed keypoints (cm^2, x{c['w_hand_object']}).",
        "",
        f"Adam, learning rate {c['lr']}, batch {c['batch']}, a random yaw per item, seed {c['seed']}, {c['threads']} thread(s). "
        f"Training took {report['train_seconds']:.0f} s on this machine.",
        "",
        "## Validation (held-out shapes; training fit in brackets)",
        "",
        "| figure | validation | training |",
        "| :--- | ---: | ---: |",
        *[f"| {k} | {v.get(k, float('nan')):.3f} | {f.get(k, float('nan')):.3f} |"
          for k in ("contact_bce", "contact_iou", "contact_ap", "contact_topk_iou", "contact_positive_rate",
                    "theta_error_deg", "keypoint_error_mm", "wrist_translation_error_mm", "wrist_rotation_error_deg",
                    f"wrist_translation_error_best_of_{BEST_OF}_mm",
                    *sorted(k for k in v if "_hypotheses_" in k))
          if k in v or k in f],  # weights trained before a figure existed have no row for it
        "",
        ("Contact figures are of the prior's mode (z = 0) against the validated map: IoU at 0.5, average precision "
         "(AP; chance is the positive rate) and the IoU of its k top-ranked points with the k contacts. PhotoHOI uses "
         "the map as relative weights, so AP and top-k IoU are the figures that matter. Grasp figures are of the grasp "
         "prior's mode (z = mu_p) from the true contact map." if "contact_ap" in v else
         "Contact figures are of the prior's mode (z = 0) against the validated map; grasp figures of the grasp "
         "prior's mode (z = mu_p) from the true contact map."),
        "",
        "## Limits",
        "",
        _limits(by_cat),
        "",
    ]
    return "\n".join(lines)
