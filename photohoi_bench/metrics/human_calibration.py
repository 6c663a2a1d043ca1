"""Calibration of the judge against real human grasps (``../shared/data/human-grasps``).

    python -m photohoi_bench.metrics.human_calibration [--data DIR] [--workers 2] \\
        [--per-object N] [--grips contact,bias] [--out reports/calibration/human-grasps-judge-v2.md]

The people of the capture (DexYCB's training split, as distributed with D-Grasp; see the data's
PROVENANCE.md) held every one of these objects, so a judge that fails their grasps fails real
hands. For every grasp (or the first ``--per-object`` grasps of each of the 20 objects):

1. **Fit**: the rig is fitted to the grasp's 21 keypoints in the object frame
   (:func:`photohoi_bench.hand.fit.fit_keypoints`: pose, scale and hand shape, all grasps in one
   batch; the older pose + scale IK :func:`photohoi_bench.hand.ik.fit_to_keypoints` where that
   module is absent). Reported: the mean keypoint error (mm).
2. **Static measures** of the fitted hand against the object mesh (repaired to watertight with
   the project's mesh repair, as the data's PROVENANCE.md asks): IV (cm^3), ID (mm), CR (%),
   SP (mm) of :mod:`photohoi_bench.metrics.geometric`.
3. **Physics** (:mod:`photohoi_bench.sim.grasp_tests`, MuJoCo, friction 1.0, the object's real
   mass ``object_mass_kg`` spread uniformly over its mesh): the six-direction hold test,
   lift-and-shake, and the tabletop pick-up (the object resting on the table at its pose before
   the grasp, ``object_pose_rest_world``; the hand 5 cm back along its approach with the open
   pre-shape, closing onto the person's final grasp, lifting 10 cm and holding 1 s).

Each grasp runs under every grip variant of ``--grips`` (:data:`GRIP_VARIANTS`; the judge's
default grip is ``judge``). The report gives the pass rates per object and overall and the
reasons of the failures (:func:`failure_reasons`), as Markdown and JSON (same stem).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

logger = logging.getLogger(__name__)

__all__ = ["DEFAULT_DATA_DIR", "GRIP_VARIANTS", "HumanGrasps", "evaluate_grasp", "failure_reasons", "fit_grasps",
           "load_human_grasps", "main", "object_geometry_of", "run_calibration", "summarize"]

DEFAULT_DATA_DIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "human-grasps"
DATA_FILE = "dexycb-train.npz"
FRICTION = 1.0
#: a hold whose object moved more than this during the gravity-free squeeze was pushed out (m)
PUSHED_OUT_M = 0.01
#: a pick-up whose object moved more than this while the hand approached was knocked (m)
KNOCKED_M = 0.02


#: the one variant setting that is not a SimConfig field: the pick-up's pre-shape rule
#: (``sim.grasp_tests.pickup_test(preshape=...)``; "fixed" where a variant does not name it)
PICKUP_PRESHAPE_KEY = "pickup_preshape"
#: ... and its closing rule (``pickup_test(closing=...)``; "full" where a variant does not name it)
PICKUP_CLOSING_KEY = "pickup_closing"


def _grip_variants() -> dict:
    """Grip variants measured (name -> SimConfig overrides; every switch explicit, so that a
    variant stays the same when the defaults move); ``judge`` is SimConfig's default."""
    plain = {"grip_mode": "contact", "grip_backout": False, "grip_thumb_opposition": False, "grip_release_ratio": 0.0,
             "grip_contact_floor": 0.0, "grip_settle_damping": 0.0}
    return {
        "judge": {},
        "judge+engaged": {"grip_close_in_ramp": False},
        # the judge's grip, the pick-up approached with the "clear" pre-shape (sim.grasp_tests.clear_preshape)
        "judge+clear": {PICKUP_PRESHAPE_KEY: "clear"},
        # the judge's grip, each digit's closing stopped where it first touches (grasp_tests._close_until_contact)
        "judge+touch": {PICKUP_CLOSING_KEY: "contact"},
        "judge+clear+touch": {PICKUP_PRESHAPE_KEY: "clear", PICKUP_CLOSING_KEY: "contact"},
        # compliant finger pads (SimConfig.finger_solref / finger_solimp): soft at first touch
        "judge+pad5": {"finger_solimp": (0.5, 0.95, 0.005)},
        "judge+pad10": {"finger_solimp": (0.3, 0.95, 0.01)},
        "judge+slow": {"finger_solref": (0.05, 1.0)},
        "judge+stiff": {"finger_solref": (0.01, 1.0), "finger_solimp": (0.95, 0.99, 0.001)},
        "judge+stiff2": {"finger_solref": (0.005, 1.0), "finger_solimp": (0.95, 0.99, 0.001)},
        "bias": {"grip_mode": "bias", "grip_backout": False, "grip_settle_damping": 0.0},
        "contact": plain,
        "contact+thumb": plain | {"grip_thumb_opposition": True},
        "contact+backout": plain | {"grip_backout": True, "grip_palm_backout_max_m": 0.0},
        "contact+palm": plain | {"grip_backout": True, "grip_backout_fingers": False, "grip_palm_backout_max_m": 0.02},
        "contact+regulate": plain | {"grip_release_ratio": 2.0},
        "contact+settle": plain | {"grip_settle_damping": 50.0},
        "contact+settle200": plain | {"grip_settle_damping": 200.0},
        "contact+floor": plain | {"grip_contact_floor": 0.12},
        "contact+floor+thumb": plain | {"grip_contact_floor": 0.12, "grip_thumb_opposition": True},
        "contact-strong": plain | {"grip_max_extra": 0.5, "grip_load_share": 1.0},
    }


