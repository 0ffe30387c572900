"""Sweep figures: metrics of finished runs against one axis, a line per combination of the rest.

A study without an axis of three or more values (the paper study: two ROP laws
times three experiments) gets one figure comparing its runs side by side instead.
Frequency axes mark the natural frequencies and the stick-slip frequency.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.transforms import blended_transform_factory

from pipeline.report.data.choices import (
    MAX_LINES,
    axis_values,
    doubt_sentence,
    factors,
    levels,
    reference_distance,
    valid_mask,
)
from pipeline.report.data.map_grid import tick_label
from pipeline.report.data.results import StudyData
from pipeline.report.figures.marks import (
    draw_marks,
    frequency_marks,
    is_frequency_axis,
    marks_caption,
)
from pipeline.report.figures.scales import AxisScale, tick_values, valid_limits
from pipeline.report.figures.style import (
    DOUBT_COLOUR,
    LINE_STYLES,
    POINT_COLOUR,
    ReportFigure,
    new_figure,
    series_style,
)
from pipeline.report.words.labels import (
    and_list,
    axis_label,
    counted,
    format_number,
    lower_first,
    one_or_many,
    point_label,
    pretty_name,
    upper_first,
    with_unit,
)

SWEEP_METRICS = ("rop_mean_m_h", "rop_std_m_h", "stick_slip_severity", "wob_std_kn")
#: At most this many runs in the runs-compared figure.
MAX_COMPARED_RUNS = 36


def _pick_lines(combos: list[tuple[Any, ...]], keep: tuple[Any, ...] | None) -> list[int]:
    """At most :data:`MAX_LINES` combos, evenly spread, always with ``keep`` among them."""
    if len(combos) <= MAX_LINES:
        return list(range(len(combos)))
    chosen = {int(round(i)) for i in np.linspace(0, len(combos) - 1, MAX_LINES)}
    if keep is not None and keep in combos and combos.index(keep) not in chosen:
        chosen.discard(max(chosen, key=lambda i: -abs(i - combos.index(keep))))
        chosen.add(combos.index(keep))
    return sorted(chosen)


def _position(
    orders: list[tuple[tuple[int, ...], list[tuple[Any, ...]]]], combo: tuple[Any, ...]
) -> tuple[int, ...]:
    """Where ``combo`` sits in the study's order of each factor: ``orders`` holds each
    factor's places in ``combo`` and its levels (unknown values last)."""
    keys = []
    for places, found in orders:
        part = tuple(combo[i] for i in places)
        keys.append(found.index(part) if part in found else len(found))
    return tuple(keys)


def _single_value(values: Any) -> float | None:
    """The one value every finished run has (NaN counts as a value), else None."""
    v = np.asarray(values, dtype=float)
    if not v.size:
        return None
    first = v[0]
    same = np.isnan(v).all() if np.isnan(first) else bool((v == first).all())
    return float(first) if same else None


