"""Report figures (matplotlib, Agg backend, PNG): per-object TSR/SCR bars, metric distributions
(violins with the mean and its 95% CI marked), and the failure breakdown (stacked bars).

Each function takes the aggregated data (or the results frame), writes one PNG and returns its
path. Figures are closed after saving; nothing is shown. PNG metadata carries no timestamp, so the
same data gives the same bytes.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from photohoi_bench.report.aggregate import GEOMETRIC_METRICS, SUCCESS_LABEL, metric_info, metric_values, order_methods

logger = logging.getLogger(__name__)

__all__ = ["failure_breakdown_plot", "metric_distribution_plot", "per_object_rates_plot", "write_plots"]

DPI = 110
_PNG_META = {"Software": None}  # no matplotlib version/timestamp in the file


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _method_colors(methods: Sequence[str]) -> dict[str, tuple]:
    plt = _plt()
    cmap = plt.get_cmap("tab10")
    return {m: cmap(i % 10) for i, m in enumerate(methods)}


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight", metadata=_PNG_META)
    _plt().close(fig)
    logger.info("wrote plot %s", path)
    return path


def per_object_rates_plot(rates: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Grouped bars: for each object, one bar per method; TSR on top, SCR below."""
    plt = _plt()
    methods = order_methods(rates["method"].unique())
    objects = sorted(rates["object_id"].unique())
    colors = _method_colors(methods)
    width = 0.8 / max(1, len(methods))
    x = np.arange(len(objects))
    fig, axes = plt.subplots(2, 1, figsize=(min(24.0, max(8.0, 0.4 * len(objects) * max(1, len(methods)) ** 0.5 + 2)), 7.5), sharex=True)
    idx = {(r.method, r.object_id): r for r in rates.itertuples(index=False)}
    for ax, key, label in zip(axes, ("tsr", "scr"), ("TSR (%) \u2191", "SCR (%) \u2191")):
        for k, m in enumerate(methods):
            vals = [getattr(idx[(m, o)], key) if (m, o) in idx else np.nan for o in objects]
            ax.bar(x - 0.4 + width * (k + 0.5), vals, width, label=m, color=colors[m])
        ax.set_ylabel(label)
        ax.set_ylim(0, 100)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(ncol=min(5, len(methods)), fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.02), frameon=False)
    fig.suptitle("Task success (TSR) and scene constraints (SCR) per object")
    fig.tight_layout()
    axes[1].set_xticks(x, objects, rotation=45, ha="right")
    return _save(fig, Path(path))


def metric_distribution_plot(df: pd.DataFrame, path: str | os.PathLike, metrics: Sequence[str] = GEOMETRIC_METRICS,
                             summary: pd.DataFrame | None = None) -> Path:
    """One panel per metric: a violin per method (a dot strip when there are too few distinct
    values for a density), the mean [95% CI] as a black bar when ``summary`` is given."""
    plt = _plt()
    methods = order_methods(df["method"].unique())
    colors = _method_colors(methods)
    ncol = 3
    nrow = int(np.ceil(len(metrics) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False)
    sidx = {} if summary is None else {(r.method, r.metric): r for r in summary.itertuples(index=False)}
    for ax, metric in zip(axes.ravel(), metrics):
        info = metric_info(metric)
        for k, m in enumerate(methods):
            v = metric_values(df[df["method"] == m], metric)
            v = v[np.isfinite(v)]
            if len(v) >= 3 and np.ptp(v) > 0:
                parts = ax.violinplot([v], positions=[k], widths=0.8, showextrema=False)
                for body in parts["bodies"]:
                    body.set_facecolor(colors[m])
                    body.set_alpha(0.55)
            elif len(v):
                ax.scatter(np.full(len(v), k), v, s=10, color=colors[m])
            s = sidx.get((m, metric))
            if s is not None and np.isfinite(s.mean):
                ax.errorbar([k], [s.mean], yerr=[[s.mean - s.ci_low], [s.ci_high - s.mean]], fmt="o", color="black",
                            ms=3, capsize=3, lw=1)
        ax.set_xticks(range(len(methods)), methods, rotation=30, ha="right", fontsize=8)
        ax.set_title(f"{info.label} ({info.unit}) {info.arrow}", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    for ax in axes.ravel()[len(metrics):]:
        ax.set_visible(False)
    fig.suptitle("Metric distributions per method (trials that produced a sequence)")
    fig.tight_layout()
    return _save(fig, Path(path))


#: tab20 slots for failure categories (the greens, 4 and 5, are kept for "success")
_FAILURE_SLOTS = tuple(i for i in range(20) if i not in (4, 5))


def failure_breakdown_plot(counts: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Horizontal stacked bars: the share of each outcome (success, then failure categories) per method."""
    plt = _plt()
    methods = list(counts.index)
    totals = counts.sum(axis=1).replace(0, 1)
    share = counts.div(totals, axis=0) * 100.0
    cmap = plt.get_cmap("tab20")
    fig, ax = plt.subplots(figsize=(9.0, 0.5 * len(methods) + 2.2))
    left = np.zeros(len(methods))
    y = np.arange(len(methods))
    for j, cat in enumerate(counts.columns):
        color = (0.30, 0.69, 0.31, 1.0) if cat == SUCCESS_LABEL else cmap(_FAILURE_SLOTS[(j - 1) % len(_FAILURE_SLOTS)])
        vals = share[cat].to_numpy(dtype=float)
        ax.barh(y, vals, left=left, color=color, label=cat, edgecolor="white", linewidth=0.5)
        left += vals
    ax.set_yticks(y, methods)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("share of trials (%)")
    ax.set_title("Outcomes per method (failure category of the first failed condition)")
    ax.legend(ncol=min(5, len(counts.columns)), fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.18))
    return _save(fig, Path(path))


def write_plots(df: pd.DataFrame, out_dir: str | os.PathLike, *, summary: pd.DataFrame, rates: pd.DataFrame,
                counts: pd.DataFrame) -> list[Path]:
    """The three report figures under ``out_dir``; returns their paths."""
    out = Path(out_dir)
    return [
        per_object_rates_plot(rates, out / "per_object_rates.png"),
        metric_distribution_plot(df, out / "metric_distributions.png", summary=summary),
        failure_breakdown_plot(counts, out / "failure_breakdown.png"),
    ]
