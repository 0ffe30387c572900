"""Report pages of a sensitivity study: Sobol indices as bars with intervals, parameters ranked."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.ticker import MaxNLocator

from pipeline.report.data.results import StudyData
from pipeline.report.data.sobol import indices_from_summary
from pipeline.report.figures.style import BLUE, SKY_BLUE, ReportFigure, new_figure
from pipeline.report.words.labels import (
    and_list,
    axis_label,
    format_number,
    lower_first,
    one_or_many,
    pretty_name,
)
from pipeline.report.words.tables import Table
from pipeline.study.sensitivity import SensitivityDesign, SobolIndices
from pipeline.study.types import StudySpec

Maker = Callable[[], ReportFigure]
FIRST_COLOUR, TOTAL_COLOUR = SKY_BLUE, BLUE


def _interval_text(result: SobolIndices) -> str:
    return f"{result.confidence:.0%} bootstrap intervals"


def indices_figure(result: SobolIndices, index: int) -> ReportFigure:
    """First-order and total indices of one output, parameters ranked by total index."""
    page, fig = new_figure()
    output = pretty_name(result.output)
    title = f"Sobol indices of {lower_first(output)}"
    fig.suptitle(title)
    ax = fig.subplots()
    order = [result.names.index(n) for n in result.ranking()]
    y = np.arange(len(order))[::-1]
    height = 0.38
    ax.barh(y + height / 2, result.total[order], height, xerr=result.total_conf[order],
            color=TOTAL_COLOUR, capsize=3, label="total index $S_T$")  # fmt: skip
    ax.barh(y - height / 2, result.first[order], height, xerr=result.first_conf[order],
            color=FIRST_COLOUR, capsize=3, label="first-order index $S_1$")  # fmt: skip
    ax.set_yticks(y, [pretty_name(result.names[i]) for i in order])
    ax.axvline(0, color="0.3", lw=0.8)
    ax.set_xlabel("Share of the output's variance")
    ax.legend(loc="lower right")
    caption = (
        f"First-order (alone) and total (with all interactions) Sobol indices of "
        f"{lower_first(output)}, parameters ranked by total index, with "
        f"{_interval_text(result)}; {result.n_used} of {result.n_total} base samples "
        "analysed. A total index near zero: the parameter does not matter over its range."
    )
    return ReportFigure(f"sobol-{index}", "sensitivity", title, caption, page)


def scatter_figure(
    design: SensitivityDesign, output: str, values: np.ndarray, index: int
) -> ReportFigure:
    """The output against each parameter over the base samples (rows A and B of the design)."""
    page, fig = new_figure()
    title = f"{pretty_name(output)} against each parameter"
    fig.suptitle(title)
    x = design.matrix()
    step = design.rows_per_sample
    rows = np.r_[np.arange(0, design.n_rows, step), np.arange(step - 1, design.n_rows, step)]
    n = len(design.names)
    cols = min(4, n)
    axes = np.atleast_1d(fig.subplots((n + cols - 1) // cols, cols, squeeze=False, sharey=True))
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.set_visible(False)
            continue
        ax.scatter(x[rows, k], values[rows], s=6, alpha=0.6, color=TOTAL_COLOUR)
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.set_xlabel(axis_label(design.names[k]), fontsize=9)
        if k % cols == 0:
            ax.set_ylabel(axis_label(output), fontsize=9)
    caption = (
        f"{pretty_name(output)} of the {len(rows)} base-sample runs (the design's A and B "
        "rows, independent Sobol' points) against each parameter. A flat cloud is a "
        "parameter of little effect; a trend is its first-order effect."
    )
    return ReportFigure(f"sobol-scatter-{index}", "sensitivity", title, caption, page)


def indices_table(result: SobolIndices, index: int) -> Table:
    """Rank, S1 ± and ST ± per parameter."""
    rows = []
    for rank, name in enumerate(result.ranking(), start=1):
        i = result.names.index(name)
        rows.append((
            str(rank), pretty_name(name),
            format_number(result.first[i], 3), format_number(result.first_conf[i], 2),
            format_number(result.total[i], 3), format_number(result.total_conf[i], 2),
        ))  # fmt: skip
    caption = (
        f"Parameters ranked by total index; ± are half-widths of the "
        f"{_interval_text(result)} ({result.n_used} of {result.n_total} base samples)."
    )
    return Table(
        f"sobol-table-{index}",
        f"Sobol indices of {lower_first(pretty_name(result.output))}",
        caption,
        ("rank", "parameter", "s1", "s1_conf", "st", "st_conf"),
        ("Rank", "Parameter", "S1", "± S1", "ST", "± ST"),
        tuple(rows),
    )


def ranking_text(results: list[SobolIndices]) -> str:
    """One sentence per output: the parameters by total index."""
    parts = []
    for r in results:
        ranked = ", ".join(
            f"{pretty_name(n)} ({format_number(r.total[r.names.index(n)], 2)})" for n in r.ranking()
        )
        parts.append(f"{pretty_name(r.output)}: {ranked}.")
    return " ".join(parts)


def sensitivity_pages(data: StudyData, spec: StudySpec) -> tuple[list[Any], list[Any]]:
    """Figure sections (as ``(id, title, intro, makers)``) and table parts of the report."""
    design = spec.sensitivity
    assert design is not None
    results = indices_from_summary(spec, data.summary)
    ok = data.summary[data.summary["status"] == "ok"]
    makers: list[Maker] = [partial(indices_figure, r, i) for i, r in enumerate(results)]
    scatter: list[Maker] = []
    for i, output in enumerate(design.outputs):
        if output in ok.columns:
            column = pd.to_numeric(ok[output], errors="coerce").astype(float)
            by_run = dict(zip(ok["run_id"].astype(str), column, strict=True))
            values = np.array([by_run.get(r, np.nan) for r in design.row_run_ids])
            scatter.append(partial(scatter_figure, design, output, values, i))
    intro = (
        f"Sobol' indices by Saltelli's design: {design.n} base samples × "
        f"({len(design.names)} parameters + 2) = {design.n_rows} design rows over the "
        f"ranges of the study, {design.confidence:.0%} intervals from {design.resamples} "
        f"bootstrap resamples. Ranking by total index: {ranking_text(results)}"
    )
    if "valid" in ok.columns:
        invalid = int((ok["valid"] != True).sum())  # noqa: E712 - a missing flag counts too
        if invalid:
            intro += (
                f" {invalid} of {len(ok)} finished runs are not valid (bit bounce or an "
                "analysis window not settled); their values enter the indices as they are."
            )
    figures = [
        ("sensitivity", "Global sensitivity", intro, tuple(makers)),
        ("sensitivity-scatter", "Outputs against each parameter", "", tuple(scatter)),
    ]
    tables = [
        ("sobol-indices", "Sobol indices", "",
         [indices_table(r, i) for i, r in enumerate(results)]),
    ]  # fmt: skip
    return figures, tables


#: Below this total index a parameter "does not matter" in the findings.
NEGLIGIBLE_TOTAL = 0.01


def sensitivity_findings(data: StudyData, spec: StudySpec) -> list[str]:
    """Per output: the ranking by total index and the parameters that do not matter."""
    results = indices_from_summary(spec, data.summary)
    found = []
    for r in results:
        order = r.ranking()
        top = ", ".join(
            f"{lower_first(pretty_name(n))} (S_T {format_number(r.total[r.names.index(n)], 2)} "
            f"± {format_number(r.total_conf[r.names.index(n)], 1)})"
            for n in order
            if r.total[r.names.index(n)] >= NEGLIGIBLE_TOTAL
        )
        idle = [lower_first(pretty_name(n)) for n in order
                if not r.total[r.names.index(n)] >= NEGLIGIBLE_TOTAL]  # fmt: skip
        text = f"{pretty_name(r.output)} is driven by {top or 'no parameter'}"
        if idle:
            matter = one_or_many(len(idle), "does not matter", "do not matter")
            text += f"; {and_list(idle)} {matter} (S_T < {NEGLIGIBLE_TOTAL:g})"
        found.append(text + f" [{r.n_used} of {r.n_total} base samples].")
    ok = data.summary[data.summary["status"] == "ok"]
    if "valid" in ok.columns:
        invalid = int((ok["valid"] != True).sum())  # noqa: E712
        text = f"{len(ok)} of {len(data.summary)} runs finished"
        if invalid:
            are = one_or_many(invalid, "is not valid", "are not valid")
            text += (
                f"; {invalid} {are}, and enter the indices as they are (the design needs every row)"
            )
        found.append(text + ".")
    return found