GRIP_VARIANTS = _grip_variants()


@dataclass(frozen=True)
class HumanGrasps:
    """The grasp set (shapes as in PROVENANCE.md): object_names (O,), object_mass_kg (O,),
    object_index (N,), keypoints_object (N, 21, 3) m, object_pose_rest_world (N, 7) (pos, wxyz)."""

    root: Path
    object_names: tuple[str, ...]
    object_mass_kg: np.ndarray
    object_index: np.ndarray
    keypoints_object: np.ndarray
    object_pose_rest_world: np.ndarray

    def __len__(self) -> int:
        return len(self.object_index)


def load_human_grasps(root: str | Path = DEFAULT_DATA_DIR) -> HumanGrasps:
    """Read ``dexycb-train.npz`` of the human-grasp set at ``root``."""
    from photohoi_bench.core.errors import SchemaError

    root = Path(root)
    path = root / DATA_FILE
    if not path.is_file():
        raise SchemaError(f"{path}: the human-grasp set is missing (expected {DATA_FILE} under {root})")
    d = np.load(path)
    return HumanGrasps(root, tuple(str(x) for x in d["object_names"]), np.asarray(d["object_mass_kg"], np.float64),
                       np.asarray(d["object_index"], np.int64), np.asarray(d["keypoints_object"], np.float64),
                       np.asarray(d["object_pose_rest_world"], np.float64))


_GEOMETRY: dict = {}


def object_geometry_of(grasps: HumanGrasps, obj: int):
    """The ObjectGeometry of object ``obj``: its mesh repaired to watertight (merging vertices),
    a uniform density that gives the data's mass."""
    from photohoi_bench.geometry.mesh_io import load_mesh
    from photohoi_bench.objects.model import ObjectGeometry

    key = (str(grasps.root), obj)
    if key not in _GEOMETRY:
        name = grasps.object_names[obj]
        mesh = load_mesh(grasps.root / "meshes" / f"{name}.obj")
        density = float(grasps.object_mass_kg[obj]) / float(mesh.volume)
        _GEOMETRY[key] = ObjectGeometry(name, mesh, np.zeros(len(mesh.faces), np.int32), ("body",), density, {}, {})
    return _GEOMETRY[key]


