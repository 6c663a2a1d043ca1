"""Aggregate figures of a protocol run: per-method means with 95% bootstrap confidence intervals,
per-object TSR/SCR, failure-category counts, and the paper's tables as data.

The input is the results DataFrame of the protocol store, one row per (run, method, trial), with
exactly the columns of :data:`RESULT_COLUMNS`.

Aggregation policy (the same everywhere: tables, plots, ``results --json``)
-------------------------------------------------------------------------
- **TSR and SCR** are percentages over *all* trials of a method. A trial that failed at any
  stage (parse, plan, synthesis, sim_error, ...) counts as a failure (0); no trial is ever
  dropped from the denominator.
- **Geometric metrics** (IV, ID, CR, CR-coupled, SP) and ``sim_displacement_cm`` are averaged
  over the trials that have a finite value, i.e. the trials that produced a sequence (a trial that
  failed before synthesis has NaN there). Trials that produced a sequence and then failed in
  physics (dropped, relation_not_met, ...) are *included*: their geometry is as measured. The
  number of trials behind every figure is reported (``n``), so a method that fails early on many
  trials cannot hide it.
- **Confidence intervals**: non-parametric bootstrap of the mean, :data:`BOOTSTRAP_RESAMPLES`
  resamples with replacement, percentile method, level :data:`CONFIDENCE` (95%). The generator
  of each (method, metric) interval is seeded from (``seed``, method, metric) through a stable
  hash (CRC-32) and resamples the trials in ``trial_id`` order, so an interval does not change
  when another method is added to the run or when the store returns the rows in another order
  (resumed or parallel runs), and the same run gives the same intervals every time. One trial gives a zero-width interval; no trial
  gives NaN.

Method order (deterministic): baselines (ids not starting with ``photohoi``) alphabetically, then
the PhotoHOI ablations (``photohoi-no-*``, ``photohoi-vN-no-*``) alphabetically, then the PhotoHOI main method(s)
(as in the paper: PhotoHOI last, under a rule).
"""

from __future__ import annotations

import math
import re
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from photohoi_bench.core.types import FAILURE_CATEGORIES

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "BOOTSTRAP_SEED",
    "CONFIDENCE",
    "GEOMETRIC_METRICS",
    "METRIC_LABELS",
    "PAPER_COLUMNS",
    "RATE_METRICS",
    "REPORT_METRICS",
    "RESULT_COLUMNS",
    "MetricInfo",
    "ablation_methods",
    "bootstrap_ci",
    "failure_counts",
    "is_ablation",
    "is_missing",
    "is_photohoi_main",
    "failure_categories_present",
    "paper_methods",
    "SUCCESS_LABEL",
    "metric_info",
    "metric_values",
    "order_methods",
    "paired_difference_ci",
    "paired_differences",
    "per_object_rates",
    "reference_method",
    "summarize",
    "validate_results",
]

#: the columns of the results DataFrame (the protocol store's interface), in this order
RESULT_COLUMNS: tuple[str, ...] = (
    "run_id", "method", "trial_id", "protocol", "object_id", "scene_id", "instruction_id",
    "trial_index", "seed", "tsr", "scr", "iv_cm3", "id_mm", "cr_percent", "cr_coupled_percent",
    "sp_mm", "sim_displacement_cm", "failure_category", "failure_message", "duration_s",
    "recording_path",
)

#: metrics averaged over the trials with a finite value (those that produced a sequence)
GEOMETRIC_METRICS: tuple[str, ...] = ("iv_cm3", "id_mm", "cr_percent", "cr_coupled_percent", "sp_mm", "sim_displacement_cm")
#: boolean per-trial outcomes, reported as percentages over all trials
RATE_METRICS: tuple[str, ...] = ("tsr", "scr")
#: every metric of the report, in report order
REPORT_METRICS: tuple[str, ...] = GEOMETRIC_METRICS + RATE_METRICS
#: the paper's real-photo table (Tab. ``real``): IV, ID, CR, SP, TSR, SCR
PAPER_COLUMNS: tuple[str, ...] = ("iv_cm3", "id_mm", "cr_percent", "sp_mm", "tsr", "scr")
#: short labels as in the paper
METRIC_LABELS: dict[str, str] = {
    "iv_cm3": "IV", "id_mm": "ID", "cr_percent": "CR", "cr_coupled_percent": "CR-coupled",
    "sp_mm": "SP", "sim_displacement_cm": "SimDisp", "tsr": "TSR", "scr": "SCR",
}

