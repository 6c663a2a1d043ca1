"""The report: aggregation (bootstrap CIs, policy), tables with arrows and CIs for every method
and metric, plots, Parquet round trip, results JSON keys; all on synthetic results frames."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from photohoi_bench.report import aggregate as agg
from photohoi_bench.report import tables as tab
from photohoi_bench.report.build import read_parquet, results_json, write_parquet, write_report
from photohoi_bench.report.commands import report_command, results_markdown
from photohoi_bench.report.commands import results_json as results_json_cmd
from photohoi_bench.report.synthetic import synthetic_meta, synthetic_results

METHODS = ("graspd", "openhoi", "photohoi-v1", "photohoi-no-contact-prior", "photohoi-no-latent-opt")


@pytest.fixture(scope="module")
def df() -> pd.DataFrame:
    return synthetic_results(methods=METHODS, objects=("banana", "mug", "bowl", "knife"), trials_per_object=12, seed=3)


@pytest.fixture(scope="module")
def meta() -> dict:
    return synthetic_meta()


@pytest.fixture(scope="module")
def report(df, meta, tmp_path_factory):
    return write_report(df, meta, tmp_path_factory.mktemp("report"))


# ----------------------------------------------------------------------------------------------
# aggregation
# ----------------------------------------------------------------------------------------------
def test_bootstrap_ci_basics():
    x = np.random.default_rng(0).normal(10.0, 2.0, size=500)
    m, lo, hi = agg.bootstrap_ci(x, seed=1)
    assert lo < m < hi and m == pytest.approx(x.mean())
    assert 0.2 < hi - lo < 0.5  # ~ 2 * 1.96 * 2 / sqrt(500) = 0.35
    assert agg.bootstrap_ci(x, seed=1) == (m, lo, hi)  # seeded: identical
    assert agg.bootstrap_ci(np.r_[x, np.nan, np.nan], seed=1) == (m, lo, hi)  # NaN dropped
    assert all(math.isnan(v) for v in agg.bootstrap_ci([np.nan]))
    assert agg.bootstrap_ci([3.0]) == (3.0, 3.0, 3.0)
    assert agg.bootstrap_ci([2.0, 2.0, 2.0]) == (2.0, 2.0, 2.0)
    with pytest.raises(ValueError):
        agg.bootstrap_ci(x, resamples=0)


def test_summary_cis_contain_the_mean_and_are_deterministic(df):
    s1 = agg.summarize(df)
    pd.testing.assert_frame_equal(s1, agg.summarize(df))
    # row order (a resumed or parallel run) changes nothing, intervals included
    s2 = agg.summarize(df.sample(frac=1.0, random_state=5))
    pd.testing.assert_frame_equal(s1[["method", "metric", "n"]], s2[["method", "metric", "n"]])
    assert np.allclose(s1[["mean", "ci_low", "ci_high"]], s2[["mean", "ci_low", "ci_high"]], rtol=1e-12, equal_nan=True)
    fin = s1[np.isfinite(s1["mean"])]
    assert len(fin) == len(METHODS) * len(agg.REPORT_METRICS)
    assert (fin["ci_low"] <= fin["mean"]).all() and (fin["mean"] <= fin["ci_high"]).all()
    assert (fin["ci_high"] > fin["ci_low"]).all()


def test_interval_independent_of_other_methods(df):
    full = agg.summarize(df).set_index(["method", "metric"])
    one = agg.summarize(df[df["method"] == "openhoi"]).set_index(["method", "metric"])
    pd.testing.assert_frame_equal(full.loc[["openhoi"]], one)


def test_policy_rates_over_all_trials_geometry_over_sequences(df):
    s = agg.summarize(df).set_index(["method", "metric"])
    for m in METHODS:
        sub = df[df["method"] == m]
        assert s.loc[(m, "tsr"), "n"] == len(sub)
        assert s.loc[(m, "tsr"), "mean"] == pytest.approx(100.0 * sub["tsr"].mean())
        assert s.loc[(m, "scr"), "mean"] == pytest.approx(100.0 * sub["scr"].mean())
        with_seq = sub["iv_cm3"].notna()
        assert s.loc[(m, "iv_cm3"), "n"] == with_seq.sum() < len(sub)  # early failures excluded...
        assert s.loc[(m, "iv_cm3"), "mean"] == pytest.approx(sub.loc[with_seq, "iv_cm3"].mean())
        late_fail = sub["failure_category"].isin(["dropped", "collision", "unstable", "relation_not_met"])
        assert sub.loc[late_fail, "iv_cm3"].notna().all()  # ...later failures kept
    assert (s["higher_is_better"] == [agg.metric_info(m).higher_is_better for _, m in s.index]).all()


def test_method_order_and_tables():
    ms = agg.order_methods(["photohoi-v1", "text2hoi", "photohoi-no-b", "graspd", "photohoi-no-a"])
    assert ms == ["graspd", "text2hoi", "photohoi-no-a", "photohoi-no-b", "photohoi-v1"]
    assert agg.paper_methods(ms) == ["graspd", "text2hoi", "photohoi-v1"]
    assert agg.ablation_methods(ms) == ["photohoi-no-a", "photohoi-no-b", "photohoi-v1"]
    assert agg.ablation_methods(["graspd", "photohoi-v1"]) == []


def test_per_object_and_failures(df):
    rates = agg.per_object_rates(df)
    assert len(rates) == len(METHODS) * 4 and (rates["n_trials"] == 12).all()
    r = rates.set_index(["method", "object_id"]).loc[("graspd", "mug")]
    sub = df[(df["method"] == "graspd") & (df["object_id"] == "mug")]
    assert r["tsr"] == pytest.approx(100 * sub["tsr"].mean()) and r["scr"] == pytest.approx(100 * sub["scr"].mean())
    counts = agg.failure_counts(df)
    assert list(counts.index) == agg.order_methods(METHODS)
    assert (counts.sum(axis=1) == 48).all() and counts.columns[0] == "success"
    assert counts.loc["graspd", "success"] == int((df[df["method"] == "graspd"]["failure_category"].isna()).sum())


def test_validate_results(df):
    with pytest.raises(ValueError, match="missing column"):
        agg.validate_results(df.drop(columns=["tsr"]))
    with pytest.raises(ValueError, match="unexpected column"):
        agg.validate_results(df.assign(extra=1))
    with pytest.raises(ValueError, match="duplicate"):
        agg.validate_results(pd.concat([df, df.iloc[:1]]))


# ----------------------------------------------------------------------------------------------
# the written report
# ----------------------------------------------------------------------------------------------
def test_report_has_every_method_and_metric_with_arrows_and_cis(report, df):
    md = report["markdown"].read_text(encoding="utf-8")
    html = report["html"].read_text(encoding="utf-8")
    tex = report["latex"].read_text(encoding="utf-8")
    summary = agg.summarize(df)
    for text in (md, html):
        for m in METHODS:
            assert m in text
        for metric in agg.REPORT_METRICS:
            assert metric in text
        for label, arrow in (("IV", "\u2193"), ("ID", "\u2193"), ("CR", "\u2191"), ("SP", "\u2193"), ("TSR", "\u2191"), ("SCR", "\u2191")):
            assert f"{label} " in text and arrow in text
        for r in summary.itertuples(index=False):  # every mean with its interval
            assert f"{r.mean:.2f}" in text and f"[{r.ci_low:.2f}, {r.ci_high:.2f}]" in text, (r.method, r.metric)
    assert "| IV (cm^3) \u2193 | ID (mm) \u2193 | CR (%) \u2191 | SP (mm) \u2193 | TSR (%) \u2191 | SCR (%) \u2191 |" in md
    assert "Ablation study" in md and "photohoi-no-latent-opt" in md
    assert r"IV (cm$^3$) $\downarrow$" in tex and r"TSR (\%) $\uparrow$" in tex and r"\textbf{" in tex
    # run metadata: config, versions, git commit, seed
    for text in (md, html):
        assert "0123456789abcdef0123456789abcdef01234567" in text and "1234" in text
        assert "trials_per_object" in text and "mujoco" in text


def test_paper_table_best_is_bold_and_rule_before_photohoi(df):
    summary = agg.summarize(df)
    t = tab.paper_table(summary, agg.order_methods(METHODS))
    assert [row[0].text for row in t.rows] == ["graspd", "openhoi", "photohoi-v1"]
    assert t.rules_before == (2,)
    iv = summary[(summary["metric"] == "iv_cm3") & summary["method"].isin(["graspd", "openhoi", "photohoi-v1"])]
    best = iv.loc[iv["mean"].idxmin(), "method"]
    col = 2  # Method, Trials, IV
    assert [row[col].bold for row in t.rows] == [row[0].text == best for row in t.rows]


def test_report_is_deterministic(df, meta, report, tmp_path):
    again = write_report(df, meta, tmp_path / "again")
    for key in ("markdown", "html", "latex", "json"):
        assert again[key].read_bytes() == report[key].read_bytes(), key


def test_plots_written(report):
    assert [p.name for p in report["plots"]] == ["per_object_rates.png", "metric_distributions.png", "failure_breakdown.png"]
    for p in report["plots"]:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, p
        assert p.name in report["markdown"].read_text(encoding="utf-8")


def test_parquet_round_trip(df, meta, tmp_path):
    path = write_parquet(df, meta, tmp_path / "r.parquet")
    back, meta_back = read_parquet(path)
    assert meta_back == json.loads(json.dumps(meta))
    assert list(back.columns) == list(agg.RESULT_COLUMNS) and len(back) == len(df)
    for c in agg.RESULT_COLUMNS:
        a, b = df[c].tolist(), back[c].tolist()
        for x, y in zip(a, b):
            if agg.is_missing(x):
                assert agg.is_missing(y), c
            elif isinstance(x, float):
                assert x == pytest.approx(y), c
            else:
                assert x == y, c
    assert back["tsr"].dtype == bool and back["iv_cm3"].dtype == np.float64
    assert back["failure_category"].map(agg.is_missing).sum() == df["failure_category"].isna().sum()
    # the figures from the round-tripped frame equal the original's
    pd.testing.assert_frame_equal(agg.summarize(back), agg.summarize(df))
    # the report's own export reads back too
    assert pd.read_parquet(path).shape == df.shape


def test_results_json_keys(df, meta, report):
    doc = results_json(df, meta)
    assert json.loads(json.dumps(doc, allow_nan=False)) == doc  # strict JSON (NaN -> null)
    assert list(doc) == ["schema_version", "run", "n_trials", "methods", "objects", "metrics", "bootstrap", "policy",
                         "summary", "tables", "per_object", "failures"]
    assert doc["schema_version"] == 2 and doc["n_trials"] == len(df)
    assert set(doc["run"]) == {"run_id", "protocol", "seed", "git_commit", "resumed_at_commits", "started", "finished",
                           "versions", "config", "judge_version"}
    assert doc["run"]["judge_version"]  # the judge's version, or "unrecorded (...)" for an older run
    assert doc["methods"] == agg.order_methods(METHODS)
    assert set(doc["metrics"]) == set(agg.REPORT_METRICS)
    assert set(doc["metrics"]["iv_cm3"]) == {"label", "unit", "higher_is_better", "description"}
    assert doc["metrics"]["iv_cm3"]["higher_is_better"] is False and doc["metrics"]["tsr"]["higher_is_better"] is True
    assert doc["bootstrap"] == {"method": "percentile", "resamples": agg.BOOTSTRAP_RESAMPLES, "confidence": 0.95,
                                "seed": agg.BOOTSTRAP_SEED}
    for m in METHODS:
        s = doc["summary"][m]
        assert set(s) == {"n_trials", "metrics"} and set(s["metrics"]) == set(agg.REPORT_METRICS)
        for v in s["metrics"].values():
            assert set(v) == {"mean", "ci_low", "ci_high", "n"}
            assert v["ci_low"] <= v["mean"] <= v["ci_high"]
        assert set(doc["per_object"][m]) == {"banana", "bowl", "knife", "mug"}
        assert set(doc["per_object"][m]["mug"]) == {"n_trials", "tsr", "scr"}
        assert sum(doc["failures"][m].values()) == s["n_trials"] and "success" in doc["failures"][m]
    assert doc["tables"]["real_photo"]["metrics"] == ["iv_cm3", "id_mm", "cr_percent", "sp_mm", "tsr", "scr"]
    assert doc["tables"]["ablation"]["methods"][-1] == "photohoi-v1"
    paired = doc["tables"]["paired"]
    assert paired["reference"] == "photohoi-v1" and set(paired["methods"]) == set(METHODS) - {"photohoi-v1"}
    assert set(paired["methods"]["graspd"]) == {"n_trials", "tsr", "scr"}
    assert set(paired["methods"]["graspd"]["tsr"]) == {"mean", "ci_low", "ci_high", "gained", "lost"}
    assert json.loads(report["json"].read_text()) == doc
    assert results_json_cmd(df, meta) == doc


def test_nan_metric_and_no_ablation(meta, tmp_path):
    d = synthetic_results(methods=("graspd", "photohoi-v1"), objects=("mug",), trials_per_object=4, seed=1)
    d["sim_displacement_cm"] = np.nan  # a metric nobody measured
    doc = results_json(d, meta)
    assert doc["summary"]["graspd"]["metrics"]["sim_displacement_cm"] == {"mean": None, "ci_low": None, "ci_high": None, "n": 0}
    assert doc["tables"]["ablation"] is None
    paths = report_command(d, meta, tmp_path / "r")
    md = paths["markdown"].read_text(encoding="utf-8")
    assert "Ablation study" not in md and "n/a" in md
    assert "Real-photo" in results_markdown(d, meta)


def test_store_style_meta_keys(df):
    """The store's run row names its times started_at / finished_at."""
    meta = {"run_id": "r", "protocol": "p", "seed": 1, "git_commit": "abc+dirty", "started_at": "t0", "finished_at": None,
            "config": {}, "versions": {}, "status": "running"}
    run = results_json(df, meta)["run"]
    assert run["started"] == "t0" and run["finished"] is None and run["git_commit"] == "abc+dirty"


