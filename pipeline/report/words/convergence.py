"""Mesh convergence: from how many elements each result stays near the finest mesh's.

A study with the element count among its axes asks how many elements its results
need. For each of a few metrics, each combination of the other axes gives the
smallest count from which every finer mesh of the study stays within
:data:`TOLERANCE` of the finest; the findings name the worst over those
combinations, and how far the reference mesh lies from the finest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pipeline.report.data.results import StudyData, reference_point
from pipeline.report.words.labels import and_list, format_number, lower_first, pretty_name

AXIS = "string.n_elements"
#: What "converged" means: within this share of the finest mesh's value.
TOLERANCE = 0.01
#: The results whose convergence the findings report (those a study has).
METRICS = (
    "rop_mean_m_h",
    "stick_slip_severity",
    "oscillation_period_s",
    "bit_rpm_max",
    "wob_std_kn",
)


@dataclass(frozen=True)
class Converged:
    """One metric's convergence over every combination of the other axes."""

    metric: str
    from_elements: int | None  #: smallest count from which all finer stay close; None: never
    reference_error: float  #: worst relative deviation at the reference count (NaN: not run)


def mesh_convergence(data: StudyData) -> tuple[int, int, list[Converged]]:
    """``(finest count, reference count, per metric)``; an empty list without the axis."""
    ok = data.ok
    counts = sorted(int(n) for n in data.axes.get(AXIS, ()))
    if len(counts) < 3 or ok.empty:
        return 0, 0, []
    finest, reference = counts[-1], int(reference_point()[AXIS])
    others = [a for a in data.axes if a != AXIS and a in ok.columns]
    groups = list(ok.groupby(others, sort=False, dropna=False)) if others else [((), ok)]
    found = []
    for metric in METRICS:
        if metric not in ok.columns:
            continue
        starts: list[int | None] = []
        errors = []
        for _, runs in groups:
            by_count = (
                runs.assign(n=runs[AXIS].astype(int))
                .groupby("n")[metric]
                .mean()
                .astype(float)
                .sort_index()
            )
            if finest not in by_count.index or not np.isfinite(by_count[finest]):
                continue
            deviation = _relative(by_count, float(by_count[finest]))
            starts.append(_converged_from(deviation))
            if reference in deviation.index:
                errors.append(float(deviation[reference]))
        if not starts:
            continue
        never = any(s is None for s in starts)
        worst = None if never else max(s for s in starts if s is not None)
        error = max(errors) if errors else float("nan")
        found.append(Converged(metric, worst, error))
    return finest, reference, found


def _relative(values: pd.Series, finest: float) -> pd.Series:
    """``|v − finest| / |finest|`` (the absolute difference where the finest value is 0)."""
    scale = abs(finest) if finest != 0 else 1.0
    return (values - finest).abs() / scale


def _converged_from(deviation: pd.Series) -> int | None:
    """The smallest count from which every finer count deviates at most :data:`TOLERANCE`."""
    start = None
    for count, value in zip(deviation.index[::-1], deviation.to_numpy()[::-1], strict=True):
        if not (np.isfinite(value) and value <= TOLERANCE):
            break
        start = int(count)
    return start


def convergence_sentence(data: StudyData) -> str:
    """The findings' line on mesh convergence ("" for a study without the element axis)."""
    finest, reference, found = mesh_convergence(data)
    if not found:
        return ""
    parts = [
        f"{c.from_elements} for {lower_first(pretty_name(c.metric))}"
        if c.from_elements is not None
        else f"none coarser for {lower_first(pretty_name(c.metric))}"
        for c in found
    ]
    listed = and_list(parts)
    text = (
        f"Mesh convergence: within {format_number(100 * TOLERANCE)} % of the finest mesh's "
        f"value ({finest} elements) at every element count from {listed}, the worst case "
        "over the study's other axes."
    )
    at_reference = [c for c in found if np.isfinite(c.reference_error)]
    if at_reference:
        worst = max(at_reference, key=lambda c: c.reference_error)
        text += (
            f" At the reference {reference} elements the largest deviation is "
            f"{format_number(100 * worst.reference_error, 2)} % "
            f"({lower_first(pretty_name(worst.metric))})."
        )
    return text