#: bootstrap resamples per interval (documented; changing it changes the intervals)
BOOTSTRAP_RESAMPLES = 2000
#: base seed of the bootstrap generators
BOOTSTRAP_SEED = 0
#: confidence level of the intervals
CONFIDENCE = 0.95

#: an ablation's id: PhotoHOI's (optionally versioned: ``photohoi-v4-no-...``) with one part removed
_ABLATION_ID = re.compile(r"^photohoi(-v\d+)?-no-")
#: label of a success (no failure category) in failure tables
SUCCESS_LABEL = "success"


@dataclass(frozen=True)
class MetricInfo:
    """What the report needs to know about a metric (from ``metrics.registry.METRICS``)."""

    name: str
    label: str
    unit: str
    higher_is_better: bool
    description: str

    @property
    def arrow(self) -> str:
        return "\u2191" if self.higher_is_better else "\u2193"


def metric_info(name: str) -> MetricInfo:
    """Unit, direction and description of ``name`` from the metric registry (rates in %)."""
    from photohoi_bench.metrics.registry import METRICS

    md = METRICS.metadata(name)
    unit = "%" if name in RATE_METRICS else str(md.get("unit", ""))
    return MetricInfo(name, METRIC_LABELS.get(name, name), unit, bool(md["higher_is_better"]), str(md.get("description", "")))


# ----------------------------------------------------------------------------------------------
# input checks and method order
# ----------------------------------------------------------------------------------------------
def validate_results(df: pd.DataFrame) -> pd.DataFrame:
    """Check the interface columns; returns ``df`` (raises ValueError naming what is missing)."""
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"results: expected a pandas DataFrame, got {type(df).__name__}")
    missing = [c for c in RESULT_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"results DataFrame: missing column(s) {missing}; expected exactly {list(RESULT_COLUMNS)}")
    extra = [c for c in df.columns if c not in RESULT_COLUMNS]
    if extra:
        raise ValueError(f"results DataFrame: unexpected column(s) {extra}; expected exactly {list(RESULT_COLUMNS)}")
    dup = df.duplicated(["run_id", "method", "trial_id"])
    if dup.any():
        first = df.loc[dup, ["run_id", "method", "trial_id"]].iloc[0].tolist()
        raise ValueError(f"results DataFrame: duplicate (run_id, method, trial_id) rows, e.g. {first}")
    return df


def is_ablation(method: str) -> bool:
    """``photohoi-no-*`` (photohoi-v1's ablations) or ``photohoi-vN-no-*`` (a version's)."""
    return _ABLATION_ID.match(method) is not None


def is_photohoi_main(method: str) -> bool:
    return method == "photohoi" or (method.startswith("photohoi") and not is_ablation(method))


def order_methods(methods: Iterable[str]) -> list[str]:
    """Baselines (alphabetical), then ablations (alphabetical), then PhotoHOI main method(s)."""
    ms = sorted(set(methods))

    def key(m: str) -> tuple[int, str]:
        return (2 if is_photohoi_main(m) else 1 if is_ablation(m) else 0, m)

    return sorted(ms, key=key)


def ablation_methods(methods: Iterable[str]) -> list[str]:
    """The ablation table's rows: the ablations then the PhotoHOI main method(s); [] without ablations."""
    ms = order_methods(methods)
    abl = [m for m in ms if is_ablation(m)]
    if not abl:
        return []
    return abl + [m for m in ms if is_photohoi_main(m)]


_MAIN_VERSION = re.compile(r"^photohoi(?:-v(\d+))?$")


def reference_method(methods: Iterable[str]) -> str | None:
    """The method the paired table compares every other one with: the newest PhotoHOI main method
    (``photohoi-vN`` of the largest N; ``photohoi`` counts as v1), None without one."""
    mains = [m for m in set(methods) if is_photohoi_main(m)]
    if not mains:
        return None

    def version(m: str) -> tuple[int, str]:
        match = _MAIN_VERSION.match(m)
        return (int(match.group(1) or 1) if match else 0, m)

    return max(mains, key=version)


def paper_methods(methods: Iterable[str]) -> list[str]:
    """The real-photo table's rows: every method but the ablations (all methods if only ablations)."""
    ms = order_methods(methods)
    main = [m for m in ms if not is_ablation(m)]
    return main or ms


# ----------------------------------------------------------------------------------------------
# bootstrap
# ----------------------------------------------------------------------------------------------
#: resampled trial indices drawn at once by the bootstraps (bounds their memory)
_RESAMPLE_BLOCK = 4_000_000


