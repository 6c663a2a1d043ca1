"""Write a run's report: Markdown, HTML and LaTeX tables, PNG plots, the aggregate JSON and a
Parquet export of the results frame (with the run metadata in the Parquet schema).

Layout of ``out_dir``::

    report.md  report.html  tables.tex  results.json  results.parquet
    plots/per_object_rates.png  plots/metric_distributions.png  plots/failure_breakdown.png

Everything is deterministic for the same frame and metadata (bootstrap seeded, methods ordered,
no timestamps added by the report itself).
"""

from __future__ import annotations

import datetime as _dt
import html
import json
import logging
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from photohoi_bench.report import aggregate as agg
from photohoi_bench.report import tables as tab
from photohoi_bench.report.plots import write_plots

logger = logging.getLogger(__name__)

__all__ = ["RESULTS_SCHEMA_VERSION", "PARQUET_META_KEY", "json_safe", "read_parquet", "results_json", "write_parquet",
           "write_report"]

#: version of the :func:`results_json` layout (bumped on any change of keys; 2: ``tables.paired``)
RESULTS_SCHEMA_VERSION = 2
#: key of the run metadata (JSON) in the Parquet schema metadata
PARQUET_META_KEY = b"photohoi_bench.run_meta"

_STR_COLS = ("run_id", "method", "trial_id", "protocol", "object_id", "scene_id", "instruction_id",
             "failure_category", "failure_message", "recording_path")
_FLOAT_COLS = ("iv_cm3", "id_mm", "cr_percent", "cr_coupled_percent", "sp_mm", "sim_displacement_cm", "duration_s")


# ----------------------------------------------------------------------------------------------
# JSON / metadata helpers
# ----------------------------------------------------------------------------------------------
def json_safe(v: Any) -> Any:
    """Plain JSON types: NaN/inf -> None, numpy scalars/arrays -> Python, paths/datetimes -> str."""
    if isinstance(v, dict):
        return {str(k): json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, set)):
        return [json_safe(x) for x in (sorted(v) if isinstance(v, set) else v)]
    if isinstance(v, np.ndarray):
        return json_safe(v.tolist())
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    if v is None or isinstance(v, (int, str)):
        return v
    if v is pd.NA or v is pd.NaT:
        return None
    if isinstance(v, (_dt.datetime, _dt.date, pd.Timestamp)):
        return v.isoformat()
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    if hasattr(v, "to_dict"):
        return json_safe(v.to_dict())
    return str(v)


def _meta_get(meta: dict, *keys: str, default: Any = None) -> Any:
    for k in keys:
        if k in meta and meta[k] is not None:
            return meta[k]
    return default


def _git_commit(meta: dict) -> Any:
    return _meta_get(meta, "git_commit", "git commit", "commit", "git")


def _run_block(meta: dict) -> dict:
    meta = dict(meta or {})
    return json_safe({
        "run_id": meta.get("run_id"), "protocol": meta.get("protocol"), "seed": meta.get("seed"),
        "git_commit": _git_commit(meta), "started": _meta_get(meta, "started", "started_at"),
        "finished": _meta_get(meta, "finished", "finished_at"),
        "resumed_at_commits": list(meta.get("resumed_at_commits") or ()),
        "versions": meta.get("versions") or {}, "config": meta.get("config") or {},
        "judge_version": judge_version_of(meta),
    })


def judge_version_of(meta: dict) -> str:
    """The judge (``sim.grip.JUDGE_VERSION``) a run was judged by: from its meta or its stored
    config; runs stored before the version was recorded say so."""
    from photohoi_bench.sim.grip import JUDGE_UNRECORDED

    meta = meta or {}
    v = _meta_get(meta, "judge_version", default=None) or _meta_get(meta.get("config") or {}, "judge_version", default=None)
    return str(v) if v else JUDGE_UNRECORDED


# ----------------------------------------------------------------------------------------------
# the aggregate figures
# ----------------------------------------------------------------------------------------------
def _aggregates(df: pd.DataFrame, *, resamples: int, seed: int) -> tuple[pd.DataFrame, ...]:
    """(summary, per-object rates, failure counts, paired differences) of a results frame."""
    agg.validate_results(df)
    summary = agg.summarize(df, resamples=resamples, seed=seed)
    return (summary, agg.per_object_rates(df), agg.failure_counts(df),
            agg.paired_differences(df, resamples=resamples, seed=seed))


