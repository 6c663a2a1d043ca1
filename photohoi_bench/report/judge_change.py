"""What a judge change did to each method: the same trials judged by two judges, side by side.

    python -m photohoi_bench.report.judge_change \\
        --old judge-v1=reports/real-photo-v1/photohoi-v3-2000/results.parquet,reports/real-photo-v1/heuristic-grasp-v1/results.parquet \\
        --new judge-v2.1=REPORT_DIR/results.parquet --out REPORT_DIR/judge-change.md

Inputs are reports' ``results.parquet`` frames (one row per method and trial). Only the trials
both judges have, per method, are compared: TSR and SCR under each, the paired difference with
a percentile-bootstrap interval over those trials, and how many verdicts turned each way. A row
of the first frame that names a (method, trial) wins over a later one (several committed
reports repeat photohoi-v1's trials).
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from photohoi_bench.report.aggregate import BOOTSTRAP_SEED, _stable_seed, paired_difference_ci

logger = logging.getLogger(__name__)

KEY = ["method", "trial_id"]
VERDICTS = ("tsr", "scr")


def load_results(paths) -> pd.DataFrame:
    """One frame of (method, trial_id, tsr, scr, failure_category) rows from reports'
    ``results.parquet`` files; the first file's row wins on a repeated (method, trial_id)."""
    frames = [pd.read_parquet(p, columns=[*KEY, *VERDICTS, "failure_category"]) for p in paths]
    if not frames:
        raise ValueError("load_results: no results files given")
    df = pd.concat(frames, ignore_index=True)
    return df.drop_duplicates(KEY, keep="first").reset_index(drop=True)


@dataclass(frozen=True)
class MethodChange:
    """One method's verdicts on the trials both judges have (rates in %)."""

    method: str
    trials: int
    old: dict  # {"tsr": %, "scr": %}
    new: dict
    difference: dict  # {"tsr": (mean, low, high) percentage points}
    gained: dict  # {"tsr": trials false -> true}
    lost: dict  # {"tsr": trials true -> false}


def compare(old: pd.DataFrame, new: pd.DataFrame) -> list[MethodChange]:
    """Per method of ``new`` that ``old`` also has, on their common trials."""
    out = []
    for method in sorted(set(new["method"]) & set(old["method"])):
        o = old[old["method"] == method].set_index("trial_id")
        n = new[new["method"] == method].set_index("trial_id")
        common = sorted(set(o.index) & set(n.index))
        if not common:
            continue
        o, n = o.loc[common], n.loc[common]
        rates = lambda f: {v: float(f[v].astype(bool).mean() * 100.0) for v in VERDICTS}  # noqa: E731
        diff = {v: paired_difference_ci(o[v].astype(bool).to_numpy(), n[v].astype(bool).to_numpy(),
                                        seed=_stable_seed(BOOTSTRAP_SEED, method, v)) for v in VERDICTS}
        gained = {v: int((~o[v].astype(bool) & n[v].astype(bool)).sum()) for v in VERDICTS}
        lost = {v: int((o[v].astype(bool) & ~n[v].astype(bool)).sum()) for v in VERDICTS}
        out.append(MethodChange(method, len(common), rates(o), rates(n), diff, gained, lost))
    return out


def to_markdown(changes: list[MethodChange], old_label: str, new_label: str) -> str:
    lines = [f"| method | trials | TSR % {old_label} | TSR % {new_label} | TSR change, points [95% CI] | TSR gained / lost "
             f"| SCR % {old_label} | SCR % {new_label} | SCR change, points [95% CI] | SCR gained / lost |",
             "| :--- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for c in changes:
        cells = [c.method, str(c.trials)]
        for v in VERDICTS:
            m, lo, hi = c.difference[v]
            cells += [f"{c.old[v]:.2f}", f"{c.new[v]:.2f}", f"{m:+.2f} [{lo:+.2f}, {hi:+.2f}]", f"{c.gained[v]} / {c.lost[v]}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _labelled(arg: str) -> tuple[str, list[str]]:
    label, sep, paths = arg.partition("=")
    if not sep or not label or not paths:
        raise argparse.ArgumentTypeError(f"expected LABEL=PATH[,PATH...], got {arg!r}")
    return label, [p for p in paths.split(",") if p]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", type=_labelled, required=True, help="LABEL=results.parquet[,more.parquet]")
    ap.add_argument("--new", type=_labelled, required=True, help="LABEL=results.parquet[,more.parquet]")
    ap.add_argument("--out", type=Path, help="also write the table to this Markdown file")
    args = ap.parse_args(argv)
    (old_label, old_paths), (new_label, new_paths) = args.old, args.new
    table = to_markdown(compare(load_results(old_paths), load_results(new_paths)), old_label, new_label)
    if args.out is not None:
        args.out.write_text(table)
    logger.info("%s", table)
    return 0


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # the table is the script's output
    raise SystemExit(main())
