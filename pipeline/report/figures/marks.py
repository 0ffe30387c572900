"""Marks on frequency axes: natural frequencies of the string and the stick-slip frequency.

Where the excitation frequency is swept, resonance with an axial or torsional
mode, or with the stick-slip limit cycle itself, is what a reader looks for.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from pipeline.report.data.choices import reference_distance
from pipeline.report.data.results import StudyData
from pipeline.report.figures.style import REFERENCE_COLOUR
from pipeline.report.words.labels import format_number, unit_of

#: Line styles of the marks: axial modes, torsional modes, stick-slip.
MARK_STYLES: dict[str, Any] = {"axial": "--", "torsional": "-.", "stick-slip": ":"}


def is_frequency_axis(name: str) -> bool:
    """An angular-frequency parameter (the excitation frequency): natural frequencies apply."""
    return "frequency" in name and unit_of(name) == "rad/s"


def stick_slip_frequency(data: StudyData) -> tuple[float, str] | None:
    """(ω = 2π/T [rad/s], run id) of the unexcited run nearest the reference, if it oscillates.

    T is that run's ``oscillation_period_s``; runs with axial excitation are left out,
    since the excitation would set the period.
    """
    ok = data.ok
    if "oscillation_period_s" not in ok.columns or ok.empty:
        return None
    if "excitation.amplitude_kn" in ok.columns:
        ok = ok[ok["excitation.amplitude_kn"] == 0]
    ok = ok[np.isfinite(ok["oscillation_period_s"].to_numpy(dtype=float))]
    if ok.empty:
        return None
    nearest = ok.iloc[int(np.argmin(reference_distance(data, ok)))]
    period = float(nearest["oscillation_period_s"])
    return (2.0 * math.pi / period, str(nearest["run_id"])) if period > 0 else None


#: A natural frequency this share of the axis' span beyond its end is marked too (the axis
#: reaches out to it): the axial mode that makes the bit bounce may lie just past a sweep.
MARK_REACH = 0.25


def frequency_marks(data: StudyData, lo: float, hi: float) -> list[tuple[str, float, str]]:
    """(kind, ω [rad/s], legend label) of every mark within ``[lo, hi]``, and of the natural
    frequencies up to :data:`MARK_REACH` of the span beyond ``hi`` (see :func:`reach`)."""
    marks: list[tuple[str, float, str]] = []
    far = hi + MARK_REACH * (hi - lo)
    for kind in ("axial", "torsional"):
        for n, w in enumerate(data.natural_frequencies.get(kind, ()), start=1):
            if lo <= w <= far:
                marks.append((kind, float(w), f"{kind} mode {n}: {format_number(w, 3)} rad/s"))
    found = stick_slip_frequency(data)
    if found is not None and lo <= found[0] <= hi:
        w = found[0]
        marks.append(("stick-slip", w, f"stick-slip at the reference: {format_number(w, 3)} rad/s"))
    return marks


def reach(hi: float, lo: float, marks: list[tuple[str, float, str]]) -> float:
    """The end an axis ending at ``hi`` needs so every mark is inside, with a margin."""
    beyond = [w for _kind, w, _label in marks if w > hi]
    return max(beyond) + 0.03 * (max(beyond) - lo) if beyond else hi


def draw_marks(axes: list[Axes], marks: list[tuple[str, float, str]]) -> None:
    for ax in axes:
        for kind, w, label in marks:
            ax.axvline(w, color=REFERENCE_COLOUR, ls=MARK_STYLES[kind], lw=1.2, label=label,
                       zorder=1)  # fmt: skip


def marks_caption(data: StudyData, marks: list[tuple[str, float, str]], hi: float) -> str:
    """What the marks are, and the lowest modes beyond the axis' end ``hi``."""
    beyond = [
        f"{kind} mode 1 ({format_number(w[0], 3)} rad/s)"
        for kind, w in data.natural_frequencies.items()
        if len(w) and w[0] > hi and not any(m[1] == float(w[0]) for m in marks)
    ]
    after = f" Beyond the axis: {', '.join(beyond)}." if beyond else ""
    if not marks:
        return after.strip()
    words = "; ".join(label for _, _, label in marks)
    text = f"Vertical lines: {words}."
    found = stick_slip_frequency(data)
    if found is not None and any(kind == "stick-slip" for kind, _, _ in marks):
        text += f" The stick-slip frequency is 2π over the oscillation period of run {found[1]}."
    if any(kind != "stick-slip" for kind, _, _ in marks):
        text += " Natural frequencies: continuous string at the reference point."
    past = [label.split(":")[0] for _kind, w, label in marks if w > hi]
    if past:
        text += (
            f" The frequency axis reaches past the last run ({format_number(hi, 3)} rad/s) "
            f"to show {', '.join(past)}."
        )
    return text + after
