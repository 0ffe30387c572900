"""Stability maps: heat maps of metrics and regime over two axes, with the stick-slip boundary."""

from __future__ import annotations

import math
from collections.abc import Sequence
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
from matplotlib.ticker import NullFormatter, NullLocator

from pipeline.metrics import REGIMES  # a name the metrics own (docs/architecture.md)
from pipeline.report.analysis import PanelPlan, axis_values, is_log_spaced, plan_panels
from pipeline.report.data import StudyData, reference_point
from pipeline.report.labels import axis_label, format_number, lower_first, pretty_name, short_value
from pipeline.report.style import (
    FAILED_COLOUR,
    METRIC_CMAPS,
    REGIME_COLOURS,
    ReportFigure,
    new_figure,
)

#: What every map pair shows, in order.
MAP_METRICS = ("stick_slip_severity", "rop_mean_m_h", "rop_std_m_h", "regime")
_OUTLINE = [path_effects.Stroke(linewidth=5.0, foreground="white"), path_effects.Normal()]


class _Axis:
    """Positions of one map axis: numeric values, or categories placed at 0, 1, 2, ..."""

    def __init__(self, name: str, values: Sequence[Any]) -> None:
        self.name = name
        self.values = list(values)
        self.categorical = not all(isinstance(v, int | float | np.number) for v in self.values)
        self.log = not self.categorical and is_log_spaced(self.values)
        self.centres = (
            np.arange(len(self.values), dtype=float)
            if self.categorical
            else np.asarray(self.values, dtype=float)
        )

    def position(self, column: pd.Series) -> np.ndarray:
        if self.categorical:
            lookup = {v: i for i, v in enumerate(self.values)}
            return np.array([lookup.get(v, np.nan) for v in column], dtype=float)
        return column.to_numpy(dtype=float)

    def edges(self) -> np.ndarray:
        c = np.log(self.centres) if self.log else self.centres
        if len(c) == 1:
            e = np.array([c[0] - 0.5, c[0] + 0.5]) if not self.log else c[0] + np.array([-0.5, 0.5])
        else:
            mid = 0.5 * (c[:-1] + c[1:])
            e = np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])
        return np.exp(e) if self.log else e

    def style(self, ax: Axes, which: str, max_ticks: int) -> None:
        set_scale = ax.set_xscale if which == "x" else ax.set_yscale
        set_ticks = ax.set_xticks if which == "x" else ax.set_yticks
        set_label = ax.set_xlabel if which == "x" else ax.set_ylabel
        axis = ax.xaxis if which == "x" else ax.yaxis
        if self.log:
            set_scale("log")
        if self.log or self.categorical or len(self.values) <= 12:
            # Every k-th value, so labels never crowd however small the panel.
            step = max(1, math.ceil(len(self.values) / max_ticks))
            picked = list(range(0, len(self.values), step))
            set_ticks(self.centres[picked], [_tick_label(self.values[i]) for i in picked])
            axis.set_minor_formatter(NullFormatter())
            if self.log:
                axis.set_minor_locator(NullLocator())
        set_label(axis_label(self.name))


def _tick_label(value: Any) -> str:
    """Three significant figures, without an exponent below a million (3162 → 3160)."""
    text = format_number(value, 3)
    if "e+" in text and abs(float(value)) < 1e6:
        return str(int(float(text)))
    return text


def _is_grid(frame: pd.DataFrame, x: _Axis, y: _Axis) -> bool:
    """Values on a (mostly filled) lattice are drawn as cells, scattered ones as points."""
    n_points = len(frame[[x.name, y.name]].drop_duplicates())
    return len(x.values) * len(y.values) <= max(4 * n_points, 16)


def map_metrics(data: StudyData) -> list[str]:
    """The metrics of :data:`MAP_METRICS` the summary has."""
    return [m for m in MAP_METRICS if m in data.summary.columns]


def map_figure(data: StudyData, x_name: str, y_name: str, index: int, metric: str) -> ReportFigure:
    """The map of ``metric`` over one axis pair (small multiples for extra axes)."""
    plan = plan_panels(data, x_name, y_name)
    x = _Axis(x_name, axis_values(data, x_name))
    y = _Axis(y_name, axis_values(data, y_name))
    grid = _is_grid(data.summary, x, y)
    ref = reference_point()
    ref_xy = _reference_position(ref, x, y)
    fig, body = new_figure()
    title = f"{pretty_name(metric)} over {pretty_name(x_name)} and {pretty_name(y_name)}"
    body.suptitle(title)
    has_boundary, has_failed = _draw_panels(body, data, plan, metric, x, y, grid, ref_xy)
    caption = _caption(metric, plan, grid, has_boundary, has_failed, ref_xy, x, y, ref)
    return ReportFigure(f"map-{index}-{metric}", "maps", title, caption, fig)