def results_json(df: pd.DataFrame, meta: dict, *, resamples: int = agg.BOOTSTRAP_RESAMPLES,
                 seed: int = agg.BOOTSTRAP_SEED, _aggs: tuple | None = None) -> dict:
    """The aggregate figures of a run as a JSON-ready dict (stable keys, ``schema_version`` 2).

    Keys: ``schema_version``; ``run`` {run_id, protocol, seed, git_commit, started, finished,
    versions, config, judge_version (``sim.grip.JUDGE_VERSION`` of the run, or "unrecorded ..."
    for a run stored before it was recorded)}; ``n_trials``; ``methods`` (report order); ``objects``; ``metrics``
    {name: {label, unit, higher_is_better, description}}; ``bootstrap`` {method, resamples,
    confidence, seed}; ``policy`` {rates, geometric}; ``summary`` {method: {n_trials, metrics:
    {metric: {mean, ci_low, ci_high, n}}}}; ``tables`` {real_photo: {methods, metrics},
    ablation: {methods, metrics} | null, paired: {reference, metrics, methods: {method: {n_trials,
    tsr|scr: {mean, ci_low, ci_high, gained, lost}}}} | null (every method minus the newest
    PhotoHOI on their common trials, points; schema 2)}; ``per_object`` {method: {object_id: {n_trials, tsr,
    scr}}}; ``failures`` {method: {outcome: count}} (``success`` and every category present).
    Rates (tsr, scr) are percentages; NaN is written as null.
    """
    summary, rates, counts, paired = _aggs if _aggs is not None else _aggregates(df, resamples=resamples, seed=seed)
    methods = agg.order_methods(df["method"].unique())
    out_summary: dict = {}
    for m in methods:
        sub = summary[summary["method"] == m]
        out_summary[m] = {"n_trials": int((df["method"] == m).sum()),
                          "metrics": {r.metric: {"mean": r.mean, "ci_low": r.ci_low, "ci_high": r.ci_high, "n": int(r.n)}
                                      for r in sub.itertuples(index=False)}}
    per_object: dict = {}
    for r in rates.itertuples(index=False):
        per_object.setdefault(r.method, {})[r.object_id] = {"n_trials": int(r.n_trials), "tsr": r.tsr, "scr": r.scr}
    abl = agg.ablation_methods(methods)
    doc = {
        "schema_version": RESULTS_SCHEMA_VERSION,
        "run": _run_block(meta),
        "n_trials": len(df),
        "methods": methods,
        "objects": sorted(df["object_id"].astype(str).unique()),
        "metrics": {m: {"label": i.label, "unit": i.unit, "higher_is_better": i.higher_is_better, "description": i.description}
                    for m, i in ((m, agg.metric_info(m)) for m in agg.REPORT_METRICS)},
        "bootstrap": {"method": "percentile", "resamples": resamples, "confidence": agg.CONFIDENCE, "seed": seed},
        "policy": {"rates": "tsr/scr: percent of all trials; a failed trial counts as 0",
                   "geometric": "mean over trials with a finite value (those that produced a sequence); n reported"},
        "summary": out_summary,
        "tables": {"real_photo": {"methods": agg.paper_methods(methods), "metrics": list(agg.PAPER_COLUMNS)},
                   "ablation": {"methods": abl, "metrics": list(agg.PAPER_COLUMNS)} if abl else None,
                   "paired": _paired_json(paired)},
        "per_object": per_object,
        "failures": {m: {c: int(counts.loc[m, c]) for c in counts.columns} for m in counts.index},
    }
    return json_safe(doc)


def _paired_json(paired: pd.DataFrame) -> dict | None:
    """{reference, metrics, methods: {method: {n_trials, metric: {mean, ci_low, ci_high, gained, lost}}}} or None."""
    if paired.empty:
        return None
    methods: dict = {}
    for r in paired.itertuples(index=False):
        row = methods.setdefault(r.method, {"n_trials": int(r.n)})
        row[r.metric] = {"mean": r.mean, "ci_low": r.ci_low, "ci_high": r.ci_high, "gained": int(r.gained), "lost": int(r.lost)}
    return {"reference": str(paired["reference"].iloc[0]), "metrics": list(agg.PAIRED_METRICS), "methods": methods}


