"""The report's tables as a small format-neutral model, rendered to Markdown, HTML and LaTeX.

Metric columns carry their direction (``↑`` higher is better, ``↓`` lower is better, from the
metric registry) and every mean is followed by its 95% bootstrap interval in brackets:
``10.32 [9.80, 10.90]``. The best mean of a column is bold (ties: all of them). A horizontal rule
separates the PhotoHOI main method from the rows above it, as in the paper.
Rendering is deterministic: the same frame gives byte-identical text.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import pandas as pd

from photohoi_bench.report.aggregate import (
    PAIRED_METRICS,
    PAPER_COLUMNS,
    SUCCESS_LABEL,
    ablation_methods,
    is_photohoi_main,
    metric_info,
    paper_methods,
)

__all__ = [
    "Cell", "Column", "Table", "ablation_table", "definitions_table", "metrics_by_method", "failure_table", "format_value", "metrics_table",
    "paired_table", "paper_table", "per_object_table", "to_html", "to_latex", "to_markdown",
]

NA = "n/a"
DECIMALS = 2


@dataclass(frozen=True)
class Column:
    label: str
    unit: str = ""
    higher_is_better: bool | None = None
    align: str = "right"

    @property
    def arrow(self) -> str:
        return "" if self.higher_is_better is None else ("\u2191" if self.higher_is_better else "\u2193")


@dataclass(frozen=True)
class Cell:
    """A plain ``text`` cell, or a ``value`` with an optional ``ci`` (low, high)."""

    text: str = ""
    value: float | None = None
    ci: tuple[float, float] | None = None
    bold: bool = False


@dataclass(frozen=True)
class Table:
    name: str
    title: str
    columns: tuple[Column, ...]
    rows: tuple[tuple[Cell, ...], ...]
    rules_before: tuple[int, ...] = ()
    note: str = ""
    meta: dict = field(default_factory=dict)


def format_value(v: float | None, decimals: int = DECIMALS) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return NA
    return f"{v:.{decimals}f}"


def _cell_plain(c: Cell) -> tuple[str, str]:
    """(main text, interval text or '')."""
    if c.value is None and not c.text:
        return NA, ""
    if c.value is None:
        return c.text, ""
    main = format_value(c.value)
    if main == NA or c.ci is None:
        return main, ""
    return main, f"[{format_value(c.ci[0])}, {format_value(c.ci[1])}]"


# ----------------------------------------------------------------------------------------------
# builders
# ----------------------------------------------------------------------------------------------
def _best(values: Sequence[float], higher_is_better: bool) -> set[int]:
    fin = [(i, v) for i, v in enumerate(values) if v is not None and math.isfinite(v)]
    if len(fin) < 2:
        return set()
    target = max(v for _, v in fin) if higher_is_better else min(v for _, v in fin)
    return {i for i, v in fin if round(v, DECIMALS) == round(target, DECIMALS)}


def metrics_by_method(summary: pd.DataFrame, methods: Sequence[str], metrics: Sequence[str], *, name: str, title: str,
                      note: str = "") -> Table:
    """Rows = methods, columns = metrics (mean [CI]), best bold, rule before PhotoHOI main rows."""
    idx = {(r.method, r.metric): r for r in summary.itertuples(index=False)}
    infos = [metric_info(m) for m in metrics]
    columns = (Column("Method", align="left"), Column("Trials"),
               *(Column(i.label, i.unit, i.higher_is_better) for i in infos))
    best = {}
    for j, (m, i) in enumerate(zip(metrics, infos)):
        vals = [idx[(meth, m)].mean if (meth, m) in idx else math.nan for meth in methods]
        best[j] = _best(vals, i.higher_is_better)
    rows = []
    for r, meth in enumerate(methods):
        n_trials = next((int(idx[(meth, m)].n_trials) for m in metrics if (meth, m) in idx), 0)
        cells = [Cell(meth), Cell(str(n_trials))]
        for j, m in enumerate(metrics):
            s = idx.get((meth, m))
            if s is None:
                cells.append(Cell())
                continue
            cells.append(Cell(value=float(s.mean), ci=(float(s.ci_low), float(s.ci_high)), bold=r in best[j]))
        rows.append(tuple(cells))
    first_main = next((k for k, m in enumerate(methods) if is_photohoi_main(m)), None)
    rules = (first_main,) if first_main else ()
    return Table(name, title, columns, tuple(rows), rules, note)


def paper_table(summary: pd.DataFrame, methods: Sequence[str]) -> Table:
    """The paper's real-photo table: IV ↓, ID ↓, CR ↑, SP ↓, TSR ↑, SCR ↑ per method."""
    return metrics_by_method(
        summary, paper_methods(methods), PAPER_COLUMNS, name="real_photo",
        title="Real-photo protocol (paper Tab. real)",
        note="mean [95% bootstrap CI]; TSR/SCR over all trials, geometric metrics over trials that produced a sequence.")


