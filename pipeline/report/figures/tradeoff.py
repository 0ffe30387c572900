"""Mean ROP against a vibration measure (stick-slip severity, ROP spread): every finished run,
and the Pareto front of the valid ones.

A run is on the front when no other believable run drills faster with less of the
vibration; the front is what a driller trades along. Runs whose numbers are in doubt
(not valid, stalled) are drawn hollow and take no part in the front. The torsional
measure (severity) and the axial one (ROP spread, what axial excitation smooths and the
default objective's tie-break) each get a figure: a run on one front can lie off the
other.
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
#: The vibration measures a trade-off figure is drawn against, torsional first.
VIBRATIONS = ("stick_slip_severity", "rop_std_m_h")


def has_tradeoff(data: StudyData, vibration: str = X) -> bool:
    """Whether the summary has both metrics for at least three finished runs."""
    ok = data.ok
    if vibration not in ok.columns or Y not in ok.columns:
        return False
    values = ok[vibration].to_numpy(dtype=float)
    both = np.isfinite(values) & np.isfinite(ok[Y].to_numpy(dtype=float))
    return int(both.sum()) >= 3


def tradeoff_figure(data: StudyData, index: int = 0, vibration: str = X) -> ReportFigure:
    """The ROP–vibration scatter with its Pareto front, the reference and the recommended
    run (the best under the study's objective)."""
    x_name = vibration
    frame, note = ranking_frame(data)
    ok = frame[frame["status"] == "ok"]
    believable = ok[feasible(ok, _pool_objective(x_name))] if len(ok) else ok
    doubtful = ok.drop(believable.index)
    front = pareto_front(frame, minimize=x_name)
    page, fig = new_figure()
    title = f"Mean ROP against {lower_first(pretty_name(x_name))}"
    fig.suptitle(title)
    ax = fig.subplots()
    for regime in [*REGIMES, None]:
        group = believable[
            believable["regime"].map(lambda r, g=regime: r == g if g else r not in REGIMES)
        ]
        if group.empty:
            continue
        ax.scatter(group[x_name], group[Y], s=40, color=REGIME_COLOURS.get(str(regime),
                   UNKNOWN_REGIME_COLOUR), edgecolors="black", linewidths=0.5,
                   label=str(regime or "no regime"), zorder=3)  # fmt: skip
    if len(doubtful):
        ax.scatter(doubtful[x_name], doubtful[Y], s=40, facecolors="none", edgecolors=DOUBT_COLOUR,
                   linewidths=1.0, label="not valid or stalled", zorder=2)  # fmt: skip
    if len(front) >= 1:
        ax.plot(front[x_name], front[Y], color=LINE_COLOUR, lw=1.6, drawstyle="steps-post",
                marker="o", markerfacecolor="none", markersize=11, label="Pareto front",
                zorder=4)  # fmt: skip
    words = []
    if len(ok):
        nearest = ok.iloc[int(np.argmin(reference_distance(data, ok)))]
        ax.plot(nearest[x_name], nearest[Y], marker="*", markersize=20, markerfacecolor="white",
                markeredgecolor="black", linestyle="none", label="nearest the reference",
                zorder=6)  # fmt: skip
        words.append(
            f"The star is run {nearest['run_id']}, nearest the reference point "
            f"({lower_first(pretty_name(x_name))} {format_number(float(nearest[x_name]), 3)}, "
            f"{format_number(float(nearest[Y]), 4)} m/h)."
        )
    ranked = rank(frame, data.objective)
    if len(ranked):
        best = ranked.iloc[0]
        ax.plot(best[x_name], best[Y], marker="D", markersize=10, markerfacecolor="none",
                markeredgecolor=BEST_COLOUR, markeredgewidth=2, linestyle="none",
                label="recommended (best under the objective)", zorder=7)  # fmt: skip
        axes_names = list(data.axes)
        where = point_label(axes_names, tuple(best[a] for a in axes_names))
        on_front = bool(len(front)) and best["run_id"] in set(front["run_id"])
        place = (
            "it lies on this front"
            if on_front
            else f"off this front: the objective's limits and tie-break choose it, not "
            f"{lower_first(pretty_name(x_name))} alone"
        )
        words.append(
            f"The diamond is the recommended run, the best under the objective, "
            f"{best['run_id']} ({where}); {place}."
        )
    # Both axes fit the believable runs: a few bit-bouncing runs at 22 m/h must not
    # flatten the valid ones (17.3–17.5 m/h) onto one line; runs beyond sit at the edge.
    edge_style = {"markersize": 8, "markerfacecolor": "white", "markeredgecolor": DOUBT_COLOUR}
    fitted = {}
    for which, name in (("x", x_name), ("y", Y)):
        limits = valid_limits(ok[name].to_numpy(dtype=float), believable[name].to_numpy(float))
        if limits is not None:
            (ax.set_xlim if which == "x" else ax.set_ylim)(*limits)
            fitted[which, name] = limits
    for (which, name), limits in fitted.items():  # both axes set: corners land inside
        n = mark_beyond(ax, which, ok[x_name], ok[Y], limits, **edge_style)
        if n:
            edge = "right or left edge" if which == "x" else "top or bottom edge"
            words.append(
                f"The {lower_first(pretty_name(name))} axis fits the valid runs: "
                f"{counted(n, 'run')} beyond it {one_or_many(n, 'is', 'are')} marked by a "
                f"triangle at its {edge}."
            )
    ax.set_xlabel(axis_label(x_name))
    ax.set_ylabel(axis_label(Y))
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    # Below the panel: at its upper right the legend hid the runs marked at the corner.
    fig.legend(handles, labels, loc="outside lower center", ncols=3)
    front_words = _front_words(front, x_name)
    caption = (
        f"{len(ok)} finished runs; {len(believable)} valid and not stalled (filled, by regime), "
        f"{len(doubtful)} in doubt (hollow). {front_words} "
        + " ".join(words)
        + (f" {note}" if note else "")
    )
    return ReportFigure(f"tradeoff-{index}", "tradeoff", title, caption, page)


def _pool_objective(vibration: str) -> Objective:
    """Finished, valid, not stalled, both metrics defined: the runs the front is drawn from."""
    return Objective(metric=Y, subject_to=(Constraint(vibration),))


def _front_words(front: pd.DataFrame, vibration: str) -> str:
    if front.empty:
        return "No run is believable, so there is no Pareto front."
    lo, hi = front.iloc[0], front.iloc[-1]
    name = lower_first(pretty_name(vibration))
    return (
        f"The Pareto front (no believable run drills faster with less {name}) has "
        f"{counted(len(front), 'run')}, from {name} {format_number(float(lo[vibration]), 3)} "
        f"at {format_number(float(lo[Y]), 4)} m/h to "
        f"{format_number(float(hi[vibration]), 3)} at {format_number(float(hi[Y]), 4)} m/h."
    )
