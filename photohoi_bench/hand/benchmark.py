"""Benchmark of the hand fit on real human grasps (``../shared/data/human-grasps``).

    python -m photohoi_bench.hand.benchmark [--data DIR] [--n N] [--prior mano|rig] [--no-contacts] [--json]

Prints, for the DexYCB grasps (all 376 fitted as ONE batch):

1. the keypoint fit (``hand.fit.fit_keypoints``: pose, size and shape): mean / median / p95 /
   max of the per-grasp mean keypoint error (mm), wall and CPU seconds per fit, and the fit
   without the shape (the default hand, scale fitted) for comparison;
2. the MANO import: each grasp's ``mano_pose`` (D-Grasp's layout, ``hand.mano_frame``) turned
   into a rig pose (``baselines``-free: ``hand.mano_frame.mano_to_rig_rotations``), then only
   shape / scale / translation fitted with the pose kept; also the converted pose on the exact
   MANO skeleton (``MANO_MEAN_SHAPE``) and on the default hand with the OLD identity frame;
3. the link contacts: for every link that D-Grasp's label flags as touching (``link_contacts``:
   palm, then 3 links per finger in the order index, middle, ring, pinky, thumb: checked here
   against the fitted hands, see :data:`LINK_FINGER_ORDERS`), the signed distance (mm; negative =
   inside) from that link's skin (the rig vertices it owns) to the object mesh (repaired with
   the project's mesh repair), median / p90 per link kind; and for the unflagged links the same,
   as the contrast.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

from photohoi_bench.hand.constants import FINGER_JOINTS

logger = logging.getLogger(__name__)

DEFAULT_DATA_DIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "human-grasps"
#: surface samples per object for the distance queries (plus the mesh vertices)
SURFACE_SAMPLES = 60000
#: a link is "near" the object within this distance (m), for the finger-order check
NEAR_M = 0.005
LINK_KINDS = ("palm", "proximal", "middle", "distal")

#: candidate finger orders of D-Grasp's 15 finger links (after the palm); the first is the one the
#: data support (the benchmark prints the agreement of each with the fitted hands)
LINK_FINGER_ORDERS = {
    "index-middle-ring-pinky-thumb": ("index", "middle", "ring", "pinky", "thumb"),
    "index-middle-pinky-ring-thumb (MANO)": ("index", "middle", "pinky", "ring", "thumb"),
    "thumb-index-middle-ring-pinky (keypoints)": ("thumb", "index", "middle", "ring", "pinky"),
}
DGRASP_LINK_FINGERS = LINK_FINGER_ORDERS["index-middle-ring-pinky-thumb"]


def link_joints(fingers=DGRASP_LINK_FINGERS) -> list[int]:
    """The rig joint (link) of each of the 16 ``link_contacts`` flags: palm (0), then 3 per finger."""
    return [0] + [j for f in fingers for j in FINGER_JOINTS[f]]


def link_kind(flag: int) -> str:
    """palm / proximal / middle / distal of a ``link_contacts`` index."""
    return "palm" if flag == 0 else LINK_KINDS[1 + (flag - 1) % 3]


def load_grasps(data_dir: Path) -> dict:
    path = Path(data_dir) / "dexycb-train.npz"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the human grasps are not there (pass --data)")
    with np.load(path, allow_pickle=False) as d:
        return {k: d[k] for k in d.files}


def _percentiles(x: np.ndarray) -> dict:
    x = np.asarray(x, np.float64)
    return {"mean": float(x.mean()), "median": float(np.median(x)), "p90": float(np.percentile(x, 90)),
            "p95": float(np.percentile(x, 95)), "max": float(x.max())}


def fit_figures(keypoints: np.ndarray, prior: str) -> tuple[dict, object]:
    from photohoi_bench.hand.fit import fit_keypoints

    out = {}
    c0 = time.process_time()
    fit = fit_keypoints(keypoints, "right", prior_mean=prior)
    cpu = time.process_time() - c0
    per = fit.errors.mean(1) * 1e3
    out["shape_fit"] = {**_percentiles(per), "seconds_per_fit_wall": fit.seconds / len(keypoints),
                        "seconds_per_fit_cpu": cpu / len(keypoints), "batch_seconds_wall": fit.seconds,
                        "per_keypoint_mean_mm": (fit.errors.mean(0) * 1e3).round(3).tolist(), "prior": prior}
    nos = fit_keypoints(keypoints, "right", fit_shape=False)
    out["no_shape_fit"] = _percentiles(nos.errors.mean(1) * 1e3)
    return out, fit


def mano_figures(data: dict) -> dict:
    """MANO pose in, keypoints out (module docstring, item 2); keypoints_world frame."""
    from photohoi_bench.hand.fit import fit_keypoints
    from photohoi_bench.hand.ik import kabsch
    from photohoi_bench.hand.kinematics import forward
    from photohoi_bench.hand.mano_frame import dgrasp_pose_to_mano, mano_to_rig_rotations
    from photohoi_bench.hand.params import make_params
    from photohoi_bench.hand.rig import default_rig, rig_for
    from photohoi_bench.hand.shape import MANO_MEAN_SHAPE

    kp = data["keypoints_world"]
    go_m, hp_m = dgrasp_pose_to_mano(data["mano_pose"])
    go, hp = mano_to_rig_rotations(go_m, hp_m)
    init = make_params(hp, go, kp[:, 0])
    fit = fit_keypoints(kp, "right", fit_pose=False, init=init)
    exact = forward(rig_for("right", 1.0, MANO_MEAN_SHAPE), init).keypoints
    # before: the rig frame taken as MANO's (identity), the values as given; after a similarity alignment
    old = forward(default_rig("right"), make_params(data["mano_pose"][:, 3:], data["mano_pose"][:, :3], kp[:, 0])).keypoints
    r, t, s = kabsch(old, kp, with_scale=True)
    old = s[:, None, None] * np.einsum("bij,bnj->bni", r, old) + t[:, None]
    e = lambda k: np.linalg.norm(k - kp, axis=-1).mean(1) * 1e3
    return {"pose_kept_shape_fit": _percentiles(fit.errors.mean(1) * 1e3),
            "pose_on_mano_mean_shape": _percentiles(e(exact)),
            "old_identity_frame_as_given_aligned": _percentiles(e(old))}


def _object_queries(mesh_path: Path):
    import trimesh
    from scipy.spatial import cKDTree

    from photohoi_bench.geometry.mesh_io import load_mesh

    mesh = load_mesh(mesh_path, require_watertight=False)
    pts, _ = trimesh.sample.sample_surface_even(mesh, SURFACE_SAMPLES, seed=0)
    tree = cKDTree(np.vstack([np.asarray(pts), np.asarray(mesh.vertices)]))
    return mesh, tree


def link_distances(vertices: np.ndarray, owner: np.ndarray, mesh, tree) -> np.ndarray:
    """(16,) signed distance (m) of each rig link's skin to the object: the smallest distance of
    the link's vertices to the surface, negative when the deepest vertex is inside (then minus
    its depth). vertices (V, 3) in the object frame; owner (V,) the link (joint) of each vertex."""
    d, _ = tree.query(vertices)
    inside = mesh.contains(vertices) if getattr(mesh, "is_watertight", False) else np.zeros(len(vertices), bool)
    sd = np.where(inside, -d, d)
    return np.array([sd[owner == j].min() if np.any(owner == j) else np.nan for j in range(16)])


def contact_figures(data: dict, data_dir: Path, fit) -> dict:
    from photohoi_bench.hand.kinematics import forward
    from photohoi_bench.hand.params import make_params
    from photohoi_bench.hand.rig import rig_for

    flags = data["link_contacts"] > 0.5
    names = data["object_names"]
    dist = np.full((len(flags), 16), np.nan)  # per rig joint
    cache = {}
    for b, st in enumerate(fit.states):
        obj = int(data["object_index"][b])
        if obj not in cache:
            cache[obj] = _object_queries(Path(data_dir) / "meshes" / f"{names[obj]}.obj")
        mesh, tree = cache[obj]
        rig = rig_for("right", 1.0, st.shape)
        v = forward(rig, make_params(st.hand_pose, st.global_orient, st.transl, st.scale)).vertices[0]
        dist[b] = link_distances(v, np.argmax(rig.weights, 1), mesh, tree)
    orders = {}
    for name, fingers in LINK_FINGER_ORDERS.items():
        d = dist[:, link_joints(fingers)]
        near = d < NEAR_M
        orders[name] = {"agreement": float((near == flags).mean()),
                        "flagged_median_mm": float(np.median(d[flags]) * 1e3),
                        "flagged_mean_mm": float(np.mean(d[flags]) * 1e3)}
    d = dist[:, link_joints()] * 1e3
    per_kind = {}
    for kind in LINK_KINDS:
        cols = [i for i in range(16) if link_kind(i) == kind]
        sel, rest = d[:, cols][flags[:, cols]], d[:, cols][~flags[:, cols]]
        per_kind[kind] = {"flagged_n": int(sel.size), "flagged_median_mm": float(np.median(sel)) if sel.size else None,
                          "flagged_p90_mm": float(np.percentile(sel, 90)) if sel.size else None,
                          "flagged_p10_mm": float(np.percentile(sel, 10)) if sel.size else None,
                          "unflagged_median_mm": float(np.median(rest)) if rest.size else None}
    allf = d[flags]
    return {"finger_orders": orders, "per_kind": per_kind,
            "all_flagged": {"n": int(allf.size), "median_mm": float(np.median(allf)), "p90_mm": float(np.percentile(allf, 90)),
                            "share_within_5mm": float((allf < 5.0).mean()), "share_inside": float((allf < 0).mean())}}


def run(data_dir: Path = DEFAULT_DATA_DIR, n: int | None = None, prior: str = "mano", contacts: bool = True) -> dict:
    data = load_grasps(data_dir)
    if n is not None:
        data = {k: (v[:n] if v.ndim and len(v) == len(data["object_index"]) else v) for k, v in data.items()}
    doc = {"n_grasps": int(len(data["object_index"]))}
    figs, fit = fit_figures(data["keypoints_object"], prior)
    doc.update(figs)
    doc["mano_import"] = mano_figures(data)
    if contacts:
        doc["link_contacts"] = contact_figures(data, data_dir, fit)
    return doc


def _print(doc: dict) -> None:
    w = sys.stdout.write
    f = doc["shape_fit"]
    w(f"hand fit on {doc['n_grasps']} DexYCB grasps (one batch, prior {f['prior']}):\n")
    w(f"  keypoint error per grasp (mm): mean {f['mean']:.3f}  median {f['median']:.3f}  p95 {f['p95']:.3f}  max {f['max']:.3f}\n")
    w(f"  time per fit: {f['seconds_per_fit_wall']:.3f} s wall, {f['seconds_per_fit_cpu']:.3f} s CPU "
      f"(batch {f['batch_seconds_wall']:.1f} s)\n")
    g = doc["no_shape_fit"]
    w(f"  without shape (default hand, scale fitted): mean {g['mean']:.3f}  median {g['median']:.3f}  p95 {g['p95']:.3f}\n")
    m = doc["mano_import"]
    w("MANO pose in -> rig keypoints out (mean per grasp, mm):\n")
    for k, v in m.items():
        w(f"  {k:34s} mean {v['mean']:.3f}  median {v['median']:.3f}  p95 {v['p95']:.3f}  max {v['max']:.3f}\n")
    if "link_contacts" in doc:
        c = doc["link_contacts"]
        w("link_contacts finger order vs the fitted hands (flag == link within 5 mm):\n")
        for k, v in c["finger_orders"].items():
            w(f"  {k:44s} agreement {v['agreement']:.3f}  flagged median {v['flagged_median_mm']:.2f} mm, "
              f"mean {v['flagged_mean_mm']:.2f} mm\n")
        w("signed skin-to-object distance of the flagged links (mm; negative = inside):\n")
        for k, v in c["per_kind"].items():
            if v["flagged_n"]:
                w(f"  {k:9s} n={v['flagged_n']:4d}  median {v['flagged_median_mm']:6.2f}  p10 {v['flagged_p10_mm']:6.2f}  "
                  f"p90 {v['flagged_p90_mm']:6.2f}   (unflagged median {v['unflagged_median_mm']:.1f})\n")
        a = c["all_flagged"]
        w(f"  all       n={a['n']:4d}  median {a['median_mm']:6.2f}  p90 {a['p90_mm']:6.2f}  within 5 mm "
          f"{100 * a['share_within_5mm']:.1f} %, inside {100 * a['share_inside']:.1f} %\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m photohoi_bench.hand.benchmark", description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA_DIR, help="folder with dexycb-train.npz and meshes/")
    ap.add_argument("--n", type=int, default=None, help="only the first N grasps")
    ap.add_argument("--prior", choices=["mano", "rig"], default="mano", help="centre of the shape prior")
    ap.add_argument("--no-contacts", action="store_true", help="skip the link-contact distances")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args(argv)
    doc = run(args.data, args.n, args.prior, not args.no_contacts)
    if args.json:
        sys.stdout.write(json.dumps(doc, indent=1) + "\n")
    else:
        _print(doc)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
