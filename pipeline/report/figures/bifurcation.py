"""Bifurcation diagrams of sequential sweeps: bit-speed extremes along both branches.

A sweep (``sweep:`` in the study) steps one parameter up and back down, each
run from the previous run's end. Where the branches differ the system is
bistable: going up it stays on steady rotation until that loses stability;
coming down it stays on the stick-slip cycle until the cycle folds. The band is
read off the regimes, resolved to the sweep's step: the *jump* is the first
value going up at which the run oscillates (regime not ``smooth``), the *fold*
the lowest value coming down at which it still does. Below the fold no
disturbance leads to stick-slip: it is the safe value.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pipeline.report.data.choices import doubt_sentence, doubt_words, valid_mask
from pipeline.report.data.results import StudyData
from pipeline.report.figures.style import (
    DOUBT_COLOUR,
    SERIES_COLOURS,
    SHADE_COLOUR,
    ReportFigure,
    new_figure,
)
from pipeline.report.words.labels import (
    axis_label,
    format_number,
    point_label,
    pretty_name,
    unit_of,
)
from pipeline.report.words.tables import Table

SWEEP_COLUMNS = ("sweep_chain", "sweep_step", "sweep_branch")


@dataclass(frozen=True)
class Band:
    """The hysteresis band of one chain (values of the swept axis; NaN when absent)."""

    jump: float  #: first value going up that oscillates
    fold: float  #: lowest value coming down that still oscillates
    #: why the run that sets the jump (the fold) is in doubt (:func:`.doubt_words`), "" if
    #: it is believed: a step still changing when its window ended may put the edge a step off
    jump_doubt: str = ""
    fold_doubt: str = ""

    @property
    def bistable(self) -> bool:
        return bool(np.isfinite(self.jump) and np.isfinite(self.fold) and self.fold < self.jump)

    @property
    def width(self) -> float:
        """``jump − fold`` of a bistable band, else 0."""
        return self.jump - self.fold if self.bistable else 0.0


def is_sweep(data: StudyData) -> bool:
    """Whether the study's rows come from a sequential sweep."""
    return all(c in data.summary.columns for c in SWEEP_COLUMNS) and not data.ok.empty


def _oscillates(rows: pd.DataFrame) -> pd.Series:
    return rows["regime"].astype(str) != "smooth"


def hysteresis_band(rows: pd.DataFrame, axis: str) -> Band:
    """The band of one chain's finished rows (see the module notes)."""
    up = rows[rows["sweep_branch"] == "up"].sort_values("sweep_step")
    down = rows[rows["sweep_branch"] == "down"].sort_values("sweep_step")
    # a step's flags, whatever its status column: the rows given are finished ones
    believed = set(rows.index[valid_mask(rows.assign(status="ok")).to_numpy()])

    def doubt(row: pd.Series) -> str:  # why a step's numbers are in doubt, "" if believed
        return "" if row.name in believed else doubt_words(row)

    up_osc = up[_oscillates(up).to_numpy()]
    jump = float(up_osc[axis].iloc[0]) if len(up_osc) else float("nan")
    jump_doubt = doubt(up_osc.iloc[0]) if len(up_osc) else ""
    fold, fold_doubt = float("nan"), ""
    branch = pd.concat([up.tail(1), down])  # the top value belongs to both branches
    if len(branch):
        values = branch[axis].to_numpy(dtype=float)
        osc = _oscillates(branch).to_numpy()
        run = 0
        while run < len(osc) and osc[run]:
            run += 1
        if run:
            fold, fold_doubt = float(values[run - 1]), doubt(branch.iloc[run - 1])
    return Band(jump, fold, jump_doubt, fold_doubt)


def swept_axis(data: StudyData) -> str:
    """The swept parameter: the varied axis that changes along a chain."""
    ok = data.ok
    first = ok[ok["sweep_chain"] == ok["sweep_chain"].iloc[0]]
    for name in data.axes:
        if name in first.columns and first[name].nunique() > 1:
            return name
    return next(iter(data.axes))


def chains(data: StudyData) -> list[tuple[dict[str, Any], pd.DataFrame]]:
    """``(the chain's other axis values, its finished rows)`` for every chain."""
    axis = swept_axis(data)
    others = [a for a in data.axes if a != axis]
    found = []
    for _, rows in data.ok.groupby("sweep_chain", sort=True):
        fixed = {o: rows[o].iloc[0] for o in others if o in rows.columns}
        found.append((fixed, rows))
    return found


