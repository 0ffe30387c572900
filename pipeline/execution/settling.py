"""The end-of-study check that enough runs settled in their analysis window."""

from __future__ import annotations

from collections.abc import Sequence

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