# ----------------------------------------------------------------------------------------------
# Parquet
# ----------------------------------------------------------------------------------------------
def _normalized(df: pd.DataFrame) -> pd.DataFrame:
    out = df.loc[:, list(agg.RESULT_COLUMNS)].copy()
    for c in _STR_COLS:
        out[c] = pd.Series([None if agg.is_missing(v) else str(v) for v in out[c]], index=out.index, dtype=object)
    for c in _FLOAT_COLS:
        out[c] = pd.to_numeric(out[c], errors="coerce").astype("float64")
    for c in ("tsr", "scr"):
        out[c] = out[c].fillna(False).astype(bool)
    for c in ("trial_index", "seed"):
        out[c] = pd.to_numeric(out[c]).astype("int64")
    return out.reset_index(drop=True)


def write_parquet(df: pd.DataFrame, meta: dict | None, path: str | os.PathLike) -> Path:
    """The results frame as Parquet (the interface columns, normalized dtypes: strings with nulls,
    float64 metrics, bool tsr/scr, int64 trial_index/seed); ``meta`` as JSON in the schema metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    agg.validate_results(df)
    fields = []
    for c in agg.RESULT_COLUMNS:
        t = pa.string() if c in _STR_COLS else pa.float64() if c in _FLOAT_COLS else pa.bool_() if c in ("tsr", "scr") else pa.int64()
        fields.append(pa.field(c, t))
    schema = pa.schema(fields, metadata={PARQUET_META_KEY: json.dumps(json_safe(meta or {}), sort_keys=True).encode()})
    table = pa.Table.from_pandas(_normalized(df), schema=schema, preserve_index=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, path)
    return path


def read_parquet(path: str | os.PathLike) -> tuple[pd.DataFrame, dict]:
    """(results frame, run metadata) from :func:`write_parquet`'s file; strings come back as
    ``object`` columns with None for missing values."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    raw = (table.schema.metadata or {}).get(PARQUET_META_KEY)
    meta = json.loads(raw) if raw else {}
    df = table.to_pandas(types_mapper=None)
    for c in _STR_COLS:
        df[c] = pd.Series([None if agg.is_missing(v) else str(v) for v in df[c]], dtype=object)
    return df, meta


# ----------------------------------------------------------------------------------------------
# the report
# ----------------------------------------------------------------------------------------------
def _tables(df: pd.DataFrame, summary, rates, counts, paired) -> list[tab.Table]:
    methods = agg.order_methods(df["method"].unique())
    out = [tab.paper_table(summary, methods)]
    out += [t for t in (tab.ablation_table(summary, methods), tab.paired_table(paired)) if t is not None]
    out += [tab.metrics_table(summary), tab.per_object_table(rates, methods), tab.failure_table(counts),
            tab.definitions_table(agg.REPORT_METRICS)]
    return out


def _failure_examples(df: pd.DataFrame, per_cell: int = 1) -> list[tuple[str, str, str, str]]:
    """(method, category, trial_id, message): the first ``per_cell`` failures of each pair, by trial id."""
    fails = df[[not agg.is_missing(c) for c in df["failure_category"]]]
    rows = []
    for m in agg.order_methods(fails["method"].unique()):
        sub = fails[fails["method"] == m]
        for cat in agg.failure_categories_present(sub):
            s = sub[sub["failure_category"].astype(str) == cat].sort_values("trial_id")
            for r in s.head(per_cell).itertuples(index=False):
                rows.append((m, cat, str(r.trial_id), "" if agg.is_missing(r.failure_message) else str(r.failure_message)))
    return rows


def _method_text(resamples: int, seed: int) -> str:
    return (f"Means with {int(agg.CONFIDENCE * 100)}% percentile-bootstrap confidence intervals ({resamples} resamples, "
            f"seed {seed}, one generator per (method, metric)). TSR and SCR are the percentage of all trials of a method "
            "(a failed trial counts as 0). Geometric metrics are averaged over the trials that produced a sequence "
            "(n given in the metrics table). \u2191 higher is better, \u2193 lower is better; the best mean of a column is bold.")