def _stable_seed(*parts: object) -> int:
    return zlib.crc32("\x1f".join(str(p) for p in parts).encode("utf-8"))


def _resampled_means(x: np.ndarray, resamples: int, seed: int | np.random.Generator) -> np.ndarray:
    """(resamples,) means of ``x`` (n,) resampled with replacement, drawn in blocks so that 2,000 x
    2,000 resamples stay small in memory (one block up to that size)."""
    n = len(x)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    means = np.empty(resamples)
    step = max(1, _RESAMPLE_BLOCK // n)
    for s in range(0, resamples, step):
        k = min(step, resamples - s)
        means[s:s + k] = x[rng.integers(0, n, size=(k, n))].mean(axis=1)
    return means


def bootstrap_ci(values: Sequence[float] | np.ndarray, *, resamples: int = BOOTSTRAP_RESAMPLES,
                 confidence: float = CONFIDENCE, seed: int | np.random.Generator = BOOTSTRAP_SEED) -> tuple[float, float, float]:
    """(mean, low, high): the mean of the finite ``values`` and its percentile-bootstrap interval.

    NaN values are dropped first; no value gives (nan, nan, nan); one value a zero-width interval.
    The interval always contains the mean (clamped in the degenerate floating-point case).
    """
    if resamples < 1:
        raise ValueError(f"bootstrap_ci: resamples must be >= 1, got {resamples}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"bootstrap_ci: confidence must be in (0, 1), got {confidence}")
    x = np.asarray(values, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    n = len(x)
    if n == 0:
        return (math.nan, math.nan, math.nan)
    mean = float(x.mean())
    if n == 1 or np.all(x == x[0]):
        return (mean, mean, mean)
    means = _resampled_means(x, resamples, seed)
    alpha = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(means, [alpha, 1.0 - alpha])
    return (mean, float(min(lo, mean)), float(max(hi, mean)))


def paired_difference_ci(old: np.ndarray, new: np.ndarray, *, seed: int | np.random.Generator,
                         resamples: int = BOOTSTRAP_RESAMPLES, confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """(mean, low, high) of new - old (N,) paired 0/1 verdicts, in percentage points, with a
    percentile bootstrap over the trials (the same resampled trials for both)."""
    d = (np.asarray(new, np.float64) - np.asarray(old, np.float64)) * 100.0
    n = len(d)
    if n == 0:
        return (math.nan,) * 3
    means = _resampled_means(d, resamples, seed)
    tail = (1.0 - confidence) / 2.0 * 100.0
    mean = float(d.mean())
    lo, hi = float(np.percentile(means, tail)), float(np.percentile(means, 100.0 - tail))
    return mean, min(lo, mean), max(hi, mean)


#: the verdicts the paired table compares
PAIRED_METRICS = RATE_METRICS


def paired_differences(df: pd.DataFrame, reference: str | None = None, *, resamples: int = BOOTSTRAP_RESAMPLES,
                       seed: int = BOOTSTRAP_SEED) -> pd.DataFrame:
    """Every method against ``reference`` (default :func:`reference_method`) on the trials both
    have: one row per (method, metric) of ``method, reference, metric, n, mean, ci_low, ci_high,
    gained, lost``: method minus reference in percentage points with a paired percentile
    bootstrap (one generator per (method, reference, metric), trials in ``trial_id`` order);
    gained: trials the method passes and the reference fails, lost the reverse. A method with no
    trial in common has no row; empty without a reference or another method.

    Raises:
        ValueError: ``reference`` is given and is not among the frame's methods.

    Paired, because methods judged on the same trials share each trial's difficulty: the
    difference's interval is far narrower than two overlapping per-method intervals suggest."""
    validate_results(df)
    columns = ["method", "reference", "metric", "n", "mean", "ci_low", "ci_high", "gained", "lost"]
    present = set(df["method"].unique())
    if reference is not None and reference not in present:
        raise ValueError(f"paired_differences: reference {reference!r} is not among the methods {sorted(present)}")
    reference = reference or reference_method(present)
    if reference is None:
        return pd.DataFrame([], columns=columns)

    def verdicts(method: str) -> pd.DataFrame:
        # one row per trial (a frame joined from several runs may repeat one: the first run's counts)
        sub = df[df["method"] == method].sort_values(["trial_id", "run_id"], kind="mergesort")
        return sub.drop_duplicates("trial_id").set_index("trial_id")

    base = verdicts(reference)
    rows = []
    for method in order_methods(present):
        if method == reference:
            continue
        mine = verdicts(method)
        common = sorted(set(mine.index) & set(base.index))
        if not common:  # nothing to pair: no row
            continue
        for metric in PAIRED_METRICS:
            old = metric_values(base.loc[common], metric) > 0
            new = metric_values(mine.loc[common], metric) > 0
            mean, lo, hi = paired_difference_ci(old, new, resamples=resamples,
                                                seed=np.random.default_rng(_stable_seed(seed, "paired", method, reference, metric)))
            rows.append({"method": method, "reference": reference, "metric": metric, "n": len(common), "mean": mean,
                         "ci_low": lo, "ci_high": hi, "gained": int((new & ~old).sum()), "lost": int((old & ~new).sum())})
    return pd.DataFrame(rows, columns=columns)


def metric_values(df: pd.DataFrame, metric: str) -> np.ndarray:
    """Per-trial values of ``metric`` as float64: rates as 0/100 over all trials (missing = 0,
    a failure), geometric metrics with NaN where the trial produced no value."""
    col = df[metric]
    if metric in RATE_METRICS:
        return np.where(col.fillna(False).astype(bool).to_numpy(), 100.0, 0.0)
    return pd.to_numeric(col, errors="coerce").to_numpy(dtype=np.float64)


# ----------------------------------------------------------------------------------------------
# the tables as data
# ----------------------------------------------------------------------------------------------
def summarize(df: pd.DataFrame, metrics: Sequence[str] = REPORT_METRICS, *, resamples: int = BOOTSTRAP_RESAMPLES,
              confidence: float = CONFIDENCE, seed: int = BOOTSTRAP_SEED) -> pd.DataFrame:
    """One row per (method, metric): ``method, metric, mean, ci_low, ci_high, n, n_trials, unit,
    higher_is_better``; methods in :func:`order_methods` order, metrics in the given order."""
    validate_results(df)
    rows = []
    for method in order_methods(df["method"].unique()):
        # trial order, not row order: a resumed or parallel run (rows in another order) gives the same intervals
        sub = df[df["method"] == method].sort_values("trial_id", kind="mergesort")
        for metric in metrics:
            info = metric_info(metric)
            v = metric_values(sub, metric)
            mean, lo, hi = bootstrap_ci(v, resamples=resamples, confidence=confidence,
                                        seed=np.random.default_rng(_stable_seed(seed, method, metric)))
            rows.append({"method": method, "metric": metric, "mean": mean, "ci_low": lo, "ci_high": hi,
                         "n": int(np.isfinite(v).sum()), "n_trials": len(sub), "unit": info.unit,
                         "higher_is_better": info.higher_is_better})
    return pd.DataFrame(rows, columns=["method", "metric", "mean", "ci_low", "ci_high", "n", "n_trials", "unit", "higher_is_better"])


def per_object_rates(df: pd.DataFrame) -> pd.DataFrame:
    """One row per (method, object_id): ``method, object_id, n_trials, tsr, scr`` (percent over
    all trials of that method and object), methods in order, objects alphabetical."""
    validate_results(df)
    rows = []
    for method in order_methods(df["method"].unique()):
        sub = df[df["method"] == method]
        for obj in sorted(sub["object_id"].astype(str).unique()):
            s = sub[sub["object_id"].astype(str) == obj]
            rows.append({"method": method, "object_id": obj, "n_trials": len(s),
                         "tsr": float(metric_values(s, "tsr").mean()), "scr": float(metric_values(s, "scr").mean())})
    return pd.DataFrame(rows, columns=["method", "object_id", "n_trials", "tsr", "scr"])


def failure_categories_present(df: pd.DataFrame) -> list[str]:
    """Categories in the frame: the known ones in FAILURE_CATEGORIES order, then unknown ones sorted."""
    cats = {str(c) for c in df["failure_category"] if not is_missing(c)}
    known = [c for c in FAILURE_CATEGORIES if c in cats]
    return known + sorted(cats - set(known))


def is_missing(v: object) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v)) or v is pd.NA


def failure_counts(df: pd.DataFrame) -> pd.DataFrame:
    """Trials per (method, outcome): index = methods in order, columns = ``success`` then the
    failure categories present (known categories in their canonical order), integer counts."""
    validate_results(df)
    cats = [SUCCESS_LABEL] + failure_categories_present(df)
    methods = order_methods(df["method"].unique())
    out = pd.DataFrame(0, index=pd.Index(methods, name="method"), columns=cats, dtype="int64")
    for method, cat in zip(df["method"], df["failure_category"]):
        out.loc[method, SUCCESS_LABEL if is_missing(cat) else str(cat)] += 1
    return out
