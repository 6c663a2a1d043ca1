"""The grasp-type mix of a dataset against real human grasps: palm contact and digits in contact.

**Humans** (``../shared/data/human-grasps/dexycb-train.npz``, 376 DexYCB grasps; reference
only, never training data): ``link_contacts`` (376, 16) are D-Grasp's per-link contact flags.
Their order, checked against the keypoints (:func:`link_order_check`): column 0 the palm, then
three links per digit, proximal to distal, in the order :data:`LINK_DIGITS` = index, middle,
ring, pinky, thumb (not MANO's index, middle, pinky, ring): each digit's distal flag correlates
best with that digit's own fingertip-to-surface distance. A digit is in contact when any of its
three links is. The palm flag is 0 in all 376 labels (D-Grasp does not set it), so the palm share
is also estimated from the keypoints (:func:`human_palm_proximity`): a grasp counts as palm
contact when the wrist-to-MCP segments (the axes of the rig's palm capsules) come within
``PALM_NEAR_M`` of the object's surface (the rig's palm capsule radius, 12 mm, plus 3 mm for the
labels' millimetre errors).

**Generated data** (grasps-v3 shards): ``palm_capsule_contact`` (a palm capsule within the
pre-filter's contact distance, 1.5 mm, of the collision hulls) and ``digits_in_contact`` (any
capsule of the digit within it), at the kinematic grasp, as the labels' flags are.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["DIGIT_ORDER", "HUMAN_GRASPS_FILE", "LINK_DIGITS", "PALM_NEAR_M", "dataset_mix", "human_mix",
           "human_palm_proximity", "link_order_check", "mix_of"]

HUMAN_GRASPS_FILE = "dexycb-train.npz"
#: digits of link_contacts columns 1-15, three links each (checked by :func:`link_order_check`)
LINK_DIGITS = ("index", "middle", "ring", "pinky", "thumb")
#: digit order of the reports and of ``digits_in_contact`` (the keypoints': thumb first)
DIGIT_ORDER = ("thumb", "index", "middle", "ring", "pinky")
#: keypoint index of each digit's tip (``hand.constants.KEYPOINT_NAMES``)
_TIP_KEYPOINT = {"thumb": 4, "index": 8, "middle": 12, "ring": 16, "pinky": 20}
_WRIST, _MCPS = 0, (5, 9, 13, 17)
#: rig palm capsule radius (12 mm) + 3 mm label error
PALM_NEAR_M = 0.015
_SEGMENT_SAMPLES = 9


def _load(dir) -> tuple[dict, list]:
    import trimesh

    root = Path(dir)
    z = dict(np.load(root / HUMAN_GRASPS_FILE))
    meshes = [trimesh.load(root / "meshes" / f"{n}.obj", force="mesh") for n in z["object_names"]]
    return z, meshes


def human_digits(link_contacts: np.ndarray) -> np.ndarray:
    """(N, 5) bool digits in contact, :data:`DIGIT_ORDER`, from link_contacts (N, 16)."""
    lc = np.asarray(link_contacts) > 0
    per = {d: lc[:, 1 + 3 * k:4 + 3 * k].any(1) for k, d in enumerate(LINK_DIGITS)}
    return np.stack([per[d] for d in DIGIT_ORDER], 1)


def _distances(z: dict, meshes: list, points_fn) -> np.ndarray:
    """(N, P) distance of P keypoint-derived points per grasp to its object's mesh."""
    import trimesh

    kp = z["keypoints_object"]
    out = None
    for o, mesh in enumerate(meshes):
        sel = np.flatnonzero(z["object_index"] == o)
        if len(sel) == 0:
            continue
        pts = points_fn(kp[sel])  # (n, P, 3)
        _, d, _ = trimesh.proximity.closest_point(mesh, pts.reshape(-1, 3))
        if out is None:
            out = np.zeros((len(kp), pts.shape[1]))
        out[sel] = d.reshape(len(sel), -1)
    return out