def bifurcation_figure(data: StudyData, index: int) -> ReportFigure:
    """Bit-speed extremes against the swept axis, both branches; one panel per chain."""
    axis = swept_axis(data)
    found = chains(data)
    page, fig = new_figure()
    title = f"Bifurcation diagram over {pretty_name(axis)}"
    fig.suptitle(title)
    ncols = min(3, len(found))
    nrows = -(-len(found) // ncols)
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True).flat
    for ax, (fixed, rows) in zip(axes, found, strict=False):
        for branch, style, colour in (("up", "-", SERIES_COLOURS[0]),
                                      ("down", "--", SERIES_COLOURS[1])):  # fmt: skip
            part = rows[rows["sweep_branch"] == branch].sort_values("sweep_step")
            for metric, fill in (("bit_rpm_max", colour), ("bit_rpm_min", "white")):
                named = f"{branch}, {'max' if metric == 'bit_rpm_max' else 'min'}"
                ax.plot(
                    part[axis], part[metric], linestyle=style, marker="o", markersize=3,
                    color=colour, markerfacecolor=fill, label=named,
                )  # fmt: skip
        doubtful = rows[~valid_mask(rows)]
        for metric in ("bit_rpm_max", "bit_rpm_min"):
            ax.plot(doubtful[axis], doubtful[metric], linestyle="none", marker="x", markersize=5,
                    color=DOUBT_COLOUR, label="numbers in doubt" if metric == "bit_rpm_max"
                    else "_")  # fmt: skip
        band = hysteresis_band(rows, axis)
        if band.bistable:
            ax.axvspan(band.fold, band.jump, color=SHADE_COLOUR, zorder=0)
        ax.set_title(point_label(list(fixed), list(fixed.values())) if fixed else "sweep",
                     fontsize="medium")  # fmt: skip
        ax.grid(True, alpha=0.3)
    for ax in list(axes)[len(found) :]:
        ax.set_visible(False)
    for ax in fig.axes:
        spec = ax.get_subplotspec()
        if spec is not None and spec.is_last_row():
            ax.set_xlabel(axis_label(axis))
        if spec is not None and spec.is_first_col():
            ax.set_ylabel("Bit speed [RPM]")
    entries: dict[str, Any] = {}  # every panel's, once: a panel may have no step in doubt
    for ax in fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    fig.legend(list(entries.values()), list(entries), loc="outside lower center", ncols=5)
    caption = (
        f"Largest and smallest bit speed of each run against {pretty_name(axis)}, one panel "
        "per chain; solid lines going up, dashed coming down (filled markers: maximum, open: "
        "minimum), each run started from the previous one's end. Grey: the bistable band "
        "(from the fold of the stick-slip cycle, coming down, to the jump, going up)."
    )
    doubts = doubt_sentence(data.ok, "grey crosses")
    if doubts:
        caption += f" {doubts} The hysteresis table marks the band edges such steps set."
    return ReportFigure(f"bifurcation-{index}", "bifurcation", title, caption, page)


def band_table(data: StudyData) -> Table:
    """One row per chain: its other axis values, the jump, the fold and the safe value."""
    axis = swept_axis(data)
    rows_out = []
    for fixed, rows in chains(data):
        band = hysteresis_band(rows, axis)
        where = point_label(list(fixed), list(fixed.values())) if fixed else "–"
        state = (
            "bistable"
            if band.bistable
            else (
                "no oscillation" if np.isnan(band.jump) and np.isnan(band.fold) else "no hysteresis"
            )
        )
        jump, fold = _edge(band.jump, band.jump_doubt), _edge(band.fold, band.fold_doubt)
        safe = fold if np.isfinite(band.fold) else "–"
        rows_out.append((where, jump, fold, state, safe))
    name = pretty_name(axis)
    return Table(
        "band-table",
        "Hysteresis bands",
        f"For each chain: the first {name} going up whose run oscillates (the jump), the lowest "
        f"coming down whose run still oscillates (the fold); below the fold, resolved to the "
        "sweep's step, no disturbance leads to stick-slip. An edge set by a run whose numbers "
        "are in doubt says why (not settled: the step was still changing when its window "
        "ended, so the edge may lie a step off).",
        ("chain", "jump", "fold", "state", "safe"),
        (
            "Chain",
            f"Jump up [{unit_of(axis)}]",
            f"Fold down [{unit_of(axis)}]",
            "Band",
            f"Oscillation-free below [{unit_of(axis)}]",
        ),
        tuple(rows_out),
    )


def _edge(value: float, doubt: str) -> str:
    """A band edge for the table: ``105``, or ``105 (not settled)`` when its run is in doubt."""
    text = format_number(value)
    return f"{text} ({doubt})" if doubt and np.isfinite(value) else text
