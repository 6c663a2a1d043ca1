"""Why the wrist head cannot fit its own training set (issue 19, "Priors"): a diagnostic that
prints figures::

    python -m photohoi_bench.training.wrist_diagnosis --data out/grasps-small --steps 1500
    python -m photohoi_bench.training.wrist_diagnosis --synthetic one-sided --steps 1500
    python -m photohoi_bench.training.wrist_diagnosis --synthetic two-sided --steps 4000 \
        --variants baseline,hypotheses

1. **Modes in the data**: for the pairs of kept grasps of one shape whose contact maps overlap
   (IoU of the points with contact > 0.5 at least ``SAME_MAP_IOU``), how far apart their wrists
   are (mm, deg). A head W(y) of the contact map alone can only return one wrist per map: where
   such pairs differ, it returns their average, which is neither.
2. **Fits**: the grasp prior trained on the set (contact stages skipped) in these variants, and
   the wrist errors of the training fit: ``baseline`` (the shipped design: W(y), random yaw),
   ``no-yaw`` (no augmentation: is the yaw augmentation the bug?), ``wrist-latent``
   (``NetConfig.wrist_latent``: W(y, z) with z from a posterior that sees the wrist; the mode's
   error and the best of ``BEST_OF`` prior draws), ``hypotheses`` (``NetConfig.wrist_hypotheses``
   = ``HYPOTHESES``, trained winner-takes-all; the best hypothesis' error).
3. **Synthetic sets** (``--synthetic``, no dataset needed): corpus shapes with grasps whose wrist
   is a known, yaw-equivariant function of one contact patch (:func:`synthetic_set`): the palm
   faces the patch's normal, the fingers point up the surface. ``one-sided``: the map is that
   patch, so the map determines the wrist; ``two-sided``: the map also holds the patch opposite
   it (a pinch), so the same map fits the palm on either side. A head that fits the first and
   not the second fails for the map's ambiguity, not for want of capacity.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

import numpy as np

from photohoi_bench.methods.photohoi.networks import NUM_ACTIONS
from photohoi_bench.training.photohoi import TrainConfig, train_priors
from photohoi_bench.training.photohoi_data import TrainingSet, load_training_set

__all__ = ["main", "map_modes", "synthetic_set"]

SAME_MAP_IOU = 0.5
HYPOTHESES = 4  # wrists of the ``hypotheses`` variant
#: synthetic grasps: a contact patch is the points within PATCH_RADIUS_M of the drawn point
#: whose normals lie within 60 deg of its own (a patch on one face, not through a thin part)
PATCH_RADIUS_M = 0.025
PATCH_NORMAL_COS = 0.5
#: the drawn point's normal at most this far from horizontal (|n_z| below it): on a top face
#: "up the surface" has no direction, and the wrist's roll would be arbitrary
SIDE_NORMAL_MAX_Z = 0.7
PALM_OFFSET_M = 0.02  # the wrist this far out along the normal ...
FINGER_OFFSET_M = 0.07  # ... and this far back along the fingers from the patch
SYNTHETIC_POINTS = 2048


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


def synthetic_set(*, shapes: int = 60, per_shape: int = 4, two_sided: bool = False, seed: int = 0) -> TrainingSet:
    """A TrainingSet of synthetic grasps on ``shapes`` corpus shapes (module docstring, 3): the
    wrist R = [x, n, x cross n] (the rig's palm faces -y: its y axis is the patch normal n;
    x = the vertical projected on the tangent plane), t = p + PALM_OFFSET_M n - FINGER_OFFSET_M x;
    articulation zero; every sixth shape held out."""
    from photohoi_bench.datagen.corpus import build_corpus, build_shape
    from photohoi_bench.datagen.labels import sample_surface

    rng = np.random.default_rng(seed)
    specs = build_corpus(seed=0)
    points, normals, ids = [], [], []
    g_shape, g_contact, g_r, g_t = [], [], [], []
    for s, k in enumerate(rng.choice(len(specs), shapes, replace=False)):
        geom = build_shape(specs[k])
        pts, nrm, _ = sample_surface(geom.mesh, geom.face_labels, SYNTHETIC_POINTS, rng)
        pts = pts - np.array([0.0, 0.0, pts[:, 2].min()])  # resting on z = 0, as the data engine's
        points.append(pts)
        normals.append(nrm)
        ids.append(specs[k].shape_id)
        side = np.flatnonzero(np.abs(nrm[:, 2]) < SIDE_NORMAL_MAX_Z)
        for _ in range(per_shape):
            j = int(rng.choice(side))
            p, n = pts[j], nrm[j]
            patch = lambda q, m: (np.linalg.norm(pts - q, axis=1) < PATCH_RADIUS_M) & (nrm @ m > PATCH_NORMAL_COS)
            contact = patch(p, n)
            if two_sided:  # the farthest point through the object: the opposing digit's patch
                far = int(np.argmax((pts - p) @ -n))
                contact |= patch(pts[far], nrm[far])
            x = np.array([0.0, 0.0, 1.0]) - n[2] * n
            x /= np.linalg.norm(x)
            g_shape.append(s)
            g_contact.append(contact.astype(np.float32))
            g_r.append(np.stack([x, n, np.cross(x, n)], axis=1))
            g_t.append(p + PALM_OFFSET_M * n - FINGER_OFFSET_M * x)
    n_shapes, n_grasps = len(points), len(g_shape)
    val = np.arange(n_shapes) % 6 == 0
    f32 = lambda a: np.asarray(a, dtype=np.float32)
    return TrainingSet(f32(points), f32(normals), np.zeros((n_shapes, NUM_ACTIONS, SYNTHETIC_POINTS), np.int8),
                       np.ones((n_shapes, NUM_ACTIONS), bool), tuple(ids), val, np.array(g_shape, np.int64),
                       np.zeros(n_grasps, np.int64), f32(g_contact), np.zeros((n_grasps, 45), np.float32), f32(g_r),
                       f32(g_t), {"synthetic": "two-sided" if two_sided else "one-sided"})


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--data", help="a data-engine dataset directory")
    src.add_argument("--synthetic", choices=("one-sided", "two-sided"), help="a synthetic set (module docstring)")
    p.add_argument("--steps", type=int, default=1500, help="grasp-prior steps per variant")
    p.add_argument("--variants", default="baseline,no-yaw,wrist-latent")
    args = p.parse_args(argv)
    if args.synthetic:
        data = synthetic_set(two_sided=args.synthetic == "two-sided")
    else:
        data = load_training_set(args.data, val_fraction=0.0)
    out = {"grasps": data.num_grasps, "shapes": len(data.shape_ids), "modes": map_modes(data)}
    base = replace(TrainConfig(), contact_pretrain_steps=1, contact_finetune_steps=1, grasp_steps=args.steps)
    variants = {"baseline": base, "no-yaw": replace(base, augment_yaw=False),
                "wrist-latent": replace(base, net=replace(base.net, wrist_latent=True)),
                "hypotheses": replace(base, net=replace(base.net, wrist_hypotheses=HYPOTHESES))}
    for name in args.variants.split(","):
        _, _, report = train_priors(args.data or f"synthetic:{args.synthetic}", variants[name], data=data)
        out[name] = {split: {k: f[k] for k in f if k.startswith("wrist") or k in ("theta_error_deg", "keypoint_error_mm")}
                     for split, f in (("training_fit", report["training_fit"]), ("validation", report["validation"]))}
        sys.stdout.write(json.dumps({name: out[name]}) + "\n")
        sys.stdout.flush()
    sys.stdout.write(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