def link_order_check(dir) -> dict[str, str]:
    """For each digit of :data:`LINK_DIGITS`, the digit whose fingertip keypoint's distance to the
    surface anti-correlates best with that digit's distal link flag (the order is right when each
    maps to itself)."""
    z, meshes = _load(dir)
    tips = [_TIP_KEYPOINT[d] for d in DIGIT_ORDER]
    dist = _distances(z, meshes, lambda kp: kp[:, tips])
    lc = z["link_contacts"]
    out = {}
    for k, d in enumerate(LINK_DIGITS):
        flag = lc[:, 3 + 3 * k].astype(np.float64)
        if flag.std() == 0:
            out[d] = "constant"
            continue
        corr = [np.corrcoef(flag, -dist[:, j])[0, 1] for j in range(len(DIGIT_ORDER))]
        out[d] = DIGIT_ORDER[int(np.nanargmax(corr))]
    return out


def human_palm_proximity(dir, near: float = PALM_NEAR_M) -> np.ndarray:
    """(N,) bool: the wrist-to-MCP segments come within ``near`` of the surface (module doc)."""
    z, meshes = _load(dir)
    t = np.linspace(0.0, 1.0, _SEGMENT_SAMPLES)

    def palm_points(kp):
        w = kp[:, _WRIST][:, None, None]
        m = kp[:, list(_MCPS)][:, :, None]
        return (w * (1 - t)[None, None, :, None] + m * t[None, None, :, None]).reshape(len(kp), -1, 3)

    return _distances(z, meshes, palm_points).min(1) <= near


def mix_of(palm: np.ndarray, digits: np.ndarray) -> dict:
    """Palm share, digits-in-contact histogram (0-5) and per-digit shares of N grasps: palm (N,)
    bool, digits (N, 5) bool in :data:`DIGIT_ORDER`."""
    palm = np.asarray(palm, dtype=bool)
    digits = np.asarray(digits, dtype=bool).reshape(len(palm), 5)
    n = len(palm)
    count = digits.sum(1)
    hist = np.bincount(count, minlength=6)[:6]
    return {"n": int(n), "palm_share": float(palm.mean()) if n else None,
            "digits_histogram": [int(x) for x in hist],
            "digits_share": [float(x) / n if n else None for x in hist],
            "digits_mean": float(count.mean()) if n else None,
            "per_digit_share": {d: float(digits[:, i].mean()) if n else None for i, d in enumerate(DIGIT_ORDER)}}


def human_mix(dir) -> dict:
    """The mix of the human grasps (module docstring): by the label flags and, for the palm, by
    the keypoints too."""
    z = dict(np.load(Path(dir) / HUMAN_GRASPS_FILE))
    digits = human_digits(z["link_contacts"])
    flags = mix_of(z["link_contacts"][:, 0] > 0, digits)
    prox = human_palm_proximity(dir)
    return {"labels": flags, "palm_share_keypoints": float(prox.mean()), "palm_near_m": PALM_NEAR_M,
            "by_object": {str(n): mix_of(prox[z["object_index"] == o], digits[z["object_index"] == o])
                          for o, n in enumerate(z["object_names"])}}


def dataset_mix(dir) -> dict:
    """The mix of a grasps-v3 dataset's kept grasps, overall and per grasp type."""
    from photohoi_bench.datagen.dataset import MANIFEST, Manifest, load_shard

    root = Path(dir)
    man = Manifest.load(root / MANIFEST)
    palm, digits, types = [], [], []
    for s in man.shards:
        z = load_shard(root / s["file"])
        if "digits_in_contact" not in z:
            continue
        palm.append(z["palm_capsule_contact"])
        digits.append(z["digits_in_contact"])
        types.extend(z["grasp_type"].tolist())
    palm_a = np.concatenate(palm) if palm else np.zeros(0, bool)
    dig_a = np.concatenate(digits) if digits else np.zeros((0, 5), bool)
    t = np.array(types)
    return {"all": mix_of(palm_a, dig_a),
            "by_type": {k: mix_of(palm_a[t == k], dig_a[t == k]) for k in sorted(set(types))}}
