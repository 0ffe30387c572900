"""Stability maps: heat maps of metrics and regime over two axes, with regime boundaries.

Every map draws a boundary line wherever neighbouring runs differ in regime (not
only at stick-slip), the severity map adds iso-severity contours, colour scales
ignore the few runs far outside the rest (the colour bar's arrow says so), and
the regime map has a colour bar of its own, ordered mildest to worst, so every
map of a pair has the same width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import matplotlib.patheffects as path_effects
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import BoundaryNorm, ListedColormap, Normalize
from matplotlib.figure import SubFigure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle
from matplotlib.tri import Triangulation

from pipeline.report.data.choices import PanelPlan, axis_values, plan_panels
from pipeline.report.data.map_grid import (
    DOUBTS,
    MapAxis,
    cell_table,
    doubts_of,
    is_grid,
    metric_values,
    reference_position,
)
from pipeline.report.data.regimes import regime_order
from pipeline.report.data.results import StudyData, reference_point
from pipeline.report.figures.marks import (
    MARK_STYLES,
    draw_marks,
    frequency_marks,
    is_frequency_axis,
    reach,
)
from pipeline.report.figures.scales import (
    MIN_FIT_VALUES,
    MIN_SPAN_SHARE,
    contour_levels,
    robust_range,
    widened,
)
from pipeline.report.figures.style import (
    DOUBT_COLOUR,
    FAILED_COLOUR,
    LINE_COLOUR,
    METRIC_CMAPS,
    REFERENCE_COLOUR,
    REGIME_COLOURS,
    UNKNOWN_REGIME_COLOUR,
    ReportFigure,
    new_figure,
)
from pipeline.report.words.labels import axis_label, format_number, pretty_name, short_value
from pipeline.report.words.map_captions import MapDrawn, map_caption

#: What every map pair shows, in order.
MAP_METRICS = ("stick_slip_severity", "rop_mean_m_h", "rop_std_m_h", "regime")
_OUTLINE = [path_effects.Stroke(linewidth=5.0, foreground="white"), path_effects.Normal()]
_THIN_OUTLINE = [path_effects.Stroke(linewidth=2.6, foreground="white"), path_effects.Normal()]


def regime_colour(regime: str) -> str:
    return REGIME_COLOURS.get(regime, UNKNOWN_REGIME_COLOUR)


#: Mapped too, before the regime, when some run's bit left the rock (unilateral contact).
BOUNCE_MAP_METRIC = "off_bottom_fraction"


def constant_metrics(data: StudyData) -> dict[str, float]:
    """The numeric metrics of :data:`MAP_METRICS` with one value in every finished run, and
    that value: a map of them would be one colour on a scale that pretends it varies."""
    constant = {}
    for metric in MAP_METRICS:
        if metric == "regime" or metric not in data.ok.columns:
            continue
        v = pd.to_numeric(data.ok[metric], errors="coerce").to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        if len(v) and float(v.max() - v.min()) <= 1e-9 * max(1.0, float(np.abs(v).max())):
            constant[metric] = float(v[0])
    return constant


def map_metrics(data: StudyData) -> list[str]:
    """The metrics of :data:`MAP_METRICS` the summary has (but those with one value in every
    finished run, :func:`constant_metrics`), and the time off bottom when some run's bit
    was off bottom."""
    constant = constant_metrics(data)
    names = [m for m in MAP_METRICS if m in data.summary.columns and m not in constant]
    summary = data.summary
    if BOUNCE_MAP_METRIC in summary.columns:
        share = pd.to_numeric(summary[BOUNCE_MAP_METRIC], errors="coerce")
        if bool((share > 0).any()):
            names.insert(len(names) - ("regime" in names), BOUNCE_MAP_METRIC)
    return names


def map_figure(data: StudyData, x_name: str, y_name: str, index: int, metric: str) -> ReportFigure:
    """The map of ``metric`` over one axis pair (small multiples for extra axes)."""
    plan = plan_panels(data, x_name, y_name)
    x = MapAxis(x_name, axis_values(data, x_name))
    y = MapAxis(y_name, axis_values(data, y_name))
    grid = is_grid(data.summary, x, y)
    ref = reference_point()
    ref_xy = reference_position(ref, x, y)
    fig, body = new_figure()
    title = f"{pretty_name(metric)} over {pretty_name(x_name)} and {pretty_name(y_name)}"
    body.suptitle(title)
    drawn, notes = _draw_panels(body, data, plan, metric, x, y, grid, ref_xy)
    caption = " ".join([map_caption(data, metric, plan, grid, drawn, ref_xy, x, y, ref), *notes])
    return ReportFigure(f"map-{index}-{metric}", "maps", title, caption, fig)


@dataclass(frozen=True)
class _Panel:
    """What every panel of one map draws with: the metric, both axes, colours, contour levels."""

    metric: str
    x: MapAxis
    y: MapAxis
    cmap: Any
    norm: Any
    levels: list[float]

    def fields(self) -> tuple[str, MapAxis, MapAxis, Any, Any, list[float]]:
        return self.metric, self.x, self.y, self.cmap, self.norm, self.levels


def _draw_panels(
    fig: SubFigure,
    data: StudyData,
    plan: PanelPlan,
    metric: str,
    x: MapAxis,
    y: MapAxis,
    grid: bool,
    ref_xy: tuple[float, float] | None,
) -> tuple[MapDrawn, list[str]]:
    """Draw every panel; what they showed, and sentences for the caption beyond what
    :func:`~pipeline.report.words.map_captions.map_caption` says."""
    n = len(plan.combos)
    ncols = plan.columns or min(3 if n <= 6 else 4, n)
    nrows = math.ceil(n / ncols)
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    used = list(axes.flat[:n])
    drawn = MapDrawn()
    if is_frequency_axis(x.name) and not x.categorical:
        drawn.marks = frequency_marks(data, float(x.centres.min()), float(x.centres.max()))
    cmap, norm, drawn.clipped, drawn.beyond, drawn.fitted_to_valid, mean = _colours(
        data, plan, metric
    )
    notes = []
    if mean is not None and norm is not None:
        notes.append(
            f"The runs differ by less than {format_number(100 * MIN_SPAN_SHARE, 2)} % of their "
            f"mean ({short_value(metric, mean)}), so the colour scale is widened to "
            f"{format_number(float(norm.vmin), 4)}–{format_number(float(norm.vmax), 4)}: "
            "colours that look alike are alike."
        )
    if norm is not None and metric != "regime":
        drawn.range = (float(norm.vmin), float(norm.vmax))
    levels = contour_levels(norm) if metric == "stick_slip_severity" and norm else []
    panel = _Panel(metric, x, y, cmap, norm, levels)
    for ax, combo in zip(used, plan.combos, strict=True):
        sub = plan.subset(data.summary, combo)
        draw = _draw_cells if grid else _draw_points
        draw(ax, sub, panel, drawn)
        if ref_xy is not None:
            ax.plot(
                *ref_xy,
                marker="*",
                markersize=20,
                markerfacecolor="white",
                markeredgecolor="black",
                markeredgewidth=1.5,
                linestyle="none",
                zorder=7,
            )
        if plan.multiples:
            ax.set_title(wrap_title(plan.panel_title(combo), ncols), fontsize=11)
        if drawn.marks:
            draw_marks([ax], drawn.marks)
        x.style(ax, "x", 12 if ncols == 1 else 6)
        y.style(ax, "y", 12 if nrows == 1 else 8)
        left, right = x.edges()[[0, -1]]
        ax.set_xlim(left, reach(float(right), float(left), drawn.marks))
        ax.set_ylim(y.edges()[[0, -1]])
    for i, ax in enumerate(used):
        # Labels on the outer panels only: left column, and the lowest panel of each column.
        if i % ncols:
            ax.set_ylabel("")
            ax.tick_params(labelleft=False)
        if i + ncols < n:
            ax.set_xlabel("")
            ax.tick_params(labelbottom=False)
        else:
            ax.tick_params(labelbottom=True)
    if levels and grid and not drawn.contour_levels:
        notes.append(
            "No iso-severity lines: the severity is not smooth over more than a few cells "
            "(it changes from cell to cell by more than the lines could follow), so they "
            "would zigzag through noise."
        )
    if norm is not None:
        _colour_bar(fig, used, metric, cmap, norm, drawn)
    handles = _legend_handles(drawn, ref_xy is not None)
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 4))
    return drawn, notes


#: Characters of an 11-point panel title that fit a page-wide row of panels (less four a
#: panel for the gaps between them).
TITLE_CHARS = 120


def wrap_title(text: str, ncols: int) -> str:
    """``text`` (``a = 1, b = 2, …``) on as many lines as a panel of a row of ``ncols`` needs,
    broken after commas (a name and its value together), or after a name's ``=`` when the
    pair alone is too long."""
    width = max(12, TITLE_CHARS // max(ncols, 1) - 4)
    lines: list[str] = []
    parts = []
    for part in text.split(", "):
        name, equals, value = part.partition(" = ")
        parts += [name + equals.rstrip(), value] if equals and len(part) > width else [part]
    for part in parts:
        if lines and len(lines[-1]) + 2 + len(part) <= width and not lines[-1].endswith("="):
            lines[-1] += ", " + part
        else:
            lines.append(part)
    return "\n".join(lines)


def _colour_bar(
    fig: SubFigure, used: list[Axes], metric: str, cmap: Any, norm: Any, drawn: MapDrawn
) -> None:
    if metric == "regime":
        regimes = regime_order()
        bar = fig.colorbar(
            ScalarMappable(norm, cmap), ax=used, shrink=0.9, ticks=np.arange(len(regimes))
        )
        bar.ax.set_yticklabels(regimes)
        bar.ax.tick_params(length=0)
        bar.set_label("Regime (mildest at the bottom)")
        return
    bar = fig.colorbar(
        ScalarMappable(norm, cmap), ax=used, label=axis_label(metric), shrink=0.9,
        extend=drawn.clipped,
    )  # fmt: skip
    for level in drawn.contour_levels:
        bar.ax.axhline(level, color=LINE_COLOUR, lw=1.0)


def colour_range(data: StudyData, plan: PanelPlan, metric: str) -> tuple[float, float] | None:
    """The colour scale's (low, high) of ``metric``'s map (None for the regime, or no value):
    the same as the static map's, for the interactive one."""
    _cmap, norm, *_rest = _colours(data, plan, metric)
    if metric == "regime" or norm is None:
        return None
    return float(norm.vmin), float(norm.vmax)


