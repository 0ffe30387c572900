"""The end-of-study check that enough runs settled in their analysis window."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from pipeline.study.types import RunSpec

#: A study warns when more than this share of its finished runs is unsettled.
MAX_UNSETTLED_SHARE = 0.10


def count_unsettled(stored: Any) -> tuple[int, int]:
    """``(unsettled, finished)`` among the ok rows of a summary table (pandas DataFrame).

    A run counts as unsettled when its ``settled`` flag is false; a row without the
    flag (a stand-in simulation that does not compute it) does not count.
    """
    ok = stored[stored["status"] == "ok"]
    if "settled" not in ok.columns:
        return 0, len(ok)
    unsettled = int(sum(1 for value in ok["settled"] if value is False or value is np.False_))
    return unsettled, len(ok)


def unsettled_warning(name: str, stored: Any, runs: Sequence[RunSpec]) -> str | None:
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
