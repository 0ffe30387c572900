"""The end-of-study check that enough runs settled in their analysis window."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from pipeline.study.run import RunSpec

#: A study warns when more than this share of its finished runs is unsettled.
MAX_UNSETTLED_SHARE = 0.10


def count_unsettled(stored: Sequence[tuple[str, object]]) -> tuple[int, int]:
    """``(unsettled, finished)`` among stored runs given as ``(status, settled)`` pairs.

    A finished (``ok``) run counts as unsettled when its ``settled`` flag is false; a
    run without the flag (None: a stand-in simulation that does not compute it) does not.
    """
    ok = [settled for status, settled in stored if status == "ok"]
    return sum(1 for settled in ok if settled is False), len(ok)


def unsettled_warning(
    name: str, stored: Sequence[tuple[str, object]], runs: Sequence[RunSpec]
) -> str | None:
    """The warning for a study whose share of unsettled runs exceeds :data:`MAX_UNSETTLED_SHARE`.

    It names the fix: a longer ``simulation.duration_s`` (twice the longest of
    the study's), or ``metrics.window: auto``. None when the share is acceptable.
    """
    unsettled, finished = count_unsettled(stored)
    if finished == 0 or unsettled <= MAX_UNSETTLED_SHARE * finished:
        return None
    longest_s = max(run.params.simulation.duration_s for run in runs)
    min_cycles = max(run.params.metrics.min_cycles for run in runs)
    return (
        f"[{name}] warning: {unsettled} of {finished} finished runs "
        f"({100.0 * unsettled / finished:.0f} %) did not settle in their analysis window "
        f"(fewer than {min_cycles:g} whole cycles, or still drifting), so they are flagged "
        f"valid = false; lengthen the runs (e.g. simulation.duration_s: {2 * longest_s:g}) "
        "or let the window start where the transient ends (metrics.window: auto)"
    )


def _ceil_to(value: float, step: float) -> float:
    return float(math.ceil(value / step) * step)


def run_warnings(params: Any, metrics: Mapping[str, Any]) -> list[str]:
    """Why one run's numbers cannot be believed, each with what to change (``pipeline
    simulate`` prints them as a study does): not settled (too few cycles in the window, or
    still drifting), bit bounce on a locked bit, a stalled bit. [] for a valid run."""
    words: list[str] = []
    m = params.metrics
    duration = float(params.simulation.duration_s)
    start = float(metrics.get("analysis_start_s", math.nan))
    window = duration - start if math.isfinite(start) else math.nan
    cycles = float(metrics.get("cycles_in_window", math.nan))
    period = float(metrics.get("oscillation_period_s", math.nan))
    drift = float(metrics.get("settle_drift", math.nan))
    if metrics.get("settled") is False:
        if math.isfinite(cycles) and cycles < m.min_cycles and math.isfinite(period):
            # The window needs min_cycles whole periods and one more for the phase; it
            # starts at the later of window_start_s and window_start_fraction of the run.
            need = (m.min_cycles + 1) * period
            longer = max(m.window_start_s + need, need / (1.0 - m.window_start_fraction))
            words.append(
                f"not settled: the analysis window ({window:.0f} s from {start:.0f} s) holds "
                f"{cycles:.1f} cycles of the {period:.1f}-s oscillation, fewer than "
                f"metrics.min_cycles = {m.min_cycles:g}; lengthen the run, e.g. --set "
                f"simulation.duration_s={_ceil_to(max(longer, duration * 1.5), 50):g}"
            )
        elif math.isfinite(drift) and drift > m.settle_tolerance:
            twice = _ceil_to(2 * duration, 50)
            words.append(
                f"not settled: the window's cycles still drift by {100 * drift:.1f} % "
                f"(more than metrics.settle_tolerance = {100 * m.settle_tolerance:g} %); "
                f"lengthen the run (e.g. --set simulation.duration_s={twice:g}) "
                "or start the window where the transient ends (--set metrics.window=auto)"
            )
        else:
            words.append(
                "not settled in the analysis window; lengthen the run (e.g. --set "
                f"simulation.duration_s={_ceil_to(2 * duration, 50):g})"
            )
    if metrics.get("bit_bounce") is True and metrics.get("valid") is False:
        low = float(metrics.get("wob_min_kn", math.nan))
        words.append(
            f"bit bounce: the WOB falls to {low:.3g} kN while the bit is held on the rock, "
            "which the model cannot follow; lower the excitation amplitude or raise the WOB, "
            "or let the bit leave the rock (--set bit.contact=unilateral)"
        )
    if metrics.get("stalled") is True:
        ratio = float(metrics.get("bit_speed_ratio", math.nan))
        words.append(
            f"stalled: the mean bit speed is {100 * ratio:.0f} % of the target (below "
            f"metrics.stall_ratio = {m.stall_ratio:g}); lower the WOB or raise the target speed"
        )
    if metrics.get("valid") is False and not words:
        words.append("not valid: its numbers are in doubt")
    return words