def _colours(
    data: StudyData, plan: PanelPlan, metric: str
) -> tuple[Any, Any, str, int, bool, float | None]:
    """Colour map, norm shared by every panel, which end of the scale is clipped, how many
    runs lie beyond it, whether it was fitted to the valid runs, and the runs' mean when
    the scale had to be widened to :data:`~pipeline.report.figures.scales.MIN_SPAN_SHARE`
    of it (None when it did not).

    The scale is fitted to the valid runs when the summary says which they are: runs whose
    numbers are in doubt (hatched) must not set the colours of those that are not (a few
    bit-bouncing runs at 22 m/h would turn every valid cell between 17.3 and 17.7 m/h into
    one colour); they take the end colours when they lie beyond.
    """
    if metric == "regime":
        regimes = regime_order()
        listed = ListedColormap([regime_colour(r) for r in regimes])
        norm = BoundaryNorm(np.arange(len(regimes) + 1) - 0.5, len(regimes))
        return listed, norm, "neither", 0, False, None
    frames = [plan.subset(data.ok, combo) for combo in plan.combos]
    values = pd.to_numeric(pd.concat([f[metric] for f in frames]), errors="coerce")
    cmap = METRIC_CMAPS.get(metric, "viridis")
    if values.dropna().empty:
        return cmap, None, "neither", 0, False, None
    v = values.to_numpy(dtype=float)
    if metric == BOUNCE_MAP_METRIC:  # mostly zeros: fences would clip every bouncing run
        return cmap, Normalize(0.0, max(float(np.nanmax(v)), 1e-6)), "neither", 0, False, None
    valid = None
    if "valid" in data.ok.columns:
        flags = pd.concat([f["valid"] for f in frames]).eq(True).to_numpy(dtype=bool)
        n_valid = int(np.isfinite(v[flags]).sum())
        if MIN_FIT_VALUES <= n_valid < int(np.isfinite(v).sum()):  # some runs are in doubt
            valid = v[flags]
    lo, hi, clipped = robust_range(v, within=valid)
    fitted = v if valid is None else valid
    lo, hi, wide = widened(lo, hi, fitted)
    beyond = int(((v < lo) | (v > hi)).sum())
    if wide:
        clipped = {(False, False): "neither", (True, False): "min", (False, True): "max"}.get(
            (bool(np.nanmin(v) < lo), bool(np.nanmax(v) > hi)), "both"
        )
    mean = float(np.nanmean(fitted)) if wide else None
    return cmap, Normalize(lo, hi), clipped, beyond, valid is not None, mean