def fit_grasps(keypoints: np.ndarray) -> dict:
    """Fit the rig to (N, 21, 3) keypoints. Returns arrays hand_pose (N, 45), global_orient (N, 3),
    transl (N, 3), scale (N,), shape (N, S) (zeros without a shape fit), error_mm (N,) and the
    fitter's name and seconds."""
    t0 = time.perf_counter()
    try:
        from photohoi_bench.hand.fit import fit_keypoints
    except ImportError:  # before the shape fit existed
        fit_keypoints = None
    if fit_keypoints is not None:
        fit = fit_keypoints(keypoints, "right", fit_shape=True, fit_scale=True)
        p = fit.params
        shape = np.asarray(fit.shape, np.float64)
        err, name = np.asarray(fit.mean_error), "hand.fit.fit_keypoints (pose, scale, shape)"
    else:
        from photohoi_bench.hand import default_rig, fit_to_keypoints

        fit = fit_to_keypoints(default_rig(), keypoints, fit_scale=True, iterations=100)
        p = fit.params
        shape = np.zeros((len(keypoints), 0))
        err, name = np.asarray(fit.mean_error), "hand.ik.fit_to_keypoints (pose, scale)"
    return {"hand_pose": np.asarray(p.hand_pose), "global_orient": np.asarray(p.global_orient),
            "transl": np.asarray(p.transl), "scale": np.asarray(p.scale), "shape": shape,
            "error_mm": err * 1e3, "fitter": name, "seconds": time.perf_counter() - t0}


def _rig(shape: np.ndarray):
    from photohoi_bench.hand import default_rig

    if shape.size == 0 or not np.any(shape):
        return default_rig()
    from photohoi_bench.hand.rig import rig_for

    return rig_for("right", 1.0, shape)


def _pose(p7: np.ndarray) -> np.ndarray:
    from photohoi_bench.geometry import rotations as rot

    t = np.eye(4)
    t[:3, :3] = rot.quat_to_matrix(np.asarray(p7[3:], np.float64))
    t[:3, 3] = p7[:3]
    return t


def failure_reasons(row: dict) -> list[str]:
    """Short reasons why a grasp's tests failed (empty when all passed)."""
    out = []
    h = row.get("hold")
    if h and not h["passed"]:
        if h["diverged"]:
            out.append("hold: simulation diverged")
        elif h["squeeze_contacts"] == 0:
            out.append("hold: no contact after the squeeze")
        elif h["squeeze_displacement_m"] > PUSHED_OUT_M:
            out.append("hold: object pushed out by the initial overlap / squeeze")
        else:
            bad = [d for d, ok in zip(h["directions"], h["per_direction_passed"]) if not ok]
            out.append(f"hold: slips under load ({','.join(bad)})")
    s = row.get("shake")
    if s and not s["passed"]:
        out.append("shake: diverged" if s["diverged"] else
                   "shake: dropped in the lift" if s["lift_displacement_m"] > 0.02 else "shake: dropped while shaken")
    p = row.get("pickup")
    if p and not p["passed"]:
        if p["diverged"]:
            out.append("pick-up: diverged")
        elif p["approach_displacement_m"] > KNOCKED_M:
            out.append("pick-up: the approaching hand knocked the object")
        elif p["rise_m"] < 0.01:
            out.append("pick-up: object not lifted (left on the table)")
        else:
            out.append("pick-up: object lifted, then slipped or dropped")
    return out


