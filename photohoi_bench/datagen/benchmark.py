"""Benchmark of the grasp data engine (not a test): valid grasps per minute on one core, where the
time goes, what each candidate source yields and why the others were rejected (pre-filter
criterion, hold or shake test, wrap draws dropped before physics), on a fixed slice of the
generation order.

    python -m photohoi_bench.datagen.benchmark [--start 216] [--count 24] [--grasps-per-shape 8]
        [--pairs-per-shape 64] [--wraps-per-shape 32] [--cache-dir DIR]

The default slice (shapes 216-239 of the order: one of each object and primitive kind) is the
first of the shapes ``out/grasps-v1`` does not have; the default counts are those ``out/grasps-v2``
was made with. Nothing is written but the SDF/CoACD cache (a
fresh temporary one unless ``--cache-dir``: CoACD is part of a new shape's cost). One worker;
``data generate --workers 2`` runs two of these side by side on this machine's two cores.
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time
from collections import Counter
from dataclasses import replace

import numpy as np

from photohoi_bench.core.types import ACTIONS
from photohoi_bench.datagen.dataset import STAGES, GeneratorConfig, process_shape, shape_order

logger = logging.getLogger(__name__)


def run_slice(config: GeneratorConfig, start: int, count: int) -> dict:
    """Process shapes ``start .. start + count - 1`` of the generation order in this process;
    per-shape rows and totals (seconds, counts, kept per source)."""
    rows = []
    order = shape_order(config)[start:start + count]
    for index, spec in order:
        timings: dict = {}
        rejections: dict = {}
        t0 = time.perf_counter()
        out = process_shape(spec, index, config, timings=timings, rejections=rejections)
        wall = time.perf_counter() - t0
        templates = out["template"].tolist()
        rows.append({"shape_id": spec.shape_id, "wall_s": wall, "timings": timings, "rejections": rejections,
                     "attempted": int(out["attempted"].sum()), "prefiltered": int(out["prefiltered"].sum()),
                     "held": int(out["held"].sum()), "kept": int(out["kept"].sum()),
                     "kept_wraps": sum(t.startswith("wrap_") for t in templates),  # wrap_side / wrap_top
                     "kept_pairs": sum(t.endswith("_pair") for t in templates),  # pinch_pair / tripod_pair
                     "kept_by_action": {a: int(k) for a, k in zip(ACTIONS, out["kept"])}})
        logger.info("%-24s %6.1f s  attempted %3d  pre-filtered %3d  held %3d  kept %3d (%d pairs, %d wraps)  %s",
                    spec.shape_id, wall, rows[-1]["attempted"], rows[-1]["prefiltered"], rows[-1]["held"],
                    rows[-1]["kept"], rows[-1]["kept_pairs"], rows[-1]["kept_wraps"],
                    " ".join(f"{k} {v:.1f}" for k, v in timings.items() if v >= 0.05))
    wall = sum(r["wall_s"] for r in rows)
    kept = sum(r["kept"] for r in rows)
    stages = {s: sum(r["timings"].get(s, 0.0) for r in rows) for s in STAGES}
    rejections: dict[str, Counter] = {}
    for r in rows:
        for source, reasons in r["rejections"].items():
            rejections.setdefault(source, Counter()).update(reasons)
    return {"rows": rows, "wall_s": wall, "kept": kept, "kept_wraps": sum(r["kept_wraps"] for r in rows),
            "kept_pairs": sum(r["kept_pairs"] for r in rows),
            "rejections": rejections,
            "attempted": sum(r["attempted"] for r in rows), "prefiltered": sum(r["prefiltered"] for r in rows),
            "held": sum(r["held"] for r in rows), "kept_per_min": 60.0 * kept / wall if wall > 0 else float("nan"),
            "stages": stages}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--start", type=int, default=216)
    ap.add_argument("--count", type=int, default=24)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--grasps-per-shape", type=int, default=8)
    ap.add_argument("--pairs-per-shape", type=int, default=GeneratorConfig().pairs_per_shape)
    ap.add_argument("--wraps-per-shape", type=int, default=32)
    ap.add_argument("--cache-dir", default=None, help="SDF/CoACD cache (default: a fresh one, so CoACD is timed)")
    args = ap.parse_args()
    config = replace(GeneratorConfig(), seed=args.seed, grasps_per_shape=args.grasps_per_shape,
                     pairs_per_shape=args.pairs_per_shape, wraps_per_shape=args.wraps_per_shape, cache_dir=args.cache_dir or tempfile.mkdtemp(prefix="datagen-bench-"))
    res = run_slice(config, args.start, args.count)
    busy = sum(res["stages"].values())
    logger.info("%d shapes in %.1f s on one core (%.1f s/shape): %d attempted, %d pre-filtered, %d held, %d kept "
                "(%d antipodal pairs, %d scripted wraps, %d free optimised): %.1f valid grasps/min/core, yield %.1f %%",
                len(res["rows"]), res["wall_s"], res["wall_s"] / max(1, len(res["rows"])), res["attempted"],
                res["prefiltered"], res["held"], res["kept"], res["kept_pairs"], res["kept_wraps"],
                res["kept"] - res["kept_wraps"] - res["kept_pairs"],
                res["kept_per_min"], 100.0 * res["kept"] / max(1, res["attempted"]))
    logger.info("stages: %s", ", ".join(f"{k} {v:.1f} s ({100.0 * v / busy:.0f} %)" for k, v in res["stages"].items()
                                         if busy > 0 and v > 0))
    for source, reasons in sorted(res["rejections"].items()):
        logger.info("why %s candidates were not kept (a candidate may fail several criteria): %s", source,
                    ", ".join(f"{k} {v}" for k, v in reasons.most_common() if v))
    for r in res["rows"]:
        if r["kept"] == 0:
            logger.info("  %-24s kept none: %s", r["shape_id"], "; ".join(
                f"{src}: " + ", ".join(f"{k} {v}" for k, v in why.most_common(4) if v)
                for src, why in sorted(r["rejections"].items())))
    per_shape = np.array([r["kept"] for r in res["rows"]])
    logger.info("kept per shape: median %.1f, shapes with none %d of %d", float(np.median(per_shape)) if len(per_shape) else 0.0,
                int((per_shape == 0).sum()), len(per_shape))


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # the figures are the script's output
    main()