def _reference_position(ref: dict[str, Any], x: _Axis, y: _Axis) -> tuple[float, float] | None:
    if x.categorical or y.categorical or x.name not in ref or y.name not in ref:
        return None
    xr, yr = float(ref[x.name]), float(ref[y.name])
    inside = x.centres.min() <= xr <= x.centres.max() and y.centres.min() <= yr <= y.centres.max()
    return (xr, yr) if inside else None


def _draw_panels(
    fig: SubFigure,
    data: StudyData,
    plan: PanelPlan,
    metric: str,
    x: _Axis,
    y: _Axis,
    grid: bool,
    ref_xy: tuple[float, float] | None,
) -> tuple[bool, bool]:
    n = len(plan.combos)
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    used = list(axes.flat[:n])
    cmap, norm = _colours(data, plan, metric)
    any_boundary = any_failed = False
    for ax, combo in zip(used, plan.combos, strict=True):
        sub = plan.subset(data.summary, combo)
        if grid:
            boundary, failed = _draw_cells(ax, sub, metric, x, y, cmap, norm)
        else:
            boundary, failed = _draw_points(ax, sub, metric, x, y, cmap, norm)
        any_boundary |= boundary
        any_failed |= failed
        if ref_xy is not None:
            ax.plot(
                *ref_xy,
                marker="*",
                markersize=20,
                markerfacecolor="white",
                markeredgecolor="black",
                markeredgewidth=1.5,
                linestyle="none",
                zorder=6,
            )
        if plan.multiples:
            ax.set_title(plan.panel_title(combo), fontsize=11)
        x.style(ax, "x", 12 if ncols == 1 else 6)
        y.style(ax, "y", 12 if nrows == 1 else 8)
        ax.set_xlim(x.edges()[[0, -1]])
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
    handles = _legend_handles(metric, any_boundary, any_failed, ref_xy is not None)
    if metric != "regime" and norm is not None:
        fig.colorbar(ScalarMappable(norm, cmap), ax=used, label=axis_label(metric), shrink=0.9)
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 6))
    return any_boundary, any_failed


def _colours(data: StudyData, plan: PanelPlan, metric: str) -> tuple[Any, Any]:
    """Colour map and norm shared by every panel of the figure."""
    if metric == "regime":
        cmap = ListedColormap([REGIME_COLOURS[r] for r in REGIMES])
        return cmap, BoundaryNorm(np.arange(len(REGIMES) + 1) - 0.5, len(REGIMES))
    frames = [plan.subset(data.ok, combo) for combo in plan.combos]
    values = pd.to_numeric(pd.concat([f[metric] for f in frames]), errors="coerce").dropna()
    if values.empty:
        return METRIC_CMAPS.get(metric, "viridis"), None
    lo, hi = float(values.min()), float(values.max())
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    return METRIC_CMAPS.get(metric, "viridis"), Normalize(lo, hi)


def _metric_values(frame: pd.DataFrame, metric: str) -> pd.Series:
    if metric == "regime":
        codes = frame["regime"].map({r: i for i, r in enumerate(REGIMES)})
        return pd.to_numeric(codes, errors="coerce")
    return pd.to_numeric(frame[metric], errors="coerce")


def _cell_table(sub: pd.DataFrame, values: pd.Series, x: _Axis, y: _Axis, how: str) -> np.ndarray:
    """(ny, nx) array of ``values`` aggregated per cell with ``how``; NaN where empty."""
    cells = pd.DataFrame(
        {
            "ix": np.asarray(x.position(sub[x.name])),
            "iy": np.asarray(y.position(sub[y.name])),
            "v": values.to_numpy(),
        }
    )
    if not x.categorical:
        cells["ix"] = np.searchsorted(x.centres, cells["ix"])
    if not y.categorical:
        cells["iy"] = np.searchsorted(y.centres, cells["iy"])
    table = np.full((len(y.values), len(x.values)), np.nan)
    grouped = cells.dropna().groupby(["iy", "ix"])["v"].agg(how)
    for key, v in grouped.items():
        iy, ix = key  # type: ignore[misc]
        table[int(iy), int(ix)] = v  # type: ignore[has-type]
    return table


def _draw_cells(
    ax: Axes, sub: pd.DataFrame, metric: str, x: _Axis, y: _Axis, cmap: Any, norm: Any
) -> tuple[bool, bool]:
    ok = sub[sub["status"] == "ok"]
    # Several runs in one cell: numbers average, the regime shows the worst one.
    z = _cell_table(ok, _metric_values(ok, metric), x, y, "max" if metric == "regime" else "mean")
    xe, ye = x.edges(), y.edges()
    if norm is not None:
        ax.pcolormesh(xe, ye, np.ma.masked_invalid(z), cmap=cmap, norm=norm, edgecolors="face")
    failed = sub[sub["status"] != "ok"]
    counts = _cell_table(failed, pd.Series(np.ones(len(failed))), x, y, "sum")
    has_failed = False
    for iy, ix in zip(*np.nonzero(np.isfinite(counts) & ~np.isfinite(z)), strict=True):
        has_failed = True
        ax.add_patch(
            Rectangle(
                (xe[ix], ye[iy]),
                xe[ix + 1] - xe[ix],
                ye[iy + 1] - ye[iy],
                facecolor=FAILED_COLOUR,
                edgecolor="black",
                hatch="xx",
                linewidth=0.5,
                zorder=2,
            )
        )
    stick = _cell_table(ok, (ok["regime"] == "stick-slip").astype(float), x, y, "max")
    return _draw_boundary(ax, stick, xe, ye), has_failed