def _draw_cells(ax: Axes, sub: pd.DataFrame, panel: _Panel, drawn: MapDrawn) -> None:
    metric, x, y, cmap, norm, levels = panel.fields()
    ok = sub[sub["status"] == "ok"]
    # Several runs in one cell: numbers average, the regime shows the worst one.
    z = cell_table(ok, metric_values(ok, metric), x, y, "max" if metric == "regime" else "mean")
    xe, ye = x.edges(), y.edges()
    if norm is not None:
        ax.pcolormesh(xe, ye, np.ma.masked_invalid(z), cmap=cmap, norm=norm, edgecolors="face")
    failed = sub[sub["status"] != "ok"]
    counts = cell_table(failed, pd.Series(np.ones(len(failed))), x, y, "sum")
    for iy, ix in zip(*np.nonzero(np.isfinite(counts) & ~np.isfinite(z)), strict=True):
        drawn.failed = True
        _add_cell(ax, xe, ye, ix, iy, facecolor=FAILED_COLOUR, edgecolor="black", hatch="xx",
                  linewidth=0.5, zorder=2)  # fmt: skip
    _hatch_doubtful(ax, ok, x, y, xe, ye, drawn)
    if levels and np.isfinite(z).sum() >= 4 and min(z.shape) >= 2:
        _iso_lines(ax, x.centres, y.centres, z, levels, drawn)
    codes = cell_table(ok, metric_values(ok, "regime"), x, y, "max")
    drawn.transitions |= _draw_boundaries(ax, codes, xe, ye)


