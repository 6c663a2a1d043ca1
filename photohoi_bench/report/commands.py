"""Command functions behind ``photohoi-bench report`` and ``photohoi-bench results``.

The CLI loads the run from the protocol store (a results DataFrame with
:data:`~photohoi_bench.report.aggregate.RESULT_COLUMNS` and the run-metadata dict) and calls these;
they print nothing (the CLI owns the terminal).
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from photohoi_bench.report import aggregate as agg
from photohoi_bench.report import tables as tab
from photohoi_bench.report.build import results_json as _results_json
from photohoi_bench.report.build import write_report

__all__ = ["report_command", "results_json", "results_markdown"]


def report_command(df: pd.DataFrame, meta: dict, out_dir: str | os.PathLike) -> dict[str, Path | list[Path]]:
    """``photohoi-bench report RUN [--out DIR]``: write the report; returns the written paths
    ``{"markdown", "html", "latex", "json", "parquet", "plots"}``."""
    return write_report(df, meta, out_dir)


def results_json(df: pd.DataFrame, meta: dict) -> dict:
    """``photohoi-bench results RUN --json``: the aggregate figures (see
    :func:`photohoi_bench.report.build.results_json` for the stable keys)."""
    return _results_json(df, meta)


def results_markdown(df: pd.DataFrame, meta: dict) -> str:
    """``photohoi-bench results RUN`` without ``--json``: the real-photo table (and the ablation
    table when the run has ablations) as Markdown text for the terminal."""
    summary = agg.summarize(df)
    methods = agg.order_methods(df["method"].unique())
    parts = [tab.to_markdown(tab.paper_table(summary, methods))]
    abl = tab.ablation_table(summary, methods)
    if abl is not None:
        parts.append(tab.to_markdown(abl))
    return "\n".join(parts)