def test_empty_frame_is_an_error(df, meta, tmp_path):
    with pytest.raises(ValueError, match="no rows"):
        write_report(df.iloc[:0], meta, tmp_path)


def test_versioned_ablations_are_ablations_of_their_version():
    ms = ["heuristic-grasp-v1", "photohoi-v4", "photohoi-v4-no-hand-prior", "photohoi-v4-no-contact-prior"]
    assert [agg.is_ablation(m) for m in ms] == [False, False, True, True]
    assert agg.ablation_methods(ms) == ["photohoi-v4-no-contact-prior", "photohoi-v4-no-hand-prior", "photohoi-v4"]
    assert agg.paper_methods(ms) == ["heuristic-grasp-v1", "photohoi-v4"]


def _verdicts(method: str, tsr: list[int], scr: list[int] | None = None) -> pd.DataFrame:
    """A results frame of one method on trials t000, t001, ... with the given verdicts."""
    d = synthetic_results(methods=(method,), objects=("mug",), trials_per_object=len(tsr), seed=0)
    d = d.sort_values("trial_id").reset_index(drop=True)
    d["tsr"], d["scr"] = [bool(v) for v in tsr], [bool(v) for v in (scr if scr is not None else tsr)]
    return d


def test_paired_differences_count_the_same_trials():
    """Gained and lost are counted per trial, the mean is their difference over the common trials
    (a trial only one method has is left out), and the interval is that of the paired bootstrap."""
    ref = _verdicts("photohoi-v8", [1, 1, 0, 0, 1, 0, 1, 0])
    other = _verdicts("graspd-ref", [1, 0, 1, 1, 1, 0, 0, 0, 1])  # a 9th trial the reference lacks
    p = agg.paired_differences(pd.concat([ref, other], ignore_index=True))
    row = p[(p["method"] == "graspd-ref") & (p["metric"] == "tsr")].iloc[0]
    assert row["reference"] == "photohoi-v8" and row["n"] == 8
    assert (row["gained"], row["lost"]) == (2, 2) and row["mean"] == 0.0
    assert row["ci_low"] < 0.0 < row["ci_high"]
    # the same difference from the shared function, with the table's own generator
    old, new = np.array([1, 1, 0, 0, 1, 0, 1, 0], bool), np.array([1, 0, 1, 1, 1, 0, 0, 0], bool)
    assert agg.paired_difference_ci(old, new, seed=np.random.default_rng(
        agg._stable_seed(agg.BOOTSTRAP_SEED, "paired", "graspd-ref", "photohoi-v8", "tsr")))[1:] == (row["ci_low"], row["ci_high"])
    better = _verdicts("heuristic-grasp-v1", [1, 1, 1, 1, 1, 1, 1, 1])
    p = agg.paired_differences(pd.concat([ref, better], ignore_index=True))
    row = p[(p["method"] == "heuristic-grasp-v1") & (p["metric"] == "tsr")].iloc[0]
    assert row["mean"] == 50.0 and (row["gained"], row["lost"]) == (4, 0) and row["ci_low"] > 0.0