def evaluate_grasp(grasps: HumanGrasps, i: int, fit: dict, k: int, grips: tuple[str, ...]) -> dict:
    """The measures and tests of grasp ``i`` (its fit is row ``k`` of ``fit``) under every grip."""
    from photohoi_bench.geometry import rotations as rot
    from photohoi_bench.hand import forward, make_params
    from photohoi_bench.metrics.geometric import (
        contact_ratio, interpenetration_depth, interpenetration_volume, prepare_object, self_penetration_depth,
    )
    from photohoi_bench.sim.contract import SimConfig
    from photohoi_bench.sim.grasp_tests import hold_test, lift_and_shake_test, pickup_test

    obj = int(grasps.object_index[i])
    geom = object_geometry_of(grasps, obj)
    rig = _rig(fit["shape"][k])
    sl = slice(k, k + 1)
    params = make_params(fit["hand_pose"][sl], fit["global_orient"][sl], fit["transl"][sl], scale=fit["scale"][sl])
    t0 = time.perf_counter()
    measure = _MEASURE.get(obj) or _MEASURE.setdefault(obj, prepare_object(geom.mesh, name=geom.object_id))
    v = forward(rig, params).vertices
    row = {"grasp": int(i), "object": grasps.object_names[obj], "mass_kg": float(grasps.object_mass_kg[obj]),
           "fit_error_mm": float(fit["error_mm"][k]), "scale": float(fit["scale"][k]),
           "iv_cm3": float(np.mean(interpenetration_volume(v, np.asarray(rig.faces), measure)) * 1e6),
           "id_mm": float(np.mean(interpenetration_depth(v, measure)) * 1e3),
           "cr_percent": float(np.mean(contact_ratio(v, measure)) * 100.0),
           "sp_mm": float(np.max(self_penetration_depth(rig, params)) * 1e3),
           "static_s": time.perf_counter() - t0, "grips": {}}
    rest = _pose(grasps.object_pose_rest_world[i])
    r_world = rest[:3, :3] @ rot.axis_angle_to_matrix(fit["global_orient"][k])
    t_world = rest[:3, :3] @ fit["transl"][k] + rest[:3, 3]
    world = make_params(fit["hand_pose"][sl], rot.matrix_to_axis_angle(r_world)[None], t_world[None],
                        scale=fit["scale"][sl])
    for g in grips:
        overrides = dict(GRIP_VARIANTS[g])
        preshape = overrides.pop(PICKUP_PRESHAPE_KEY, "fixed")
        closing = overrides.pop(PICKUP_CLOSING_KEY, "full")
        config = replace(SimConfig(), **overrides)
        t0 = time.perf_counter()
        res = {"hold": hold_test(rig, params, geom, np.eye(4), config=config, friction=FRICTION).to_dict(),
               "shake": lift_and_shake_test(rig, params, geom, np.eye(4), config=config, friction=FRICTION).to_dict(),
               "pickup": pickup_test(rig, world, geom, rest, config=config, friction=FRICTION,
                                     preshape=preshape, closing=closing).to_dict()}
        res["reasons"] = failure_reasons(res)
        res["seconds"] = time.perf_counter() - t0
        row["grips"][g] = res
    return row


_MEASURE: dict = {}
_WORKER: dict = {}


def _init_worker(root: str, fit: dict, grips: tuple[str, ...]) -> None:
    import coacd

    coacd.set_log_level("off")
    _WORKER.update(grasps=load_human_grasps(root), fit=fit, grips=grips)


def _work(job: tuple[int, int]) -> dict:
    i, k = job
    try:
        return evaluate_grasp(_WORKER["grasps"], i, _WORKER["fit"], k, _WORKER["grips"])
    except Exception as exc:  # noqa: BLE001 - one broken grasp is reported, the run goes on
        logger.exception("grasp %d failed", i)
        return {"grasp": int(i), "error": f"{type(exc).__name__}: {exc}"}


def select(grasps: HumanGrasps, per_object: int | None) -> np.ndarray:
    """Indices of the grasps to run: all, or the first ``per_object`` of every object."""
    if per_object is None:
        return np.arange(len(grasps))
    return np.array(sorted(i for o in range(len(grasps.object_names))
                           for i in np.flatnonzero(grasps.object_index == o)[:per_object]), dtype=np.int64)