def _add_cell(ax: Axes, xe: np.ndarray, ye: np.ndarray, ix: int, iy: int, **style: Any) -> None:
    """Draw the rectangle of cell ``(ix, iy)`` between the edges ``xe``, ``ye``."""
    ax.add_patch(Rectangle((xe[ix], ye[iy]), xe[ix + 1] - xe[ix], ye[iy + 1] - ye[iy], **style))


def _hatch_doubtful(
    ax: Axes,
    ok: pd.DataFrame,
    x: MapAxis,
    y: MapAxis,
    xe: np.ndarray,
    ye: np.ndarray,
    drawn: MapDrawn,
) -> None:
    """Hatch the cells holding a run that bounced, did not settle or stalled."""
    if not any(column in ok.columns for column, *_ in DOUBTS) or ok.empty:
        return
    table = cell_table(ok, doubts_of(ok), x, y, "min")
    for iy, ix in zip(*np.nonzero(np.isfinite(table)), strict=True):
        k = int(table[iy, ix])
        drawn.doubts.add(k)
        _add_cell(ax, xe, ye, ix, iy, fill=False, hatch=DOUBTS[k][2], edgecolor=DOUBT_COLOUR,
                  linewidth=0.0, zorder=3)  # fmt: skip


#: Contours are drawn over connected patches of at least this many smooth quads (the
#: squares between four cell centres that a contour crosses).
MIN_SMOOTH_QUADS = 4
#: A cell is rough when it lies off the line through its neighbours by more than this
#: share of the step between contour levels...
ROUGH_SHARE = 0.5
#: ... or is a peak or dip along a row or column by more than this share of the step.
WIGGLE_SHARE = 0.05
#: A map with more than this share of its varying cells rough gets no contour at all.
MAX_ROUGH_SHARE = 0.25


