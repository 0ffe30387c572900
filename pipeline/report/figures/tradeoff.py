"""Mean ROP against stick-slip severity: every finished run, and the Pareto front of the valid ones.

A run is on the front when no other believable run drills faster with less
severity; the front is what a driller trades along. Runs whose numbers are in
doubt (not valid, stalled) are drawn hollow and take no part in the front.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.metrics import REGIMES  # a name the metrics own (docs/architecture.md)
from pipeline.report.data.choices import ranking_frame, reference_distance
from pipeline.report.data.results import StudyData
from pipeline.report.figures.scales import mark_beyond, valid_limits
from pipeline.report.figures.style import (
    BEST_COLOUR,
    DOUBT_COLOUR,
    LINE_COLOUR,
    REGIME_COLOURS,
    UNKNOWN_REGIME_COLOUR,
    ReportFigure,
    new_figure,
)
from pipeline.report.words.labels import (
    axis_label,
    counted,
    format_number,
    lower_first,
    one_or_many,
    point_label,
    pretty_name,
)
from pipeline.study.objective import Constraint, Objective, feasible, pareto_front, rank

X, Y = "stick_slip_severity", "rop_mean_m_h"


def has_tradeoff(data: StudyData) -> bool:
    """Whether the summary has both metrics for at least three finished runs."""
    ok = data.ok
    if X not in ok.columns or Y not in ok.columns:
        return False
    both = np.isfinite(ok[X].to_numpy(dtype=float)) & np.isfinite(ok[Y].to_numpy(dtype=float))
    return int(both.sum()) >= 3


def tradeoff_figure(data: StudyData, index: int = 0) -> ReportFigure:
    """The ROP–severity scatter with its Pareto front, the reference and the best run."""
    frame, note = ranking_frame(data)
    ok = frame[frame["status"] == "ok"]
    believable = ok[feasible(ok, _pool_objective())] if len(ok) else ok
    doubtful = ok.drop(believable.index)
    front = pareto_front(frame)
    page, fig = new_figure()
    title = "Mean ROP against stick-slip severity"
    fig.suptitle(title)
    ax = fig.subplots()
    for regime in [*REGIMES, None]:
        group = believable[
            believable["regime"].map(lambda r, g=regime: r == g if g else r not in REGIMES)
        ]
        if group.empty:
            continue
        ax.scatter(group[X], group[Y], s=40, color=REGIME_COLOURS.get(str(regime),
                   UNKNOWN_REGIME_COLOUR), edgecolors="black", linewidths=0.5,
                   label=str(regime or "no regime"), zorder=3)  # fmt: skip
    if len(doubtful):
        ax.scatter(doubtful[X], doubtful[Y], s=40, facecolors="none", edgecolors=DOUBT_COLOUR,
                   linewidths=1.0, label="not valid or stalled", zorder=2)  # fmt: skip
    if len(front) >= 1:
        ax.plot(front[X], front[Y], color=LINE_COLOUR, lw=1.6, drawstyle="steps-post",
                marker="o", markerfacecolor="none", markersize=11, label="Pareto front",
                zorder=4)  # fmt: skip
    words = []
    if len(ok):
        nearest = ok.iloc[int(np.argmin(reference_distance(data, ok)))]
        ax.plot(nearest[X], nearest[Y], marker="*", markersize=20, markerfacecolor="white",
                markeredgecolor="black", linestyle="none", label="nearest the reference",
                zorder=6)  # fmt: skip
        words.append(
            f"The star is run {nearest['run_id']}, nearest the reference point "
            f"(severity {format_number(float(nearest[X]), 3)}, "
            f"{format_number(float(nearest[Y]), 4)} m/h)."
        )
    ranked = rank(frame, data.objective)
    if len(ranked):
        best = ranked.iloc[0]
        ax.plot(best[X], best[Y], marker="D", markersize=10, markerfacecolor="none",
                markeredgecolor=BEST_COLOUR, markeredgewidth=2, linestyle="none",
                label="best under the objective", zorder=7)  # fmt: skip
        axes_names = list(data.axes)
        where = point_label(axes_names, tuple(best[a] for a in axes_names))
        words.append(
            f"The diamond is the best run under the objective, {best['run_id']} ({where})."
        )
    # Both axes fit the believable runs: a few bit-bouncing runs at 22 m/h must not
    # flatten the valid ones (17.3–17.5 m/h) onto one line; runs beyond sit at the edge.
    edge_style = {"markersize": 8, "markerfacecolor": "white", "markeredgecolor": DOUBT_COLOUR}
    fitted = {}
    for which, name in (("x", X), ("y", Y)):
        limits = valid_limits(ok[name].to_numpy(dtype=float), believable[name].to_numpy(float))
        if limits is not None:
            (ax.set_xlim if which == "x" else ax.set_ylim)(*limits)
            fitted[which, name] = limits
    for (which, name), limits in fitted.items():  # both axes set: corners land inside
        n = mark_beyond(ax, which, ok[X], ok[Y], limits, **edge_style)
        if n:
            edge = "right or left edge" if which == "x" else "top or bottom edge"
            words.append(
                f"The {lower_first(pretty_name(name))} axis fits the valid runs: "
                f"{counted(n, 'run')} beyond it {one_or_many(n, 'is', 'are')} marked by a "
                f"triangle at its {edge}."
            )
    ax.set_xlabel(axis_label(X))
    ax.set_ylabel(axis_label(Y))
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper")
    front_words = _front_words(front)
    caption = (
        f"{len(ok)} finished runs; {len(believable)} valid and not stalled (filled, by regime), "
        f"{len(doubtful)} in doubt (hollow). {front_words} "
        + " ".join(words)
        + (f" {note}" if note else "")
    )
    return ReportFigure(f"tradeoff-{index}", "tradeoff", title, caption, page)


def _pool_objective() -> Objective:
    """Finished, valid, not stalled, both metrics defined: the runs the front is drawn from."""
    return Objective(metric=Y, subject_to=(Constraint(X),))


def _front_words(front: pd.DataFrame) -> str:
    if front.empty:
        return "No run is believable, so there is no Pareto front."
    lo, hi = front.iloc[0], front.iloc[-1]
    return (
        f"The Pareto front (no believable run drills faster with less severity) has "
        f"{counted(len(front), 'run')}, from severity {format_number(float(lo[X]), 3)} at "
        f"{format_number(float(lo[Y]), 4)} m/h to {format_number(float(hi[X]), 3)} at "
        f"{format_number(float(hi[Y]), 4)} m/h."
    )
