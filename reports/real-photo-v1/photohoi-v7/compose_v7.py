"""photohoi-v7 on all 2,000 trials, composed: its own runs where it can differ from photohoi-v6
(``v7-containers``: bin, bowl, plate, tray; ``v7-mug``) and ``v6-main`` on every other trial,
where v7's sequence is v6's bit for bit because a power placement exists (checked per trial on
the census of ``python -m photohoi_bench.methods.photohoi.placements``). A derived figure, not a
run: the script refuses if any v6-only trial lacks a power placement.

    python reports/real-photo-v1/photohoi-v7/compose_v7.py STORE CENSUS.json [RUN=METHOD ...]

STORE holds v6-main, v7-containers and v7-mug (and each RUN compared against, paired).
"""

import json
import sqlite3
import sys

import numpy as np

from photohoi_bench.report.aggregate import bootstrap_ci, paired_difference_ci


def outcomes(conn, run: str, method: str, columns: str = "tsr, scr") -> dict:
    """{trial_id: (column values)} of one method in one run."""
    return {r[0]: r[1:] for r in conn.execute(f"SELECT trial_id, {columns} FROM results WHERE run_id = ? AND method = ?",
                                              (run, method))}


def composed_v7(conn, census: dict, columns: str = "tsr, scr") -> dict:
    """v7's outcome per trial (``columns``): its own runs where it can differ from v6, v6-main
    where a power placement exists (v7's sequence is v6's there)."""
    v6 = outcomes(conn, "v6-main", "photohoi-v6", columns)
    v7 = {**outcomes(conn, "v7-containers", "photohoi-v7", columns), **outcomes(conn, "v7-mug", "photohoi-v7", columns)}
    rest = [t for t in v6 if t not in v7]
    if len(v6) != 2000 or len(v7) != 500 or not all(census[t] != "plan" and census[t] > 0 for t in rest):
        raise SystemExit("not composable: a trial outside v7's runs has no power placement (or a run is incomplete)")
    return {**{t: v6[t] for t in rest}, **v7}


def main(store: str, census_path: str, *baselines: str) -> None:
    conn = sqlite3.connect(f"file:{store}?mode=ro", uri=True)
    composed = composed_v7(conn, json.load(open(census_path)))
    trials = sorted(composed)
    for k, name in ((0, "TSR"), (1, "SCR")):
        mean, lo, hi = bootstrap_ci(100.0 * np.array([composed[t][k] for t in trials], float))
        print(f"photohoi-v7 (composed) {name} {mean:.2f} [{lo:.2f}, {hi:.2f}] on {len(trials)} trials")
    for spec in baselines:
        run, method = spec.split("=")
        other = outcomes(conn, run, method)
        common = [t for t in trials if t in other]
        for k, name in ((0, "TSR"), (1, "SCR")):
            old = np.array([other[t][k] for t in common])
            new = np.array([composed[t][k] for t in common])
            d, lo, hi = paired_difference_ci(old, new, seed=0)
            print(f"photohoi-v7 - {method} ({run}), {len(common)} paired trials: {name} {d:+.2f} [{lo:+.2f}, {hi:+.2f}]")


if __name__ == "__main__":
    main(*sys.argv[1:])
