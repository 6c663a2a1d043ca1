"""report/judge_change.py: the same trials under two judges."""

import numpy as np
import pandas as pd

from photohoi_bench.report.judge_change import compare, load_results, paired_difference_ci, to_markdown


def _frame(method, verdicts, start=0):
    n = len(verdicts)
    return pd.DataFrame({"method": [method] * n, "trial_id": [f"t/{i:03d}" for i in range(start, start + n)],
                         "tsr": [v[0] for v in verdicts], "scr": [v[1] for v in verdicts], "failure_category": [""] * n})


def test_compare_counts_only_common_trials_and_turned_verdicts(tmp_path):
    old = _frame("m", [(False, True)] * 6 + [(True, True)] * 4)  # trials 0-9
    new = _frame("m", [(True, True)] * 3 + [(False, False)] * 3, start=4)  # trials 4-9
    old.to_parquet(tmp_path / "old.parquet")
    (c,) = compare(load_results([tmp_path / "old.parquet"]), new)
    assert c.trials == 6
    # common trials 4-9: 4, 5 go (F, T) -> (T, T); 6 stays (T, T); 7-9 go (T, T) -> (F, F)
    assert np.isclose(c.old["tsr"], 100 * 4 / 6) and c.new["tsr"] == 50.0
    assert c.gained["tsr"] == 2 and c.lost["tsr"] == 3
    assert c.lost["scr"] == 3 and c.gained["scr"] == 0
    assert "| m | 6 |" in to_markdown([c], "judge-v1", "judge-v2.1")


def test_first_file_wins_on_repeated_trials(tmp_path):
    a, b = _frame("m", [(True, True)]), _frame("m", [(False, False)])
    a.to_parquet(tmp_path / "a.parquet")
    b.to_parquet(tmp_path / "b.parquet")
    df = load_results([tmp_path / "a.parquet", tmp_path / "b.parquet"])
    assert len(df) == 1 and bool(df["tsr"].iloc[0])


def test_paired_difference_interval():
    old = np.zeros(200, bool)
    new = np.r_[np.ones(50, bool), np.zeros(150, bool)]
    m, lo, hi = paired_difference_ci(old, new, seed=0)
    assert m == 25.0 and lo < 25.0 < hi and lo > 15.0 and hi < 35.0
    assert paired_difference_ci(old, old, seed=0) == (0.0, 0.0, 0.0)