def _commit_text(commit: Any, resumed_at: Sequence[str] | None) -> str:
    return str(commit) + (f" (resumed at {', '.join(map(str, resumed_at))})" if resumed_at else "")


def _meta_rows(df: pd.DataFrame, meta: dict) -> list[tuple[str, str]]:
    from photohoi_bench.protocol.flips import flip_rate_text

    run = _run_block(meta)
    return [("run", str(run["run_id"])), ("protocol", str(run["protocol"])), ("seed", str(run["seed"])),
            ("git commit", _commit_text(run["git_commit"], run["resumed_at_commits"])),
            ("started", str(run["started"])), ("finished", str(run["finished"])),
            ("trials", str(len(df))), ("methods", ", ".join(agg.order_methods(df["method"].unique())))] + [
        (f"run {m.get('run_id')}", f"{', '.join(m.get('methods') or ())}; "
                                   f"commit {_commit_text(m.get('git_commit'), m.get('resumed_at_commits'))}; "
                                   f"{m.get('started_at')} to {m.get('finished_at')}; {m.get('status')}")
        for m in (meta or {}).get("runs", ())] + (
        [("trials compared", str(meta["common_trials"]))] if (meta or {}).get("common_trials") else []) + [
        ("IV definition", _iv_text(meta)), ("judge", judge_version_of(meta)), ("verdict", _verdict_text(meta)),
        ("verdict flips", flip_rate_text(judge_version_of(meta)))]


def _verdict_text(meta: dict) -> str:
    """The run's verdict rule and, under ``majority3``, the flips its own perturbed replays showed."""
    from photohoi_bench.protocol.flips import rate_text
    from photohoi_bench.protocol.store import verdict_rule

    rule = verdict_rule((meta or {}).get("config"))
    flips = (meta or {}).get("verdict_flips") or {}
    majority = "the majority of the judged replay and two with the object's start moved by 1 um"
    text = {"single": "single: the judged replay (a policy's episode) alone",
            "majority3": f"majority3: {majority}",
            "auto": (f"auto: {majority} for the kinds of method whose verdicts flip more than 1 % under the judge "
                     "(closed-loop policies), the judged replay alone for the others")}.get(rule, rule)
    if not flips:
        return text
    parts = [f"{m} {rate_text(f, n)}" for m, (f, n) in sorted(flips.items())]
    return text + "; perturbed replays that differ from the first in this run: " + "; ".join(parts)


def _iv_text(meta: dict) -> str:
    """Which IV the run's iv_cm3 column holds (the protocol measures the default unless told)."""
    from photohoi_bench.metrics.geometric import DEFAULT_IV_METHOD, IV_METHODS

    method = str(_meta_get(meta or {}, "iv_method", default=None) or DEFAULT_IV_METHOD)
    return f"{method}: {IV_METHODS.get(method, 'unknown method')}"


def _markdown(df, meta, tables, plots, out_dir: Path, examples, resamples, seed) -> str:
    run = _run_block(meta)
    L = [f"# photohoi-bench report: run {run['run_id']}", "", "| | |", "|---|---|"]
    L += [f"| {k} | {tab._md_escape(v)} |" for k, v in _meta_rows(df, meta)]
    L += ["", _method_text(resamples, seed), ""]
    for t in tables:
        L += [tab.to_markdown(t)]
    if examples:
        L += ["### Failure examples", "", "| Method | Category | Trial | Message |", "| :--- | :--- | :--- | :--- |"]
        L += [f"| {m} | {c} | {tab._md_escape(t)} | {tab._md_escape(msg)} |" for m, c, t, msg in examples]
        L += [""]
    L += ["## Plots", ""]
    L += [f"![{p.stem}]({p.relative_to(out_dir).as_posix()})\n" for p in plots]
    L += ["## Versions", "", "| package | version |", "|---|---|"]
    L += [f"| {k} | {v} |" for k, v in sorted((run["versions"] or {}).items())]
    L += ["", "## Config", "", "```json", json.dumps(run["config"], indent=2, sort_keys=True), "```", ""]
    return "\n".join(L)


