"""Where each regime occurs over a study's swept axes, the whole map and not one slice.

The findings' sentences along each axis slice through the reference point; a regime
that lives away from that slice (``freq_sweep``'s bit bounce at high frequency and
large amplitude) would go unsaid. :func:`regime_regions` describes every regime of the
finished runs over the two swept axes of a grid: for each run of consecutive values of
one axis (the *rows*), the stretches of the other (the *spans*) where the regime
holds, with the orientation that needs fewer rows. The most common regime is said to
hold in every other finished run. A region that takes more than :data:`MAX_ROWS` rows, a study
of three or more swept axes, or a design that is not a grid of one finished run per
cell get the extent instead: the lowest and highest value of each swept axis where
the regime occurs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pandas as pd

from pipeline.report.data.choices import axis_values, sweep_axes
from pipeline.report.data.regimes import by_rank
from pipeline.report.data.results import StudyData
from pipeline.report.words.labels import and_list, counted, format_number, short_value, symbol

#: Rows a region may take before only its extent is given.
MAX_ROWS = 6


@dataclass(frozen=True)
class Row:
    """Consecutive values ``low``–``high`` of the row axis sharing the same ``spans``."""

    low: Any
    high: Any
    spans: tuple[tuple[Any, Any], ...]  #: (first, last) of consecutive values of the span axis


@dataclass(frozen=True)
class RegimeRegion:
    """Where ``regime`` holds: rows over two axes, or only the extent of every swept axis."""

    regime: str
    n_runs: int
    extent: dict[str, tuple[Any, Any]]  #: swept axis → (lowest, highest) value where it holds
    span_axis: str | None = None  #: None when only the extent is given
    row_axis: str | None = None
    rows: tuple[Row, ...] = ()
    rest: bool = False  #: the most common regime: said to hold in every other run

    def sentence(self) -> str:
        """The region in words: ``bit-bounce (13 runs): ω_ex = 1.35–1.5 rad/s at …``."""
        head = f"{self.regime.capitalize()} ({counted(self.n_runs, 'run')})"
        if self.rest:
            return f"{head} in every other finished run."
        if self.span_axis is None or self.row_axis is None:
            where = " and ".join(
                f"{symbol(a)} = {_range(a, lo, hi)}" for a, (lo, hi) in self.extent.items()
            )
            return f"{head} only within {where}."
        parts = []
        for number, row in enumerate(self.rows):
            spans = and_list([_range(self.span_axis, lo, hi) for lo, hi in row.spans])
            name = f"{symbol(self.span_axis)} = " if number == 0 else ""
            rows = _range(self.row_axis, row.low, row.high)
            parts.append(f"{name}{spans} at {symbol(self.row_axis)} = {rows}")
        return f"{head}: {'; '.join(parts)}."


def _range(axis: str, low: Any, high: Any) -> str:
    """``1.35–1.5 rad/s``, or ``25 kN`` when ``low == high``."""
    if low == high:
        return short_value(axis, low)
    return f"{format_number(low)}–{short_value(axis, high)}"


def _stretches(values: list[Any], member: set[Any]) -> tuple[tuple[Any, Any], ...]:
    """(first, last) of each run of consecutive ``values`` that are in ``member``."""
    found: list[list[Any]] = []
    previous_in = False
    for value in values:
        if value in member:
            if previous_in:
                found[-1][1] = value
            else:
                found.append([value, value])
        previous_in = value in member
    return tuple((lo, hi) for lo, hi in found)


def _rows(cells: pd.DataFrame, span: str, row: str, values: dict[str, list[Any]]) -> list[Row]:
    """The rows of a regime's ``cells`` (its runs' span and row values), merged while equal."""
    rows: list[Row] = []
    previous: tuple[tuple[Any, Any], ...] | None = None
    for value in values[row]:
        spans = _stretches(values[span], set(cells.loc[cells[row] == value, span]))
        if spans and spans == previous:
            rows[-1] = Row(rows[-1].low, value, spans)
        elif spans:
            rows.append(Row(value, value, spans))
        previous = spans
    return rows


def _is_grid(ok: pd.DataFrame, axes: list[str]) -> bool:
    """At most one finished run in each cell of ``axes`` (no other axis varies with them)."""
    return not ok.duplicated(subset=axes).any()


def regime_regions(data: StudyData) -> tuple[RegimeRegion, ...]:
    """Where each regime of the finished runs occurs, mildest first, the most common last
    (it holds in every other run; see the module doc).

    Empty for fewer than two regimes or fewer than two swept axes (a single swept axis
    is said in full by the sentence along it).
    """
    axes = sweep_axes(data)
    ok = data.ok
    if len(axes) < 2 or "regime" not in ok.columns or ok.empty:
        return ()
    ok = ok.loc[ok["regime"].map(lambda r: isinstance(r, str)).astype(bool)]
    counts = ok["regime"].value_counts()
    if len(counts) < 2:
        return ()
    order = by_rank(counts.index)
    most = max(order, key=lambda r: (int(counts[r]), -order.index(r)))
    values = {a: axis_values(data, a) for a in axes}
    grid = len(axes) == 2 and _is_grid(ok, axes)
    regions = []
    for regime in [*(r for r in order if r != most), most]:
        cells = ok[ok["regime"] == regime]
        extent = {a: (min(cells[a]), max(cells[a])) for a in axes}
        n_runs = int(counts[regime])
        if regime == most:
            regions.append(RegimeRegion(str(regime), n_runs, extent, rest=True))
            continue
        best: tuple[str, str, list[Row]] | None = None
        if grid:
            for span, row in ((axes[0], axes[1]), (axes[1], axes[0])):
                rows = _rows(cells, span, row, values)
                if best is None or len(rows) < len(best[2]):
                    best = (span, row, rows)
        if best is None or len(best[2]) > MAX_ROWS:
            regions.append(RegimeRegion(str(regime), n_runs, extent))
        else:
            span, row, rows = best
            regions.append(RegimeRegion(str(regime), n_runs, extent, span, row, tuple(rows)))
    return tuple(regions)