def run_calibration(root: str | Path = DEFAULT_DATA_DIR, *, indices=None, grips=("judge",), workers: int = 1,
                    partial: Path | None = None, command: str = "") -> dict:
    """Fit and test the selected grasps (all by default); returns the report document (rows in
    grasp order). With ``partial``, the document so far is rewritten there (JSON) after every
    grasp, so an interrupted run can still be reported (``--report-only``)."""
    from photohoi_bench.sim.grip import JUDGE_VERSION

    for g in grips:
        if g not in GRIP_VARIANTS:
            raise ValueError(f"grip variant {g!r}: expected one of {tuple(GRIP_VARIANTS)}")
    grasps = load_human_grasps(root)
    idx = np.arange(len(grasps)) if indices is None else np.asarray(indices, np.int64)
    t0 = time.perf_counter()
    fit = fit_grasps(grasps.keypoints_object[idx])
    logger.info("fitted %d grasps in %.1f s (%s): mean error %.2f mm", len(idx), fit["seconds"], fit["fitter"],
                float(np.mean(fit["error_mm"])))
    # round-robin over the objects: any prefix of an interrupted run covers every object alike
    objs = grasps.object_index[idx]
    rank = np.array([int(np.sum(objs[:k] == objs[k])) for k in range(len(idx))])
    jobs = [(int(idx[k]), int(k)) for k in np.lexsort((objs, rank))]
    rows: list[dict] = []

    def doc() -> dict:
        return {"judge_version": JUDGE_VERSION, "grips": list(grips),
                "grip_settings": {g: GRIP_VARIANTS[g] for g in grips}, "fitter": fit["fitter"],
                "fit_seconds": fit["seconds"], "wall_seconds": time.perf_counter() - t0, "n_grasps": len(rows),
                "n_selected": len(idx), "command": command, "rows": sorted(rows, key=lambda r: r["grasp"])}

    def done(row: dict) -> None:
        rows.append(row)
        logger.info("%d/%d grasp %d %s: %s", len(rows), len(jobs), row["grasp"], row.get("object", ""),
                    row.get("error") or {g: x["reasons"] or "pass" for g, x in row["grips"].items()})
        if partial is not None:
            partial.parent.mkdir(parents=True, exist_ok=True)
            partial.write_text(json.dumps(doc(), default=float))

    if workers > 1:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(workers, _init_worker, (str(root), fit, tuple(grips))) as pool:
            for row in pool.imap_unordered(_work, jobs, chunksize=1):
                done(row)
    else:
        _init_worker(str(root), fit, tuple(grips))
        for j in jobs:
            done(_work(j))
    return doc()


def _rate(xs) -> float:
    xs = list(xs)
    return 100.0 * float(np.mean(xs)) if xs else float("nan")


def summarize(doc: dict) -> dict:
    """Pass rates (%) per grip, overall and per object, and failure reason counts."""
    rows = [r for r in doc["rows"] if "error" not in r]
    out = {}
    for g in doc["grips"]:
        def rates(rs):
            gs = [r["grips"][g] for r in rs]
            return {"n": len(gs), "hold": _rate(x["hold"]["passed"] for x in gs),
                    "shake": _rate(x["shake"]["passed"] for x in gs),
                    "pickup": _rate(x["pickup"]["passed"] for x in gs),
                    "hold_and_pickup": _rate(x["hold"]["passed"] and x["pickup"]["passed"] for x in gs),
                    "all": _rate(x["hold"]["passed"] and x["shake"]["passed"] and x["pickup"]["passed"] for x in gs)}
        objects = sorted({r["object"] for r in rows})
        out[g] = {"overall": rates(rows), "per_object": {o: rates([r for r in rows if r["object"] == o]) for o in objects},
                  "reasons": dict(Counter(x for r in rows for x in r["grips"][g]["reasons"]).most_common())}
    return out


def _mean(rows, key) -> float:
    return float(np.mean([r[key] for r in rows])) if rows else float("nan")


