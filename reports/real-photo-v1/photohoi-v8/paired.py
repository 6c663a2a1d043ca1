"""photohoi-v8's run against photohoi-v7 (composed, as ``../photohoi-v7/compose_v7.py`` composes it)
and against other runs, paired on the trials both have: TSR, SCR and SP.

    python reports/real-photo-v1/photohoi-v8/paired.py STORE CENSUS.json v8-2000 [RUN=METHOD ...]

STORE holds v6-main, v7-containers, v7-mug, the v8 run and each RUN compared against.
"""

import importlib.util
import json
import sqlite3
import sys
from pathlib import Path

import numpy as np

from photohoi_bench.report.aggregate import bootstrap_ci, paired_difference_ci


def _compose_v7_module():
    """``../photohoi-v7/compose_v7.py`` (a report script, not a package module), loaded by path."""
    path = Path(__file__).resolve().parents[1] / "photohoi-v7" / "compose_v7.py"
    spec = importlib.util.spec_from_file_location("compose_v7", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


COMPOSE = _compose_v7_module()
COLUMNS = "tsr, scr, sp_mm"


def outcomes(conn, run: str, method: str) -> dict:
    """{trial_id: (tsr, scr, sp_mm)} of one method in one run."""
    return COMPOSE.outcomes(conn, run, method, COLUMNS)


def compare(name: str, base: dict, new: dict) -> None:
    common = sorted(set(base) & set(new))
    for k, metric in ((0, "TSR"), (1, "SCR")):
        old, cur = np.array([base[t][k] for t in common]), np.array([new[t][k] for t in common])
        d, lo, hi = paired_difference_ci(old, cur, seed=0)
        print(f"photohoi-v8 - {name}, {len(common)} paired trials: {metric} {100 * cur.mean():.2f} vs {100 * old.mean():.2f}, "
              f"{d:+.2f} [{lo:+.2f}, {hi:+.2f}] ({int(((cur == 1) & (old == 0)).sum())} gained, {int(((cur == 0) & (old == 1)).sum())} lost)")
    sp = [(base[t][2], new[t][2]) for t in common if base[t][2] is not None and new[t][2] is not None]
    if sp:
        a, b = np.array(sp, float).T
        print(f"  SP mm on {len(sp)} trials with a sequence: {b.mean():.2f} vs {a.mean():.2f}")


def main(store: str, census_path: str, v8_run: str, *others: str) -> None:
    conn = sqlite3.connect(f"file:{store}?mode=ro", uri=True)
    v8 = outcomes(conn, v8_run, "photohoi-v8")
    for k, metric in ((0, "TSR"), (1, "SCR")):
        mean, lo, hi = bootstrap_ci(100.0 * np.array([v8[t][k] for t in sorted(v8)], float))
        print(f"photohoi-v8 ({v8_run}) {metric} {mean:.2f} [{lo:.2f}, {hi:.2f}] on {len(v8)} trials")
    compare("photohoi-v7 (composed)", COMPOSE.composed_v7(conn, json.load(open(census_path)), COLUMNS), v8)
    for spec in others:
        run, method = spec.split("=")
        compare(f"{method} ({run})", outcomes(conn, run, method), v8)


if __name__ == "__main__":
    main(*sys.argv[1:])
