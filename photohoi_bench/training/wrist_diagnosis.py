"""Why the wrist head cannot fit its own training set (issue 19, "Priors"): a diagnostic that
prints figures::

    python -m photohoi_bench.training.wrist_diagnosis --data out/grasps-small --steps 1500

1. **Modes in the data**: for the pairs of kept grasps of one shape whose contact maps overlap
   (IoU of the points with contact > 0.5 at least ``SAME_MAP_IOU``), how far apart their wrists
   are (mm, deg). A head W(y) of the contact map alone can only return one wrist per map: where
   such pairs differ, it returns their average, which is neither.
2. **Fits**: the grasp prior trained on the set (contact stages skipped) in three variants, and
   the wrist errors of the training fit: ``baseline`` (the shipped design: W(y), random yaw),
   ``no-yaw`` (no augmentation: is the yaw augmentation the bug?), ``wrist-latent``
   (``NetConfig.wrist_latent``: W(y, z) with z from a posterior that sees the wrist; the mode's
   error and the best of ``BEST_OF`` prior draws).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

import numpy as np

from photohoi_bench.training.photohoi import TrainConfig, train_priors
from photohoi_bench.training.photohoi_data import TrainingSet, load_training_set

__all__ = ["main", "map_modes"]

SAME_MAP_IOU = 0.5


def map_modes(data: TrainingSet) -> dict:
    """Wrist distances of same-shape grasp pairs with overlapping contact maps (module docstring)."""
    c = data.contact > 0.5
    dt, dr = [], []
    for s in np.unique(data.shape):
        g = np.flatnonzero(data.shape == s)
        for i in range(len(g)):
            for j in range(i + 1, len(g)):
                a, b = c[g[i]], c[g[j]]
                union = (a | b).sum()
                if union == 0 or (a & b).sum() / union < SAME_MAP_IOU:
                    continue
                dt.append(1e3 * np.linalg.norm(data.wrist_t[g[i]] - data.wrist_t[g[j]]))
                cos = (np.trace(data.wrist_r[g[i]].T @ data.wrist_r[g[j]]) - 1) / 2
                dr.append(np.rad2deg(np.arccos(np.clip(cos, -1, 1))))
    if not dt:
        return {"pairs": 0}
    return {"pairs": len(dt), "wrist_distance_median_mm": float(np.median(dt)), "wrist_distance_mean_mm": float(np.mean(dt)),
            "wrist_angle_median_deg": float(np.median(dr)), "share_over_30mm": float(np.mean(np.array(dt) > 30))}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--steps", type=int, default=1500, help="grasp-prior steps per variant")
    p.add_argument("--variants", default="baseline,no-yaw,wrist-latent")
    args = p.parse_args(argv)
    data = load_training_set(args.data, val_fraction=0.0)
    out = {"grasps": data.num_grasps, "shapes": len(data.shape_ids), "modes": map_modes(data)}
    base = replace(TrainConfig(), contact_pretrain_steps=1, contact_finetune_steps=1, grasp_steps=args.steps)
    variants = {"baseline": base, "no-yaw": replace(base, augment_yaw=False),
                "wrist-latent": replace(base, net=replace(base.net, wrist_latent=True))}
    for name in args.variants.split(","):
        _, _, report = train_priors(args.data, variants[name], data=data)
        f = report["training_fit"]
        out[name] = {k: f[k] for k in f if k.startswith("wrist") or k in ("theta_error_deg", "keypoint_error_mm")}
        sys.stdout.write(json.dumps({name: out[name]}) + "\n")
        sys.stdout.flush()
    sys.stdout.write(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
