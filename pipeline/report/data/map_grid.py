"""Where a study's runs sit on a map: its two axes and their cells, one metric's value per
cell, the reference point's place, and which runs' numbers are in doubt.

Shared by the stability maps (:mod:`pipeline.report.figures.maps`), their captions
(:mod:`pipeline.report.words.map_captions`), the difference maps of ``pipeline compare``
(:mod:`pipeline.report.documents.compare`) and the sweeps' tick labels.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes

from pipeline.report.data.regimes import regime_codes
from pipeline.report.figures.scales import AxisScale, tick_values
from pipeline.report.words.labels import axis_label, format_number


class MapAxis:
    """Positions of one map axis: numeric values, or categories placed at 0, 1, 2, ..."""

    def __init__(self, name: str, values: Sequence[Any]) -> None:
        self.name = name
        self.values = list(values)
        self.categorical = not all(isinstance(v, int | float | np.number) for v in self.values)
        self.scale = AxisScale("linear") if self.categorical else AxisScale.of(self.values)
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
        return self.scale.edges(self.centres)

    def style(self, ax: Axes, which: str, max_ticks: int) -> None:
        set_ticks = ax.set_xticks if which == "x" else ax.set_yticks
        set_label = ax.set_xlabel if which == "x" else ax.set_ylabel
        self.scale.apply(ax, which)
        if self.scale.nonlinear or self.categorical or len(self.values) <= 12:
            # Ticks at the run values, every k-th one so labels never crowd.
            picked = tick_values(self.values, max_ticks)
            set_ticks(self.centres[picked], [tick_label(self.values[i]) for i in picked])
        set_label(axis_label(self.name))


def tick_label(value: Any) -> str:
    """Three significant figures, without an exponent below a million (3162 → 3160)."""
    text = format_number(value, 3)
    if "e+" in text and abs(float(value)) < 1e6:
        return str(int(float(text)))
    return text


def is_grid(frame: pd.DataFrame, x: MapAxis, y: MapAxis) -> bool:
    """Values on a (mostly filled) lattice are drawn as cells, scattered ones as points."""
    n_points = len(frame[[x.name, y.name]].drop_duplicates())
    return len(x.values) * len(y.values) <= max(4 * n_points, 16)


def reference_position(ref: dict[str, Any], x: MapAxis, y: MapAxis) -> tuple[float, float] | None:
    if x.categorical or y.categorical or x.name not in ref or y.name not in ref:
        return None
    xr, yr = float(ref[x.name]), float(ref[y.name])
    inside = x.centres.min() <= xr <= x.centres.max() and y.centres.min() <= yr <= y.centres.max()
    return (xr, yr) if inside else None


def metric_values(frame: pd.DataFrame, metric: str) -> pd.Series:
    if metric == "regime":
        return regime_codes(frame["regime"])
    return pd.to_numeric(frame[metric], errors="coerce")


def cell_table(
    sub: pd.DataFrame, values: pd.Series, x: MapAxis, y: MapAxis, how: str
) -> np.ndarray:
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


#: Finished runs whose numbers are in doubt, hatched over their cell: (flag column, value
#: that marks doubt, hatch, legend label), first match wins.
DOUBTS = (
    ("bit_bounce", True, "////", "bit bounce (not valid)"),
    ("settled", False, "....", "not settled (not valid)"),
    ("stalled", True, "\\\\\\\\", "stalled"),
)


def doubts_of(runs: pd.DataFrame) -> pd.Series:
    """Index into :data:`DOUBTS` of each run's first doubt (float; NaN for none).

    A bit that may leave the rock (``bit.contact: unilateral``) bounces within the
    model: its bit bounce is no doubt.
    """
    doubts = pd.Series(np.nan, index=runs.index)
    for k, (column, value, _hatch, _label) in enumerate(DOUBTS):
        if column not in runs.columns:
            continue
        flag = runs[column]
        present = flag.notna()
        hit = present & (flag.where(present, not value).astype(bool) == value)
        if column == "bit_bounce" and "bit.contact" in runs.columns:
            hit &= runs["bit.contact"] != "unilateral"
        doubts[hit & doubts.isna()] = float(k)
    return doubts