def _draw_boundary(ax: Axes, stick: np.ndarray, xe: np.ndarray, ye: np.ndarray) -> bool:
    """Cell edges between stick-slip and other finished cells, drawn black on white."""
    segments = []
    ny, nx = stick.shape
    for iy in range(ny):
        for ix in range(nx):
            here = stick[iy, ix]
            if not np.isfinite(here):
                continue
            if ix + 1 < nx and np.isfinite(stick[iy, ix + 1]) and stick[iy, ix + 1] != here:
                segments.append([(xe[ix + 1], ye[iy]), (xe[ix + 1], ye[iy + 1])])
            if iy + 1 < ny and np.isfinite(stick[iy + 1, ix]) and stick[iy + 1, ix] != here:
                segments.append([(xe[ix], ye[iy + 1]), (xe[ix + 1], ye[iy + 1])])
    if not segments:
        return False
    lines = LineCollection(segments, colors="black", linewidths=2.5, zorder=5)
    lines.set_path_effects(_OUTLINE)
    ax.add_collection(lines)
    return True


def _draw_points(
    ax: Axes, sub: pd.DataFrame, metric: str, x: _Axis, y: _Axis, cmap: Any, norm: Any
) -> tuple[bool, bool]:
    ok = sub[sub["status"] == "ok"]
    px, py = x.position(ok[x.name]), y.position(ok[y.name])
    if norm is not None and len(ok):
        ax.scatter(
            px,
            py,
            c=_metric_values(ok, metric).to_numpy(),
            cmap=cmap,
            norm=norm,
            s=60,
            edgecolors="black",
            linewidths=0.5,
            zorder=3,
        )
    failed = sub[sub["status"] != "ok"]
    if len(failed):
        ax.scatter(
            x.position(failed[x.name]),
            y.position(failed[y.name]),
            marker="x",
            color="black",
            s=50,
            zorder=4,
        )
    stick = (ok["regime"] == "stick-slip").to_numpy(dtype=float)
    drawn = False
    if len(ok) >= 3 and 0 < stick.sum() < len(stick):
        try:
            contour = ax.tricontour(
                px, py, stick, levels=[0.5], colors="black", linewidths=2.5, zorder=5
            )
            contour.set_path_effects(_OUTLINE)
            drawn = True
        except (ValueError, RuntimeError):  # collinear points: no triangulation
            drawn = False
    return drawn, bool(len(failed))


def _legend_handles(metric: str, boundary: bool, failed: bool, reference: bool) -> list[Any]:
    handles: list[Any] = []
    if metric == "regime":
        handles += [Patch(facecolor=REGIME_COLOURS[r], edgecolor="black", label=r) for r in REGIMES]
    if boundary:
        line = Line2D([], [], color="black", linewidth=2.5, label="stick-slip boundary")
        line.set_path_effects(_OUTLINE)
        handles.append(line)
    if failed:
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


def _caption(
    metric: str,
    plan: PanelPlan,
    grid: bool,
    boundary: bool,
    failed: bool,
    ref_xy: tuple[float, float] | None,
    x: _Axis,
    y: _Axis,
    ref: dict[str, Any],
) -> str:
    what = "regime of each run" if metric == "regime" else f"{lower_first(pretty_name(metric))}"
    if grid:
        parts = [
            f"Colour: {what}; each cell is one run (cells holding several runs "
            "show their mean, or for the regime the worst one)."
        ]
    else:
        parts = [f"Colour: {what}; each point is one run (the runs do not form a grid)."]
    if boundary:
        parts.append("The black-and-white line separates stick-slip runs from the others.")
    else:
        parts.append("No stick-slip boundary lies inside the map.")
    if failed:
        parts.append("Hatched grey cells or crosses mark failed runs.")
    if ref_xy is not None:
        parts.append(
            "The star marks the reference operating point "
            f"({short_value(x.name, ref_xy[0])}, {short_value(y.name, ref_xy[1])})."
        )
    elif x.name in ref and y.name in ref:
        parts.append(
            "The reference operating point "
            f"({short_value(x.name, ref[x.name])}, {short_value(y.name, ref[y.name])}) "
            "lies outside the map."
        )
    if x.log or y.log:
        parts.append("Logarithmic axes where the values are log-spaced.")
    described = plan.describe()
    if described:
        parts.append(described)
    return " ".join(parts)