_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1400px}
table{border-collapse:collapse;margin:1em 0;font-size:13px}
th,td{padding:3px 8px;border-bottom:1px solid #ddd}
thead th{border-bottom:2px solid #333}
tr.rule td{border-top:2px solid #333}
caption{font-weight:bold;text-align:left;padding:4px 0}
.ci{color:#666;font-size:90%}
.note{color:#555;font-size:12px;font-style:italic}
img{max-width:100%;border:1px solid #eee;margin:0.5em 0}
pre{background:#f6f6f6;padding:1em;overflow:auto}"""


def _html(df, meta, tables, plots, out_dir: Path, examples, resamples, seed) -> str:
    e = html.escape
    run = _run_block(meta)
    H = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
         f"<title>photohoi-bench report: {e(str(run['run_id']))}</title>", f"<style>{_CSS}</style></head><body>",
         f"<h1>photohoi-bench report: run {e(str(run['run_id']))}</h1>", '<table class="meta">']
    H += [f"<tr><th>{e(k)}</th><td>{e(v)}</td></tr>" for k, v in _meta_rows(df, meta)]
    H += ["</table>", f"<p>{e(_method_text(resamples, seed))}</p>"]
    for t in tables:
        H += [f"<h2>{e(t.title)}</h2>", tab.to_html(t)]
    if examples:
        H += ["<h2>Failure examples</h2>", '<table class="report-table" id="failure_examples"><thead><tr>'
              "<th>Method</th><th>Category</th><th>Trial</th><th>Message</th></tr></thead><tbody>"]
        H += [f"<tr><td>{e(m)}</td><td>{e(c)}</td><td>{e(t)}</td><td>{e(msg)}</td></tr>" for m, c, t, msg in examples]
        H += ["</tbody></table>"]
    H += ["<h2>Plots</h2>"]
    H += [f'<figure><img src="{e(p.relative_to(out_dir).as_posix())}" alt="{e(p.stem)}"><figcaption>{e(p.stem)}</figcaption></figure>'
          for p in plots]
    H += ["<h2>Versions</h2>", "<table>"]
    H += [f"<tr><th>{e(str(k))}</th><td>{e(str(v))}</td></tr>" for k, v in sorted((run["versions"] or {}).items())]
    H += ["</table>", "<h2>Config</h2>", f"<pre>{e(json.dumps(run['config'], indent=2, sort_keys=True))}</pre>", "</body></html>", ""]
    return "\n".join(H)


def write_report(df: pd.DataFrame, meta: dict, out_dir: str | os.PathLike, *, resamples: int = agg.BOOTSTRAP_RESAMPLES,
                 seed: int = agg.BOOTSTRAP_SEED, plots: bool = True) -> dict:
    """Write the report of one run; returns ``{"markdown", "html", "latex", "json", "parquet": Path,
    "plots": [Path, ...]}``."""
    agg.validate_results(df)
    if len(df) == 0:
        raise ValueError("write_report: the results frame has no rows (nothing to report)")
    meta = dict(meta or {})
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    aggs = _aggregates(df, resamples=resamples, seed=seed)
    summary, rates, counts, _ = aggs
    tables = _tables(df, *aggs)
    plot_paths = write_plots(df, out / "plots", summary=summary, rates=rates, counts=counts) if plots else []
    examples = _failure_examples(df)
    md = out / "report.md"
    md.write_text(_markdown(df, meta, tables, plot_paths, out, examples, resamples, seed), encoding="utf-8")
    hp = out / "report.html"
    hp.write_text(_html(df, meta, tables, plot_paths, out, examples, resamples, seed), encoding="utf-8")
    tex = out / "tables.tex"
    tex.write_text("% photohoi-bench report tables (booktabs)\n" + "\n".join(tab.to_latex(t) for t in tables), encoding="utf-8")
    js = out / "results.json"
    js.write_text(json.dumps(results_json(df, meta, resamples=resamples, seed=seed, _aggs=aggs), indent=2, sort_keys=False) + "\n",
                  encoding="utf-8")
    pq_path = write_parquet(df, meta, out / "results.parquet")
    logger.info("wrote report %s", md)
    return {"markdown": md, "html": hp, "latex": tex, "json": js, "parquet": pq_path, "plots": plot_paths}