def write_report(doc: dict, path: Path, command: str) -> None:
    """Markdown at ``path`` and the JSON document beside it (same stem)."""
    summary = summarize(doc)
    rows = [r for r in doc["rows"] if "error" not in r]
    errors = [r for r in doc["rows"] if "error" in r]
    fit_err = np.array([r["fit_error_mm"] for r in rows])
    lines = [f"# Human-grasp calibration of the judge ({doc['judge_version']})", "",
             f"judge: {doc['judge_version']}", "",
             f"Regenerate: `{command}`", "",
             f"{doc['n_grasps']} grasps (of {doc.get('n_selected', doc['n_grasps'])} selected) of ../shared/data/human-grasps (DexYCB training split via D-Grasp), "
             f"fitted with {doc['fitter']} in {doc['fit_seconds']:.1f} s; wall time {doc['wall_seconds'] / 60:.1f} min. "
             "Hold = six-direction hold test, shake = lift-and-shake, pick-up = tabletop pick-up "
             "(sim/grasp_tests.py); friction 1.0, the objects' real masses. "
             f"Grip settings per variant (overrides of SimConfig; `{PICKUP_PRESHAPE_KEY}` and `{PICKUP_CLOSING_KEY}` "
             f"are the pick-up's pre-shape and closing rules, `fixed` and `full` where absent): `{json.dumps(doc['grip_settings'])}`.", "",
             "## Fit and static measures", "",
             "| grasps | fit error mm (mean / median / max) | IV cm^3 | ID mm | CR % | SP mm |",
             "| ---: | :--- | ---: | ---: | ---: | ---: |",
             f"| {len(rows)} | {fit_err.mean():.2f} / {np.median(fit_err):.2f} / {fit_err.max():.2f} | "
             f"{_mean(rows, 'iv_cm3'):.2f} | {_mean(rows, 'id_mm'):.2f} | {_mean(rows, 'cr_percent'):.1f} | "
             f"{_mean(rows, 'sp_mm'):.2f} |", ""]
    if errors:
        lines += [f"{len(errors)} grasps raised (counted nowhere): " + "; ".join(f"{r['grasp']}: {r['error']}" for r in errors), ""]
    lines += ["## Pass rates (%) per grip variant", "",
              "| grip | grasps | hold | lift-and-shake | pick-up | hold and pick-up | all three |",
              "| :--- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for g, s in summary.items():
        o = s["overall"]
        lines.append(f"| {g} | {o['n']} | {o['hold']:.1f} | {o['shake']:.1f} | {o['pickup']:.1f} | "
                     f"{o['hold_and_pickup']:.1f} | {o['all']:.1f} |")
    for g, s in summary.items():
        lines += ["", f"## Per object: grip `{g}`", "",
                  "| object | grasps | mass kg | fit mm | CR % | ID mm | hold % | shake % | pick-up % |",
                  "| :--- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
        for obj, r in s["per_object"].items():
            rs = [x for x in rows if x["object"] == obj]
            lines.append(f"| {obj} | {r['n']} | {rs[0]['mass_kg']:.3f} | {_mean(rs, 'fit_error_mm'):.2f} | "
                         f"{_mean(rs, 'cr_percent'):.1f} | {_mean(rs, 'id_mm'):.2f} | {r['hold']:.0f} | {r['shake']:.0f} | "
                         f"{r['pickup']:.0f} |")
        lines += ["", f"Failure reasons (grip `{g}`; a grasp can have several):", ""]
        lines += [f"- {reason}: {n}" for reason, n in s["reasons"].items()] or ["- none"]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    doc = dict(doc, summary=summary, command=command)
    path.with_suffix(".json").write_text(json.dumps(doc, indent=1, default=float))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m photohoi_bench.metrics.human_calibration", description=__doc__.split("\n")[0])
    p.add_argument("--data", default=str(DEFAULT_DATA_DIR), help="the human-grasp folder (dexycb-train.npz, meshes/)")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--per-object", type=int, default=None, help="only the first N grasps of every object")
    p.add_argument("--grasps", default=None, help="comma-separated grasp indices (overrides --per-object)")
    p.add_argument("--grips", default="judge", help=f"comma-separated grip variants of {tuple(GRIP_VARIANTS)}")
    p.add_argument("--out", default=None, help="Markdown report path (JSON beside it)")
    p.add_argument("--report-only", default=None, metavar="JSON",
                   help="write the report of a stored (possibly partial) JSON document to --out and stop")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    command = "python -m photohoi_bench.metrics.human_calibration " + " ".join(argv if argv is not None else sys.argv[1:])
    if args.report_only:
        doc = json.loads(Path(args.report_only).read_text())
        write_report(doc, Path(args.out), doc.get("command") or command)
        return 0
    grasps = load_human_grasps(args.data)
    idx = (np.array([int(x) for x in args.grasps.split(",")]) if args.grasps else select(grasps, args.per_object))
    grips = tuple(g.strip() for g in args.grips.split(",") if g.strip())
    partial = Path(args.out).with_suffix(".partial.json") if args.out else None
    doc = run_calibration(args.data, indices=idx, grips=grips, workers=args.workers, partial=partial, command=command)
    if args.out:
        write_report(doc, Path(args.out), command)
    for g, s in summarize(doc).items():
        o = s["overall"]
        sys.stdout.write(f"{g}: hold {o['hold']:.1f} % shake {o['shake']:.1f} % pick-up {o['pickup']:.1f} % "
                         f"(n = {o['n']})\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
