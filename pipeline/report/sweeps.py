"""Sweep figures: metrics of finished runs against one axis, a line per combination of the rest."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.ticker import NullFormatter

from pipeline.report.analysis import (
    MAX_LINES,
    axis_values,
    is_log_spaced,
    reference_distance,
)
from pipeline.report.data import StudyData
from pipeline.report.labels import axis_label, format_number, lower_first, point_label, pretty_name
from pipeline.report.style import LINE_STYLES, ReportFigure, new_figure

SWEEP_METRICS = ("rop_mean_m_h", "rop_std_m_h", "stick_slip_severity", "wob_std_kn")


def _pick_lines(combos: list[tuple[Any, ...]], keep: tuple[Any, ...] | None) -> list[int]:
    """At most :data:`MAX_LINES` combos, evenly spread, always with ``keep`` among them."""
    if len(combos) <= MAX_LINES:
        return list(range(len(combos)))
    chosen = {int(round(i)) for i in np.linspace(0, len(combos) - 1, MAX_LINES)}
    if keep is not None and keep in combos and combos.index(keep) not in chosen:
        chosen.discard(max(chosen, key=lambda i: -abs(i - combos.index(keep))))
        chosen.add(combos.index(keep))
    return sorted(chosen)


def sweep_figure(data: StudyData, axis: str, index: int) -> ReportFigure:
    """Metrics of finished runs against ``axis``; each combination of the other axes one line."""
    ok = data.ok
    others = [a for a in data.axes if a != axis]
    metrics = [m for m in SWEEP_METRICS if m in ok.columns]
    page, fig = new_figure()
    title = f"Sweep over {pretty_name(axis)}"
    fig.suptitle(title)
    axes = fig.subplots(2, 2, squeeze=False, sharex=True).flat
    groups = list(ok.groupby(others, sort=True, dropna=False)) if others else [((), ok)]
    combos = [k if isinstance(k, tuple) else (k,) for k, _ in groups]
    scatter = bool(others) and np.median([len(g) for _, g in groups]) < 2
    notes = []
    if scatter:
        # Not a lattice (sampled or zipped axes): every run is a point.
        picked: list[int] = []
        notes.append("The other axes do not repeat across runs, so every finished run is a point.")
    else:
        keep = None
        if others and len(ok):
            nearest = ok.iloc[int(np.argmin(reference_distance(data, ok)))]
            keep = tuple(nearest[o] for o in others)
        picked = _pick_lines(combos, keep)
        if others:
            shown = "; ".join(point_label(others, combos[i]) for i in picked)
            notes.append(
                f"Lines: {len(picked)} of {len(combos)} combinations of the other axes ({shown})."
            )
    colours = colormaps["viridis"](np.linspace(0.0, 0.85, max(len(picked), 1)))
    log = is_log_spaced(axis_values(data, axis))
    for ax, metric in zip(axes, metrics, strict=False):
        if scatter:
            ax.plot(
                ok[axis], ok[metric], "o", color="#21918c", markeredgecolor="black", markersize=5
            )
        for n, i in enumerate(picked):
            group = groups[i][1].sort_values(axis)
            agg = group.groupby(axis, sort=True)[metric].mean()
            label = point_label(others, combos[i]) if others else "all runs"
            ax.plot(
                agg.index.to_numpy(dtype=float),
                agg.to_numpy(dtype=float),
                marker="o",
                linestyle=LINE_STYLES[n % len(LINE_STYLES)],
                color=colours[n],
                label=label,
            )
        ax.set_ylabel(axis_label(metric))
        if log:
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, alpha=0.3)
    for ax in list(axes)[len(metrics) :]:
        ax.set_visible(False)
    values = axis_values(data, axis)
    for ax in fig.axes:
        if len(values) <= 12:
            ax.set_xticks(values, [format_number(v) for v in values])
        spec = ax.get_subplotspec()
        # x is shared: the label goes under the bottom row (and under a lone top panel).
        if spec is not None and (spec.is_last_row() or not _axes_below(ax, fig)):
            ax.set_xlabel(axis_label(axis))
            ax.tick_params(labelbottom=True)
    if picked and others:
        handles, labels = fig.axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncols=2 if len(picked) > 1 else 1)
    n_failed = len(data.failed)
    if n_failed:
        notes.append(f"{n_failed} failed run(s) are left out.")
    caption = (
        f"Mean ROP, ROP standard deviation, stick-slip severity and WOB standard deviation "
        f"of the finished runs against {lower_first(pretty_name(axis))}. " + " ".join(notes)
    )
    return ReportFigure(f"sweep-{index}", "sweeps", title, caption, page)


def _axes_below(ax: Any, fig: Any) -> bool:
    """Whether a visible panel of ``fig`` sits below ``ax`` in its column."""
    spec = ax.get_subplotspec()
    for other in fig.axes:
        o = other.get_subplotspec()
        if other is ax or o is None or not other.get_visible():
            continue
        if o.colspan.start == spec.colspan.start and o.rowspan.start > spec.rowspan.start:
            return True
    return False
