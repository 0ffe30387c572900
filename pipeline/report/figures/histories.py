"""Time histories of one run: speeds, torques, WOB and ROP on one time axis.

One drawing, :func:`draw_history`, serves the report's history pages and the
stand-alone figure of ``pipeline simulate --plot``. Both shade the start-up the
metrics leave out (before ``metrics.window_start_s``), so the analysis window is
the white part, and draw the target speed. A run that holds many periods of its
oscillation (a 3 000-s run of a 22-s limit cycle is a solid band at a page's width)
gets a close-up of its last few periods beside the whole run, on the same scales.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure, SubFigure

from pipeline.report.data.choices import BEST_ROLE, Representative
from pipeline.report.data.results import StudyData, reference_point
from pipeline.report.figures.style import (
    RC_PARAMS,
    REFERENCE_COLOUR,
    SHADE_COLOUR,
    ReportFigure,
    new_figure,
    series_style,
    standalone_figure,
)
from pipeline.report.words.labels import (
    axis_label,
    lower_first,
    point_label,
    pretty_name,
    short_value,
    upper_first,
)
from pipeline.report.words.objective import objective_words

#: (panel's axis label, ((history column, legend name), ...)) top to bottom.
HISTORY_PANELS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    ("Speed [RPM]", (("top_rpm", "top drive"), ("bit_rpm", "bit"))),
    ("Torque [kN·m]", (("torque_top_knm", "drive torque"), ("tob_knm", "torque on bit"))),
    (axis_label("wob_kn"), (("wob_kn", "weight on bit"),)),
    (axis_label("rop_m_h"), (("rop_m_h", "rate of penetration"),)),
)
#: A history longer than this many oscillation periods gets a close-up of its last
#: :data:`CLOSE_UP_PERIODS` periods beside the whole run.
CLOSE_UP_AFTER_PERIODS = 10
CLOSE_UP_PERIODS = 3
#: ... and only when at least this many stored samples fall in the close-up's span.
CLOSE_UP_MIN_SAMPLES = 30
#: Metrics quoted in a history's caption.
CAPTION_METRICS = ("rop_mean_m_h", "stick_slip_severity", "regime", "oscillation_period_s")


def shade_start_up(ax: Axes, window_start_s: float | None, *, label: bool = False) -> None:
    """Grey out ``[0, window_start_s)``: the start-up the metrics leave out."""
    if window_start_s:
        ax.axvspan(
            0.0, window_start_s, color=SHADE_COLOUR, zorder=0,
            label="start-up, not in the metrics" if label else None,
        )  # fmt: skip


def close_up_span(t_s: np.ndarray, period_s: float | None) -> tuple[float, float] | None:
    """The last :data:`CLOSE_UP_PERIODS` periods of a history that holds more than
    :data:`CLOSE_UP_AFTER_PERIODS` of them, when at least :data:`CLOSE_UP_MIN_SAMPLES`
    stored samples fall in that span (0.1-s samples cannot draw a 0.5-s swing); else None."""
    if not period_s or not np.isfinite(period_s) or period_s <= 0 or len(t_s) < 2:
        return None
    end = float(t_s[-1])
    start = end - CLOSE_UP_PERIODS * period_s
    if end - float(t_s[0]) <= CLOSE_UP_AFTER_PERIODS * period_s:
        return None
    if len(t_s) - int(np.searchsorted(t_s, start)) < CLOSE_UP_MIN_SAMPLES:
        return None
    return start, end


def draw_history(
    fig: Figure | SubFigure,
    series: Mapping[str, Any],
    *,
    window_start_s: float | None = None,
    target_rpm: float | None = None,
    period_s: float | None = None,
) -> list[Axes]:
    """The four panels of :data:`HISTORY_PANELS` in ``fig``; ``series`` maps columns to arrays.

    With the run's oscillation ``period_s``, a history of many periods gets a column of
    close-ups of its last periods (:func:`close_up_span`). Returns the whole run's panels.
    """
    t = np.asarray(series["t_s"], dtype=float)
    span = close_up_span(t, period_s)
    rows = len(HISTORY_PANELS)
    if span is None:
        axes = list(fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0])
        close: list[Axes] = []
    else:
        grid = fig.subplots(rows, 2, sharex="col", sharey="row", squeeze=False,
                            gridspec_kw={"width_ratios": (3, 1)})  # fmt: skip
        axes, close = list(grid[:, 0]), list(grid[:, 1])
    # The close-ups draw only their span's samples (and one either side): the PDF would
    # otherwise hold every sample of the run in each of them.
    shown = slice(None)
    if span is not None:
        first, last = np.searchsorted(t, span[0]), np.searchsorted(t, span[1], side="right")
        shown = slice(max(int(first) - 1, 0), int(last) + 1)
    for row, (label, columns) in enumerate(HISTORY_PANELS):
        panels = [axes[row], *close[row : row + 1]]
        for ax in panels:
            whole = ax is axes[row]
            part = slice(None) if whole else shown
            shade_start_up(ax, window_start_s, label=row == 0 and whole)
            for k, (column, name) in enumerate(columns):
                if column in series:
                    values = np.asarray(series[column], dtype=float)
                    ax.plot(t[part], values[part], lw=1.3, label=name if whole else None,
                            **series_style(k))  # fmt: skip
            if row == 0 and target_rpm is not None:
                target = f"target {short_value('top_drive.target_rpm', target_rpm)}"
                ax.axhline(target_rpm, color=REFERENCE_COLOUR, ls=":", lw=1.2,
                           label=target if whole else None)  # fmt: skip
            ax.grid(True, alpha=0.3)
        axes[row].set_ylabel(label)
        handles, labels = axes[row].get_legend_handles_labels()
        if len(labels) > 1:
            # Beside the row: the curves fill every corner.
            panels[-1].legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                              borderaxespad=0.0, fontsize="small", frameon=False)  # fmt: skip
    if len(t):
        axes[-1].set_xlim(float(t[0]), float(t[-1]))
    axes[-1].set_xlabel(axis_label("t_s"))
    if span is not None:
        close[-1].set_xlim(*span)
        close[-1].set_xlabel(axis_label("t_s"))
        close[0].set_title(f"last {CLOSE_UP_PERIODS} periods", fontsize="small")
        for ax in close:
            ax.tick_params(labelleft=False)
    return axes


def _float_or_none(row: Any, name: str) -> float | None:
    try:
        number = float(row[name])
    except (KeyError, TypeError, ValueError):
        return None
    return number if np.isfinite(number) else None


def history_figure(
    data: StudyData, pick: Representative, rows: pd.DataFrame, index: int
) -> ReportFigure:
    """Report page of one run's history; ``rows`` are its stored samples."""
    rows = rows.sort_values("t_s")
    run = data.summary.set_index("run_id").loc[pick.run_id]
    page, fig = new_figure()
    roles = ", ".join(pick.roles)
    title = f"Time history: {upper_first(roles)}"
    where = point_label(list(data.axes), tuple(run[a] for a in data.axes))
    fig.suptitle(f"{title}\nrun {pick.run_id} — {where}")
    # Where the metrics really start (a window may start later than asked), else as asked.
    window = _float_or_none(run, "analysis_start_s") or _float_or_none(
        run, "metrics.window_start_s"
    )
    target = _float_or_none(run, "top_drive.target_rpm")
    if target is None:  # not stored when the study leaves it at the default
        target = float(reference_point()["top_drive.target_rpm"])
    period = _float_or_none(run, "oscillation_period_s")
    series = {c: rows[c].to_numpy() for c in rows.columns}
    draw_history(fig, series, window_start_s=window, target_rpm=target, period_s=period)
    metrics = ", ".join(
        f"{lower_first(pretty_name(m))} {short_value(m, run[m])}"
        for m in CAPTION_METRICS
        if m in run.index
    )
    shaded = (
        f" The grey span (0–{window:g} s) is the start-up the metrics leave out." if window else ""
    )
    why = (
        f" The objective: {objective_words(data.objective)}; the best-runs table lists the runs "
        "after it."
        if BEST_ROLE in pick.roles
        else ""
    )
    span = close_up_span(np.asarray(series["t_s"], dtype=float), period)
    close_up = (
        f" Right: its last {CLOSE_UP_PERIODS} periods ({span[0]:.0f}–{span[1]:.0f} s), on the "
        "same scales."
        if span is not None
        else ""
    )
    caption = f"Run {pick.run_id} — {roles}: {metrics}.{why}{shaded}{close_up}"
    return ReportFigure(history_id(index), "histories", title, caption, page)


def history_id(index: int) -> str:
    """The figure id (the HTML anchor) of a report's ``index``-th time history."""
    return f"history-{index}"


def run_figure(
    timeseries: Mapping[str, np.ndarray],
    title: str = "",
    *,
    window_start_s: float | None = None,
    target_rpm: float | None = None,
    period_s: float | None = None,
) -> Figure:
    """Stand-alone figure of one run (``pipeline simulate --plot``)."""
    with matplotlib.rc_context(RC_PARAMS):  # type: ignore[arg-type]
        fig = standalone_figure(1.0 + 2.1 * len(HISTORY_PANELS))
        draw_history(fig, timeseries, window_start_s=window_start_s, target_rpm=target_rpm,
                     period_s=period_s)  # fmt: skip
        if title:
            fig.suptitle(title)
    return fig