def sweep_figure(
    data: StudyData, axis: str, index: int, where: dict[str, Any] | None = None
) -> ReportFigure:
    """Metrics of finished runs against ``axis``; each combination of the other axes one line.

    A metric with one value in every finished run (the WOB's spread of a study without
    axial excitation is 0) gets no panel: the caption gives its value instead. A point
    whose runs' numbers are in doubt (not valid, or stalled: bit bounce, say) is drawn
    hollow, as in the trade-off figure, so that a rise the model cannot stand behind
    does not read as a finding. ``where``: the other axes' values this figure holds
    (:func:`~pipeline.report.data.choices.sweep_slices`), named in its title.
    """
    where = where or {}
    ok, failed = data.ok, data.failed
    for name, value in where.items():
        ok, failed = ok[ok[name] == value], failed[failed[name] == value]
    believed = valid_mask(ok) if len(ok) else pd.Series(dtype=bool)
    others = [a for a in data.axes if a != axis and a not in where]
    metrics = [m for m in SWEEP_METRICS if m in ok.columns]
    single = {m: _single_value(ok[m]) for m in metrics}
    flat = [m for m in metrics if single[m] is not None]
    if len(flat) < len(metrics):  # at least one panel varies: draw only those that do
        metrics = [m for m in metrics if single[m] is None]
    else:
        flat = []
    page, fig = new_figure()
    title = f"Sweep over {pretty_name(axis)}"
    if where:
        title += f" at {point_label(list(where), list(where.values()))}"
    fig.suptitle(title)
    axes = list(fig.subplots(2, 2, squeeze=False, sharex=True).flat)
    groups = list(ok.groupby(others, sort=True, dropna=False)) if others else [((), ok)]
    combos = [k if isinstance(k, tuple) else (k,) for k, _ in groups]
    # Lines in the study file's order (the reference PI first), not alphabetical.
    groups_of = factors(data, others) if others else []
    orders = [(tuple(others.index(n) for n in f), levels(data, f)) for f in groups_of]
    order = sorted(range(len(combos)), key=lambda i: _position(orders, combos[i]))
    groups, combos = [groups[i] for i in order], [combos[i] for i in order]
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
    values = axis_values(data, axis)
    scale = AxisScale.of(values)
    drawn = ok if scatter else pd.concat([groups[i][1] for i in picked]) if picked else ok
    for ax, metric in zip(axes, metrics, strict=False):
        if scatter:
            for trusted, face in ((True, POINT_COLOUR), (False, "white")):
                runs = ok[believed == trusted]
                ax.plot(
                    runs[axis],
                    runs[metric],
                    "o",
                    color=POINT_COLOUR,
                    markerfacecolor=face,
                    markeredgecolor="black" if trusted else DOUBT_COLOUR,
                    markersize=5,
                )
        for n, i in enumerate(picked):
            group = groups[i][1].sort_values(axis)
            agg = group.groupby(axis, sort=True)[metric].mean()
            # A point averages the runs at one axis value: believed only if all of them are.
            per_value = believed[group.index].groupby(group[axis], sort=True).all()
            sure = per_value.reindex(agg.index, fill_value=False).to_numpy(dtype=bool)
            x, y = agg.index.to_numpy(dtype=float), agg.to_numpy(dtype=float)
            label = point_label(others, combos[i]) if others else "all runs"
            ax.plot(
                x,
                y,
                marker="o",
                markevery=sure.tolist(),
                linestyle=LINE_STYLES[n % len(LINE_STYLES)],
                color=colours[n],
                label=label,
            )
            if not sure.all():
                ax.plot(
                    x[~sure],
                    y[~sure],
                    linestyle="none",
                    marker="o",
                    color=colours[n],
                    markerfacecolor="white",
                )
        ax.set_ylabel(axis_label(metric))
        beyond = _robust_limits(ax, ok[metric], ok[metric][believed])
        if beyond:
            notes.append(f"{pretty_name(metric)}: {beyond}.")
        scale.apply(ax, "x")
        ax.grid(True, alpha=0.3)
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    marks = frequency_marks(data, min(values), max(values)) if is_frequency_axis(axis) else []
    visible = [ax for ax in fig.axes if ax.get_visible()]
    draw_marks(visible, marks)
    for ax in visible:
        if scale.nonlinear or len(values) <= 12:
            picked_ticks = tick_values(values, 6)
            ax.set_xticks(
                [values[i] for i in picked_ticks],
                [tick_label(values[i]) for i in picked_ticks],
            )
        spec = ax.get_subplotspec()
        # x is shared: the label goes under the bottom row (and under a lone top panel).
        if spec is not None and (spec.is_last_row() or not _axes_below(ax, fig)):
            ax.set_xlabel(axis_label(axis))
            ax.tick_params(labelbottom=True)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    doubts = doubt_sentence(drawn, "hollow markers") if metrics else ""
    if doubts and not scatter:
        handles.append(
            Line2D(
                [],
                [],
                linestyle="none",
                marker="o",
                markerfacecolor="white",
                markeredgecolor=DOUBT_COLOUR,
            )
        )
        labels.append("numbers in doubt")
        notes.append(doubts)
    elif doubts:
        notes.append(doubts)
    if (picked and others) or marks or doubts:
        fig.legend(handles, labels, loc="outside lower center", ncols=2 if len(labels) > 1 else 1)
    if is_frequency_axis(axis):
        notes.append(marks_caption(data, marks, max(values)))
    if scale.nonlinear:
        notes.append(f"The {lower_first(pretty_name(axis))} axis is {scale.describe()}.")
    n_failed = len(failed)
    if where:
        notes.append(
            f"This figure holds {point_label(list(where), list(where.values()))}; the other "
            "sweeps over this axis hold the other values."
        )
    if n_failed:
        notes.append(_failed_left_out(n_failed))
    for metric in flat:
        value = with_unit(format_number(single[metric]), metric)
        notes.append(f"{pretty_name(metric)} is {value} in every finished run: no panel.")
    listed = and_list([lower_first(pretty_name(m)) for m in metrics])
    caption = (
        f"{upper_first(listed)} of the finished runs against "
        f"{lower_first(pretty_name(axis))}. " + " ".join(notes)
    )
    return ReportFigure(f"sweep-{index}", "sweeps", title, caption, page)