def ablation_table(summary: pd.DataFrame, methods: Sequence[str]) -> Table | None:
    """PhotoHOI against its ``photohoi-no-*`` ablations (None when the run has no ablation)."""
    rows = ablation_methods(methods)
    if not rows:
        return None
    return metrics_by_method(summary, rows, PAPER_COLUMNS, name="ablation", title="Ablation study (paper Tab. ablation_study)",
                             note="each photohoi-no-* variant removes one component of PhotoHOI.")


def paired_table(paired: pd.DataFrame) -> Table | None:
    """Every method minus the reference on their common trials (``aggregate.paired_differences``):
    TSR and SCR differences in points [95% CI] and the trials gained / lost; None when empty."""
    if paired.empty:
        return None
    reference = str(paired["reference"].iloc[0])
    columns = [Column("Method", align="left"), Column("Trials")]
    for metric in PAIRED_METRICS:
        info = metric_info(metric)
        columns += [Column(f"{info.label} difference", "points", info.higher_is_better), Column(f"{info.label} gained / lost")]
    rows = []
    for method, sub in paired.groupby("method", sort=False):
        by = {r.metric: r for r in sub.itertuples(index=False)}
        cells = [Cell(str(method)), Cell(str(int(sub["n"].iloc[0])))]
        for metric in PAIRED_METRICS:
            r = by[metric]
            cells += [Cell(value=float(r.mean), ci=(float(r.ci_low), float(r.ci_high))), Cell(f"{r.gained} / {r.lost}")]
        rows.append(tuple(cells))
    return Table("paired", f"Paired differences against {reference} (the same trials)", tuple(columns), tuple(rows),
                 note=f"method minus {reference} in percentage points on the trials both have, 95% paired percentile "
                      "bootstrap; gained: trials the method passes and the reference fails, lost: the reverse.")


def metrics_table(summary: pd.DataFrame) -> Table:
    """Every (method, metric): mean, 95% CI, n (trials behind the figure), unit and direction."""
    columns = (Column("Method", align="left"), Column("Metric", align="left"), Column("Direction", align="center"),
               Column("Unit", align="left"), Column("Mean [95% CI]"), Column("n"))
    rows = []
    for s in summary.itertuples(index=False):
        i = metric_info(s.metric)
        rows.append((Cell(s.method), Cell(s.metric), Cell(("\u2191 higher is better" if i.higher_is_better else "\u2193 lower is better")),
                     Cell(i.unit), Cell(value=float(s.mean), ci=(float(s.ci_low), float(s.ci_high))),
                     Cell(f"{int(s.n)}/{int(s.n_trials)}")))
    return Table("metrics", "All metrics", columns, tuple(rows),
                 note="n = trials with a value / trials of the method.")


def definitions_table(metrics: Sequence[str]) -> Table:
    """What each metric is: label, id, unit, direction and the registry's description."""
    columns = (Column("Metric", align="left"), Column("Id", align="left"), Column("Unit", align="left"),
               Column("Direction", align="center"), Column("Definition", align="left"))
    rows = []
    for m in metrics:
        i = metric_info(m)
        rows.append((Cell(i.label), Cell(m), Cell(i.unit), Cell(f"{i.arrow} {'higher' if i.higher_is_better else 'lower'} is better"),
                     Cell(i.description)))
    return Table("definitions", "Metric definitions", columns, tuple(rows), note="from photohoi_bench.metrics.registry.METRICS")


def per_object_table(rates: pd.DataFrame, methods: Sequence[str]) -> Table:
    """Rows = objects, a TSR and an SCR column per method (percent)."""
    objects = sorted(rates["object_id"].unique())
    idx = {(r.method, r.object_id): r for r in rates.itertuples(index=False)}
    cols = [Column("Object", align="left")]
    for m in methods:
        cols += [Column(f"{m} TSR", "%", True), Column(f"{m} SCR", "%", True)]
    rows = []
    for o in objects:
        cells = [Cell(o)]
        for m in methods:
            r = idx.get((m, o))
            cells += [Cell(value=None if r is None else float(r.tsr)), Cell(value=None if r is None else float(r.scr))]
        rows.append(tuple(cells))
    return Table("per_object", "TSR / SCR per object", tuple(cols), tuple(rows),
                 note="percent of the object's trials.")