def smooth_cells(z: np.ndarray, levels: list[float]) -> np.ndarray:
    """(ny, nx) True where the field ``z`` is smooth over a patch of more than a few cells.

    A cell is rough when its value is more than :data:`ROUGH_SHARE` of the contour step
    off the line through its two neighbours along a row or a column (a single hot cell, a
    regime's jump), or
    when it is a peak or a dip between its neighbours along a row or a column by more than
    :data:`WIGGLE_SHARE` of the step (noise a level would zigzag through). When more than
    :data:`MAX_ROUGH_SHARE` of the cells that vary are rough, none is smooth; otherwise
    the smooth cells are the corners of quads of four smooth cells lying in connected
    patches of at least :data:`MIN_SMOOTH_QUADS`.
    """
    z = np.asarray(z, dtype=float)
    if min(z.shape) < 2:
        return np.zeros(z.shape, dtype=bool)
    step = float(np.diff(levels).min()) if len(levels) > 1 else float(np.nanstd(z)) or 1.0
    padded = np.pad(z, 1, constant_values=np.nan)
    around = np.stack([padded[:-2, 1:-1], padded[2:, 1:-1], padded[1:-1, :-2], padded[1:-1, 2:]])
    with np.errstate(invalid="ignore"):
        # Off the line through its two neighbours along a row or a column (a second
        # difference; 0 on any plane, edges included).
        residual = np.zeros(z.shape)
        for before, after in ((around[2], around[3]), (around[0], around[1])):
            residual = np.fmax(residual, np.abs(z - 0.5 * (before + after)))
        smooth = np.isfinite(z) & (residual <= ROUGH_SHARE * step)
        # A wiggle: the cell is a peak or a dip between its two neighbours along a row or a
        # column (each wiggle is a level crossed twice).
        for before, after in ((around[2], around[3]), (around[0], around[1])):
            wiggle = ((z - before) * (after - z) < 0) & (
                np.minimum(np.abs(z - before), np.abs(z - after)) > WIGGLE_SHARE * step
            )
            smooth &= ~wiggle
        change = np.max(np.nan_to_num(np.abs(around - z)), axis=0)
        varying = np.isfinite(z) & (change > 1e-9 * step)
    if (varying & ~smooth).sum() > MAX_ROUGH_SHARE * max(int(varying.sum()), 1):
        return np.zeros(z.shape, dtype=bool)
    quads = smooth[:-1, :-1] & smooth[1:, :-1] & smooth[:-1, 1:] & smooth[1:, 1:]
    keep = np.zeros(z.shape, dtype=bool)
    seen = np.zeros(quads.shape, dtype=bool)
    qy, qx = quads.shape
    for start in zip(*np.nonzero(quads), strict=True):
        if seen[start]:
            continue
        patch, todo = [], [start]
        seen[start] = True
        while todo:
            iy, ix = todo.pop()
            patch.append((iy, ix))
            for jy, jx in ((iy - 1, ix), (iy + 1, ix), (iy, ix - 1), (iy, ix + 1)):
                if 0 <= jy < qy and 0 <= jx < qx and quads[jy, jx] and not seen[jy, jx]:
                    seen[jy, jx] = True
                    todo.append((jy, jx))
        if len(patch) >= MIN_SMOOTH_QUADS:
            for iy, ix in patch:
                keep[iy : iy + 2, ix : ix + 2] = True
    return keep


def _iso_lines(
    ax: Axes,
    xc: np.ndarray,
    yc: np.ndarray,
    z: np.ndarray,
    levels: list[float],
    drawn: MapDrawn,
) -> None:
    """Thin iso-severity contours through the cell centres, labelled with their level,
    drawn only over :func:`smooth_cells` (elsewhere a level's crossing is noise: a line
    zigzagging across rows, or a closed loop round one cell)."""
    zm = np.ma.masked_where(~smooth_cells(z, levels), z)
    if not zm.count():
        return
    try:
        contour = ax.contour(xc, yc, zm, levels=levels, colors=LINE_COLOUR, linewidths=1.0,
                             linestyles="--", zorder=4)  # fmt: skip
    except (ValueError, TypeError):
        return
    contour.set_path_effects(_THIN_OUTLINE)
    ax.clabel(contour, fmt=lambda v: format_number(float(v), 3), fontsize=9, inline=True)
    drawn.contour_levels = sorted(set(drawn.contour_levels) | set(levels))