def test_paired_reference_is_the_newest_photohoi():
    assert agg.reference_method(["graspd-ref", "photohoi-v9", "photohoi-v10", "photohoi-v10-no-hand-prior"]) == "photohoi-v10"
    assert agg.reference_method(["photohoi", "photohoi-v2"]) == "photohoi-v2"
    assert agg.reference_method(["graspd-ref", "photohoi-no-hand-prior"]) is None
    d = synthetic_results(methods=("graspd", "openhoi"), objects=("mug",), trials_per_object=3, seed=1)
    assert agg.paired_differences(d).empty and tab.paired_table(agg.paired_differences(d)) is None


def test_report_has_the_paired_table(report):
    md = report["markdown"].read_text(encoding="utf-8")
    assert "### Paired differences against photohoi-v1 (the same trials)" in md
    assert "TSR gained / lost" in md and "\\label{tab:paired}" in report["latex"].read_text(encoding="utf-8")


def test_paired_rows_need_common_trials():
    ref = _verdicts("photohoi-v8", [1, 0])
    other = _verdicts("graspd-ref", [1, 1]).assign(trial_id=lambda d: "x/" + d["trial_id"])  # no trial in common
    assert agg.paired_differences(pd.concat([ref, other], ignore_index=True)).empty
    with pytest.raises(ValueError, match="reference"):
        agg.paired_differences(ref, reference="photohoi-v9")