def _robust_limits(ax: Axes, values: Any, believed: Any) -> str:
    """Fit the y axis to the believed values (the valid runs) a few outliers do not stretch
    (:func:`~pipeline.report.figures.scales.robust_range`: Tukey's far fences while at most
    ``MAX_CLIPPED_SHARE`` of the runs lie beyond), so that runs in doubt far from the rest do
    not flatten them; points beyond are marked at the edge they lie beyond (a triangle
    pointing out). Says how many runs lie beyond which edge ("" if none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) < 4:
        return ""
    limits = valid_limits(v, np.asarray(believed, dtype=float))
    if limits is None:
        return ""
    ax.set_ylim(*limits)
    _mark_beyond(ax, *limits)
    above, below = int((v > limits[1]).sum()), int((v < limits[0]).sum())
    edges = [
        _beyond(above, "far above the rest", "beyond the top of the panel (▲ at the edge)"),
        _beyond(below, "far below the rest", "beyond its bottom (▼ at the edge)"),
    ]
    return "; ".join(e for e in edges if e)


def _mark_beyond(ax: Axes, bottom: float, top: float) -> None:
    """A triangle at the top (bottom) edge of ``ax`` over every drawn point above (below)
    the limits, in its line's colour, hollow when the point is."""
    edge = blended_transform_factory(ax.transData, ax.transAxes)
    for line in list(ax.get_lines()):
        x = np.asarray(line.get_xdata(), dtype=float)
        y = np.asarray(line.get_ydata(), dtype=float)
        if line.get_marker() in (None, "None", "", " ") or x.size != y.size:
            continue
        every = line.get_markevery()
        shown = np.ones(len(x), dtype=bool) if every is None else np.asarray(every, dtype=bool)
        for where, marker, out in ((1.0, "^", y > top), (0.0, "v", y < bottom)):
            pick = out & shown & np.isfinite(x)
            if pick.any():
                style: dict[str, Any] = {"color": line.get_color(), "markersize": 7,
                         "markerfacecolor": line.get_markerfacecolor(),
                         "markeredgecolor": line.get_markeredgecolor()}  # fmt: skip
                (edge_line,) = ax.plot(x[pick], np.full(pick.sum(), where), linestyle="none",
                                       marker=marker, transform=edge, clip_on=False, zorder=6,
                                       **style)  # fmt: skip
                edge_line.set_in_layout(False)  # on the spine: no room needed


def _beyond(n: int, which: str, where: str) -> str:
    """``3 runs far above the rest lie beyond …``; "" for none."""
    return f"{counted(n, 'run')} {which} {one_or_many(n, 'lies', 'lie')} {where}" if n else ""


def _failed_left_out(n: int) -> str:
    return f"{counted(n, 'failed run')} {one_or_many(n, 'is', 'are')} left out."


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


def compared_runs_figure(data: StudyData, index: int) -> ReportFigure:
    """Every finished run side by side: one row per run, a panel per metric of the sweeps.

    For studies whose axes have too few values for a sweep or a map (the paper study).
    """
    ok = data.ok.head(MAX_COMPARED_RUNS)
    axes_names = list(data.axes)
    metrics = [m for m in SWEEP_METRICS if m in ok.columns]
    page, fig = new_figure()
    title = "Runs compared"
    fig.suptitle(title)
    panels = fig.subplots(1, len(metrics), squeeze=False, sharey=True)[0]
    labels = [
        point_label(axes_names, tuple(row[a] for a in axes_names)) for _, row in ok.iterrows()
    ]
    rows = np.arange(len(ok))
    for k, (ax, metric) in enumerate(zip(panels, metrics, strict=True)):
        values = ok[metric].to_numpy(dtype=float)
        ax.barh(rows, values, color=series_style(k)["color"], height=0.6)
        for row, value in zip(rows, values, strict=True):
            if np.isfinite(value):
                ax.annotate(format_number(float(value), 3), (value, row), xytext=(3, 0),
                            textcoords="offset points", va="center", fontsize=9)  # fmt: skip
        ax.set_xlabel(axis_label(metric))
        ax.margins(x=0.25)
        ax.grid(True, axis="x", alpha=0.3)
    panels[0].set_yticks(rows, labels, fontsize=9)
    panels[0].invert_yaxis()
    more = len(data.ok) - len(ok)
    caption = (
        f"{counted(len(ok), 'finished run')}, one row each (labelled by the study's axes): "
        + ", ".join(lower_first(pretty_name(m)) for m in metrics)
        + ". The study's axes have fewer than three values each, so it has no sweep or map."
        + (f" {more} further runs are not shown." if more > 0 else "")
        + (f" {_failed_left_out(len(data.failed))}" if len(data.failed) else "")
    )
    return ReportFigure(f"sweep-{index}", "sweeps", title, caption, page)
