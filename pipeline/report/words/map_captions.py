"""What a stability map's caption says: the colour, its scale, the lines, the hatching and
the reference point, from what the drawing of its panels recorded (:class:`MapDrawn`)."""

from __future__ import annotations

from typing import Any

from pipeline.report.data.choices import PanelPlan
from pipeline.report.data.map_grid import DOUBTS, MapAxis
from pipeline.report.data.regimes import regime_order
from pipeline.report.data.results import StudyData
from pipeline.report.figures.marks import marks_caption
from pipeline.report.words.labels import (
    counted,
    format_number,
    lower_first,
    one_or_many,
    pretty_name,
    short_value,
)


class MapDrawn:
    """What the panels of one map ended up showing (for legend and caption)."""

    def __init__(self) -> None:
        self.transitions: set[tuple[str, str]] = set()
        self.failed = False
        self.contour_levels: list[float] = []
        self.clipped: str = "neither"
        self.range: tuple[float, float] | None = None
        self.beyond = 0  #: runs whose value lies beyond the colour scale
        self.fitted_to_valid = False  #: the scale spans the valid runs (others may lie beyond)
        self.marks: list[tuple[str, float, str]] = []
        self.doubts: set[int] = set()


def map_caption(
    data: StudyData,
    metric: str,
    plan: PanelPlan,
    grid: bool,
    drawn: MapDrawn,
    ref_xy: tuple[float, float] | None,
    x: MapAxis,
    y: MapAxis,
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
    if drawn.range is not None and drawn.clipped != "neither":
        lo, hi = drawn.range
        fitted = " (fitted to the valid runs)" if drawn.fitted_to_valid else ""
        parts.append(
            f"The colour scale spans {format_number(lo, 3)}–{format_number(hi, 3)}{fitted}; "
            f"the {counted(drawn.beyond, 'run')} beyond it (arrow on the colour bar) "
            f"{one_or_many(drawn.beyond, 'takes', 'take')} the end colour."
        )
    if drawn.contour_levels:
        levels = ", ".join(format_number(v, 3) for v in drawn.contour_levels)
        parts.append(f"Dashed lines: severity {levels}.")
    if drawn.transitions:
        meets = ", ".join(f"{a} | {b}" for a, b in sorted(drawn.transitions, key=pair_order))
        parts.append(f"Black-and-white lines separate runs of different regime ({meets}).")
    else:
        parts.append("Every finished run on the map has the same regime, so no boundary is drawn.")
    if drawn.marks:
        parts.append(marks_caption(data, drawn.marks, float(x.centres.max())))
    if drawn.doubts:
        kinds = ", ".join(DOUBTS[k][3] for k in sorted(drawn.doubts))
        parts.append(
            f"Hatched cells hold finished runs whose numbers are in doubt ({kinds}); "
            "they are drawn but never ranked best."
        )
    if drawn.failed:
        parts.append("Hatched grey cells or crosses mark failed runs.")
    if ref_xy is not None:
        parts.append(
            "The star marks the reference operating point "
            f"({short_value(x.name, ref_xy[0])}, {short_value(y.name, ref_xy[1])})."
        )
    elif (row := unexcited_reference(x, y, ref)) is not None:
        parts.append(row)
    elif x.name in ref and y.name in ref:
        parts.append(
            "The reference operating point "
            f"({short_value(x.name, ref[x.name])}, {short_value(y.name, ref[y.name])}) "
            "lies outside the map."
        )
    for axis in (x, y):
        if axis.scale.nonlinear:
            parts.append(f"{pretty_name(axis.name)} axis: {axis.scale.describe()}.")
    described = plan.describe()
    if described:
        parts.append(described)
    return " ".join(parts)


def pair_order(pair: tuple[str, str]) -> tuple[int, int]:
    order = regime_order()
    return (order.index(pair[0]), order.index(pair[1]))


#: The excitation's amplitude and frequency axes: at zero amplitude the frequency plays no part.
AMPLITUDE_AXIS = "excitation.amplitude_kn"
FREQUENCY_AXIS = "excitation.frequency_rad_s"


def unexcited_reference(x: MapAxis, y: MapAxis, ref: dict[str, Any]) -> str | None:
    """Caption words when the map's zero-amplitude row (or column) is the reference itself.

    The reference runs without excitation; on an amplitude × frequency map every cell
    at zero amplitude is that same operating point, whatever its frequency.
    """
    names = {x.name: x, y.name: y}
    if set(names) != {AMPLITUDE_AXIS, FREQUENCY_AXIS} or ref.get(AMPLITUDE_AXIS) != 0:
        return None
    amplitude = names[AMPLITUDE_AXIS]
    if amplitude.categorical or not any(float(v) == 0.0 for v in amplitude.values):
        return None
    line = "row" if amplitude is y else "column"
    zero = short_value(AMPLITUDE_AXIS, 0.0)
    return (
        f"The {pretty_name(AMPLITUDE_AXIS)} = {zero} {line} is the reference operating point: "
        "without excitation the frequency plays no part."
    )
