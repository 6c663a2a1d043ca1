"""A grasps-v3 slice: the first shapes of each protocol category, generated with the real
generator, and its figures as Markdown: yield per category (held-out corpus variants only: the
corpus never holds a protocol instance), valid grasps per minute, the grasp-type mix, and the mix
against the real human grasps (:mod:`~photohoi_bench.datagen.mix`).

    python -m photohoi_bench.datagen.slice_report --out out/grasps-v3-slice --workers 2 \\
        --report reports/datagen/grasps-v3-slice.md

A larger ``--shapes-per-object`` resumes the same folder (the generator's resume).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
from collections import Counter
from pathlib import Path

import numpy as np

from photohoi_bench.core.types import ACTIONS

logger = logging.getLogger(__name__)

CPU_LOG = "cpu_log.jsonl"  # per session: wall, the workers' CPU seconds, kept, the load average at its end
DEFAULT_HUMAN_DIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "human-grasps"


def _fmt_mix(m: dict) -> str:
    if not m["n"]:
        return "| - | - | - |"
    hist = " / ".join(f"{100.0 * s:.0f}" for s in m["digits_share"])
    return f"| {100.0 * m['palm_share']:.0f} % | {m['digits_mean']:.2f} | {hist} |"


def slice_markdown(out: Path, human_dir: Path | None) -> str:
    """The slice's figures (module docstring) as Markdown."""
    from photohoi_bench.datagen.dataset import MANIFEST, Manifest, generation_summary, load_shard
    from photohoi_bench.datagen.mix import dataset_mix, human_mix

    man = Manifest.load(out / MANIFEST)
    gen = generation_summary(out)
    rows, types_kept = [], Counter()
    for s in man.shards:
        z = load_shard(out / s["file"])
        att, pre, held, kept = (int(np.sum(s[k])) for k in ("attempted", "prefiltered", "held", "kept"))
        kinds = Counter(z["grasp_type"].tolist())
        types_kept.update(kinds)
        rows.append(f"| {s['object_id']} | {s['shape_id']} | {z['shape_grasp_type']} | {att} | {pre} | {held} | {kept} | "
                    f"{100.0 * kept / max(att, 1):.1f} % | {', '.join(f'{k} {v}' for k, v in sorted(kinds.items())) or '-'} |")
    c = man.counts
    lines = [
        f"# grasps-v3 slice: {c['shapes']} shapes, {c['kept']} valid grasps", "",
        "Generator config (`manifest.json`): " + ", ".join(
            f"{k} {man.config[k]}" for k in ("version", "grasps_per_shape", "pairs_per_shape", "wraps_per_shape",
                                            "friction", "mass_factor")) + ".",
        "Validation: tabletop pick-up from the approach pre-shape with the judge's grip, then lift-and-shake, "
        "at the friction and mass factor above (the protocol's hard corner).", "",
        "| object | shape | grasp type | attempted | pre-filtered | picked up | kept | yield | kept by type |",
        "|---|---|---|---:|---:|---:|---:|---:|---|", *rows,
        f"| **all** | | | {c['attempted']} | {c['prefiltered']} | {c['held']} | {c['kept']} | "
        f"{100.0 * c['kept'] / max(c['attempted'], 1):.1f} % | "
        f"{', '.join(f'{k} {v}' for k, v in sorted(types_kept.items()))} |", "",
        "Per action (kept / attempted): " + ", ".join(
            f"{a} {c['by_action'][a]['kept']}/{c['by_action'][a]['attempted']}" for a in ACTIONS if a in c["by_action"]) + ".",
        "",
    ]
    sessions = gen["sessions"]
    if sessions:
        lines += ["| session | workers | shapes | wall | valid grasps | valid grasps/min |",
                  "|---|---:|---:|---:|---:|---:|"]
        for i, r in enumerate(sessions):
            lines.append(f"| {i + 1} ({r['git_commit'] or '?'}) | {r['workers']} | {r['shapes']} | {r['wall_s'] / 60:.1f} min | "
                         f"{r['kept']} | {r['kept_per_min'] or 0:.1f} |")
        cpu_path = out / CPU_LOG
        for r in ([json.loads(x) for x in cpu_path.read_text().splitlines() if x.strip()] if cpu_path.exists() else []):
            per_cpu_min = 60.0 * r["kept"] / max(r["workers_cpu_s"], 1e-9)
            lines += ["", f"CPU: the workers got {r['workers_cpu_s'] / 60:.1f} CPU-min in {r['wall_s'] / 60:.1f} min of wall "
                      f"(load average {', '.join(f'{x:.1f}' for x in r['loadavg_at_end'])} at the end, on 2 cores): "
                      f"{per_cpu_min:.1f} valid grasps per CPU-minute, i.e. {2 * per_cpu_min:.1f}/min on 2 uncontended "
                      "cores if the two workers scale perfectly (an estimate, not a measurement)."]
        share = gen["stage_share"]
        lines += ["", "Stage shares of the workers' time: " + ", ".join(
            f"{k} {100.0 * v:.0f} %" for k, v in sorted(share.items(), key=lambda kv: -kv[1])) + ".", ""]
    mix = dataset_mix(out)
    lines += ["## Grasp mix against real human grasps", "",
              "| grasps | n | palm in contact | digits in contact (mean) | 0 / 1 / 2 / 3 / 4 / 5 digits (%) |",
              "|---|---:|---:|---:|---|",
              f"| grasps-v3 slice, all kept | {mix['all']['n']} " + _fmt_mix(mix["all"])]
    for k, m in mix["by_type"].items():
        lines.append(f"| grasps-v3 slice, {k} | {m['n']} " + _fmt_mix(m))
    if human_dir is not None and (human_dir / "dexycb-train.npz").is_file():
        h = human_mix(human_dir)
        lab = h["labels"]
        lines.append(f"| DexYCB humans (link_contacts) | {lab['n']} " + _fmt_mix(lab))
        lines.append(f"| DexYCB humans, palm from keypoints (<= {1000 * h['palm_near_m']:.0f} mm) | {lab['n']} | "
                     f"{100.0 * h['palm_share_keypoints']:.0f} % | | |")
    lines.append("")
    return "\n".join(lines)