def _draw_boundaries(
    ax: Axes, codes: np.ndarray, xe: np.ndarray, ye: np.ndarray
) -> set[tuple[str, str]]:
    """Cell edges between finished cells of different regime, drawn black on white.

    Returns the regime pairs (mildest first) that meet along the drawn edges.
    """
    names = regime_order()
    segments = []
    pairs: set[tuple[str, str]] = set()
    ny, nx = codes.shape

    def meet(a: float, b: float) -> bool:
        if not (np.isfinite(a) and np.isfinite(b)) or a == b:
            return False
        pairs.add((names[int(min(a, b))], names[int(max(a, b))]))
        return True

    for iy in range(ny):
        for ix in range(nx):
            here = codes[iy, ix]
            if ix + 1 < nx and meet(here, codes[iy, ix + 1]):
                segments.append([(xe[ix + 1], ye[iy]), (xe[ix + 1], ye[iy + 1])])
            if iy + 1 < ny and meet(here, codes[iy + 1, ix]):
                segments.append([(xe[ix], ye[iy + 1]), (xe[ix + 1], ye[iy + 1])])
    if segments:
        lines = LineCollection(segments, colors=LINE_COLOUR, linewidths=2.5, zorder=5)
        lines.set_path_effects(_OUTLINE)
        ax.add_collection(lines)
    return pairs


def _draw_points(ax: Axes, sub: pd.DataFrame, panel: _Panel, drawn: MapDrawn) -> None:
    metric, x, y, cmap, norm, levels = panel.fields()
    ok = sub[sub["status"] == "ok"]
    px, py = x.position(ok[x.name]), y.position(ok[y.name])
    if norm is not None and len(ok):
        ax.scatter(
            px,
            py,
            c=metric_values(ok, metric).to_numpy(),
            cmap=cmap,
            norm=norm,
            s=60,
            edgecolors="black",
            linewidths=0.5,
            zorder=3,
        )
    failed = sub[sub["status"] != "ok"]
    if len(failed):
        drawn.failed = True
        ax.scatter(
            x.position(failed[x.name]),
            y.position(failed[y.name]),
            marker="x",
            color="black",
            s=50,
            zorder=4,
        )
    codes = metric_values(ok, "regime").to_numpy(dtype=float)
    present = sorted({int(c) for c in codes[np.isfinite(codes)]})
    if len(ok) < 3 or len(present) < 2:
        return
    names = regime_order()
    try:
        # Triangles chosen where the axes are linear, then used in data coordinates.
        shape = Triangulation(x.scale.forward(px), y.scale.forward(py))
        triangles = Triangulation(px, py, triangles=shape.triangles)
    except (ValueError, RuntimeError):  # collinear points: no triangulation
        return
    for low, high in zip(present[:-1], present[1:], strict=True):
        contour = ax.tricontour(
            triangles, codes, levels=[0.5 * (low + high)], colors=LINE_COLOUR, linewidths=2.5,
            zorder=5,
        )  # fmt: skip
        contour.set_path_effects(_OUTLINE)
        drawn.transitions.add((names[low], names[high]))


def _legend_handles(drawn: MapDrawn, reference: bool) -> list[Any]:
    handles: list[Any] = []
    if drawn.transitions:
        line = Line2D([], [], color=LINE_COLOUR, linewidth=2.5, label="regime boundary")
        line.set_path_effects(_OUTLINE)
        handles.append(line)
    if drawn.contour_levels:
        handles.append(
            Line2D(
                [], [], color=LINE_COLOUR, linewidth=1.0, linestyle="--", label="iso-severity line"
            )  # fmt: skip
        )
    for kind, _w, label in drawn.marks:
        handles.append(
            Line2D([], [], color=REFERENCE_COLOUR, linestyle=MARK_STYLES[kind], label=label)
        )
    for k in sorted(drawn.doubts):
        handles.append(
            Patch(facecolor="white", edgecolor=DOUBT_COLOUR, hatch=DOUBTS[k][2], label=DOUBTS[k][3])
        )
    if drawn.failed:
        handles.append(
            Patch(facecolor=FAILED_COLOUR, edgecolor="black", hatch="xx", label="failed run")
        )
    if reference:
        handles.append(
            Line2D(
                [],
                [],
                marker="*",
                markersize=16,
                markerfacecolor="white",
                markeredgecolor="black",
                linestyle="none",
                label="reference point",
            )
        )
    return handles