def failure_table(counts: pd.DataFrame) -> Table:
    """Rows = methods, columns = success and each failure category: ``count (percent)``."""
    cols = (Column("Method", align="left"), *(Column(c) for c in counts.columns), Column("Trials"))
    rows = []
    for meth, r in counts.iterrows():
        total = int(r.sum())
        cells = [Cell(str(meth))]
        for c in counts.columns:
            k = int(r[c])
            cells.append(Cell(f"{k} ({100.0 * k / total:.1f}%)" if total else "0"))
        cells.append(Cell(str(total)))
        rows.append(tuple(cells))
    return Table("failures", "Outcomes and failure categories", cols, tuple(rows),
                 note=f"'{SUCCESS_LABEL}' = TSR and SCR hold; otherwise the category of the first failed condition.")


# ----------------------------------------------------------------------------------------------
# renderers
# ----------------------------------------------------------------------------------------------
def _header_text(c: Column) -> str:
    s = c.label
    if c.unit and c.unit != "%":
        s += f" ({c.unit})"
    elif c.unit == "%":
        s += " (%)"
    if c.arrow:
        s += f" {c.arrow}"
    return s


def _md_escape(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def to_markdown(t: Table) -> str:
    head = "| " + " | ".join(_md_escape(_header_text(c)) for c in t.columns) + " |"
    sep = "| " + " | ".join({"left": ":---", "center": ":---:"}.get(c.align, "---:") for c in t.columns) + " |"
    lines = [f"### {t.title}", "", head, sep]
    for row in t.rows:
        cells = []
        for c in row:
            main, ci = _cell_plain(c)
            main = _md_escape(main)
            if c.bold and main != NA:
                main = f"**{main}**"
            cells.append(f"{main} {ci}" if ci else main)
        lines.append("| " + " | ".join(cells) + " |")
    if t.note:
        lines += ["", f"_{_md_escape(t.note)}_"]
    return "\n".join(lines) + "\n"


def to_html(t: Table) -> str:
    e = html.escape
    out = [f'<table class="report-table" id="{e(t.name)}">', f"<caption>{e(t.title)}</caption>", "<thead><tr>"]
    out += [f'<th style="text-align:{c.align}">{e(_header_text(c))}</th>' for c in t.columns]
    out += ["</tr></thead>", "<tbody>"]
    for k, row in enumerate(t.rows):
        cls = ' class="rule"' if k in t.rules_before else ""
        out.append(f"<tr{cls}>")
        for col, c in zip(t.columns, row):
            main, ci = _cell_plain(c)
            main = e(main)
            if c.bold and main != NA:
                main = f"<strong>{main}</strong>"
            if ci:
                main += f' <span class="ci">{e(ci)}</span>'
            out.append(f'<td style="text-align:{col.align}">{main}</td>')
        out.append("</tr>")
    out.append("</tbody></table>")
    if t.note:
        out.append(f'<p class="note">{e(t.note)}</p>')
    return "\n".join(out) + "\n"


_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                  "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\^{}"}


def _tex(s: str) -> str:
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in s)


def _tex_header(c: Column) -> str:
    s = _tex(c.label)
    if c.unit:
        unit = {"cm^3": "cm$^3$", "%": r"\%"}.get(c.unit, _tex(c.unit))
        s += f" ({unit})"
    if c.higher_is_better is not None:
        s += r" $\uparrow$" if c.higher_is_better else r" $\downarrow$"
    return s.replace("\u2191", r"$\uparrow$").replace("\u2193", r"$\downarrow$")


def to_latex(t: Table) -> str:
    """A booktabs ``table`` environment (needs ``\\usepackage{booktabs}``)."""
    spec = "".join({"left": "l", "center": "c"}.get(c.align, "r") for c in t.columns)
    lines = [r"\begin{table}[t]", r"\centering", r"{\footnotesize", rf"\begin{{tabular}}{{@{{}}{spec}@{{}}}}", r"\toprule",
             " & ".join(_tex_header(c) for c in t.columns) + r" \\", r"\midrule"]
    for k, row in enumerate(t.rows):
        if k in t.rules_before:
            lines.append(r"\midrule")
        cells = []
        for c in row:
            main, ci = _cell_plain(c)
            main = _tex(main).replace("\u2191", r"$\uparrow$").replace("\u2193", r"$\downarrow$")
            if c.bold and main != NA:
                main = rf"\textbf{{{main}}}"
            cells.append(main + (rf" {{\scriptsize {ci}}}" if ci else ""))
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", "}", rf"\caption{{{_tex(t.title)}{'. ' + _tex(t.note) if t.note else ''}}}",
              rf"\label{{tab:{t.name.replace('_', '-')}}}", r"\end{table}"]
    return "\n".join(lines) + "\n"
