"""How long a study's remaining runs will take, and an order that lets it be known early.

A run's expected cost is its simulated time times the wall seconds per simulated second
of its *configuration* (element count, integrator, top-drive controller, contact law),
learned from the runs of that configuration that have finished; a configuration none of
whose runs has finished takes the rate of all finished runs. The wall time left is the
expected cost of the runs not finished over the parallelism: the number of workers when
the caller knows it, else the finished runs' cost over the wall time they took.

A rate learned from the first runs of a study is only as good as those runs are a
sample of the rest. A grid lists its runs axis by axis, so the first quarter of
``controllers`` holds only its ε = 2 rad/s runs, five times cheaper than the ε =
0.5 rad/s ones. :func:`spread_order` runs a study in a golden-ratio order of its runs'
positions instead: after any share of the runs, about that share of every value of every
axis has finished (an interrupted study also leaves a coarse picture of the whole map).
The runner spreads studies of at least :data:`SPREAD_MIN_RUNS` runs to compute, unless
``--fail-fast`` asks to stop at the first failing run of the file.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterable, Sequence
from typing import Protocol, TypeVar

from pipeline.model.parameters import ModelParams
from pipeline.study.types import RunSpec

T = TypeVar("T")

#: Studies with fewer runs to compute keep their file's order: they end before an ETA
#: matters, and the order of the file is the easier one to follow.
SPREAD_MIN_RUNS = 100

#: The golden ratio's fractional part: its multiples modulo 1 are the most evenly spread.
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


class Finished(Protocol):
    """What a finished run tells the estimate: its id and its wall time in a worker."""

    @property
    def run_id(self) -> str: ...

    @property
    def elapsed_s(self) -> float: ...


def configuration(params: ModelParams) -> Hashable:
    """The parameters a run's cost per simulated second depends on most, as one key."""
    return (
        params.string.n_elements,
        params.simulation.method,
        params.top_drive.controller,
        params.bit.contact,
    )


def spread_order(items: Sequence[T]) -> list[T]:
    """``items`` ordered by the fractional part of their position times the golden ratio.

    Every prefix of the result is spread evenly over ``items`` both ways a study's runs
    are laid out: the first ``k`` of ``n`` hold about ``k / n`` of every block of
    consecutive items (an outer axis's values) and of every residue class of positions
    (an inner axis's values), which a bit-reversed order would not give.
    ``spread_order(range(5))`` is ``[0, 2, 4, 1, 3]``.
    """
    return [items[p] for p in sorted(range(len(items)), key=lambda p: (p * GOLDEN) % 1.0)]


class CostModel:
    """The expected wall time of a study's runs not finished yet, learned as runs finish."""

    def __init__(self, runs: Iterable[RunSpec] = ()) -> None:
        self._pending: dict[str, tuple[Hashable, float]] = {
            run.run_id: (configuration(run.params), float(run.params.simulation.duration_s))
            for run in runs
        }
        self._cost_s: dict[Hashable, float] = {}  #: wall seconds of the finished runs
        self._simulated_s: dict[Hashable, float] = {}  #: their simulated seconds
        self.finished_cost_s = 0.0  #: wall seconds the finished runs took in their workers

    @property
    def pending(self) -> int:
        """Runs given at the start that have not finished yet."""
        return len(self._pending)

    def finish(self, records: Iterable[Finished]) -> None:
        """Learn from finished runs (ids not given at the start are ignored)."""
        for record in records:
            known = self._pending.pop(record.run_id, None)
            if known is None:
                continue
            key, simulated_s = known
            elapsed_s = max(0.0, float(record.elapsed_s))
            self._cost_s[key] = self._cost_s.get(key, 0.0) + elapsed_s
            self._simulated_s[key] = self._simulated_s.get(key, 0.0) + simulated_s
            self.finished_cost_s += elapsed_s

    def remaining_cost_s(self) -> float:
        """Expected worker wall seconds of the pending runs; NaN before any has finished."""
        total_simulated = sum(self._simulated_s.values())
        if total_simulated <= 0:
            return 0.0 if not self._pending else math.nan
        overall = sum(self._cost_s.values()) / total_simulated
        rates = {key: self._cost_s[key] / s for key, s in self._simulated_s.items() if s > 0}
        return sum(simulated * rates.get(key, overall) for key, simulated in self._pending.values())

    def eta_s(self, wall_elapsed_s: float, workers: int | None = None) -> float:
        """Wall seconds left: the remaining cost over ``workers`` (else the parallelism seen)."""
        remaining = self.remaining_cost_s()
        if remaining != remaining or remaining == 0.0:
            return remaining
        if workers:
            parallel = float(workers)
        elif wall_elapsed_s > 0 and self.finished_cost_s > 0:
            parallel = self.finished_cost_s / wall_elapsed_s
        else:
            return math.nan
        return remaining / max(parallel, 1e-9)