def main() -> None:
    from photohoi_bench.datagen.dataset import generate_dataset, grasps_v3_config
    from photohoi_bench.protocol.spec import PROTOCOL_OBJECTS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/grasps-v3-slice")
    ap.add_argument("--shapes-per-object", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cache-dir", default=os.environ.get("PHOTOHOI_CACHE_DIR"))
    ap.add_argument("--human-dir", default=str(DEFAULT_HUMAN_DIR))
    ap.add_argument("--report", default=None, help="write the Markdown here too")
    ap.add_argument("--no-generate", action="store_true", help="only report an existing slice")
    ap.add_argument("--objects", nargs="*", default=None, help="library ids (default: the 20 protocol objects)")
    for name in ("grasps", "pairs", "wraps"):
        ap.add_argument(f"--{name}-per-shape", type=int, default=None, help="default: grasps_v3_config's")
    args = ap.parse_args()
    counts = {f"{k}_per_shape": getattr(args, f"{k}_per_shape") for k in ("grasps", "pairs", "wraps")}
    objects = tuple(args.objects or PROTOCOL_OBJECTS)
    config = grasps_v3_config(object_filter=objects, cache_dir=args.cache_dir,
                              **{k: v for k, v in counts.items() if v is not None})
    out = Path(args.out)
    if not args.no_generate:
        import resource
        import time

        t0, c0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        man = generate_dataset(out, shapes=args.shapes_per_object * len(objects),
                               grasps_per_shape=config.grasps_per_shape, seed=args.seed, workers=args.workers,
                               config=config, progress=False)
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        # the CPU seconds the workers got: on a shared machine the wall clock measures the others too
        row = {"wall_s": time.perf_counter() - t0, "workers_cpu_s": (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime),
               "kept": man.counts["kept"], "loadavg_at_end": os.getloadavg()}
        with open(out / CPU_LOG, "a") as f:
            f.write(json.dumps(row) + "\n")
    md = slice_markdown(out, Path(args.human_dir) if args.human_dir else None)
    if args.report:
        Path(args.report).write_text(md)
    logger.info("%s", md)


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # the figures are the script's output
    main()
