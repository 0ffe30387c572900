"""Progress of a study on stderr: a tqdm bar on a terminal of known width, plain lines otherwise.

The ETA comes from the remaining runs' expected cost when the runs are given
(:class:`~pipeline.execution.eta.CostModel`), else from the runs per second so far.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from typing import TextIO

from pipeline.execution.eta import CostModel, Finished
from pipeline.study.types import RunSpec

#: Plain-line mode prints when another tenth of the runs is done or this long has passed.
PLAIN_INTERVAL_S = 30.0


def _eta_text(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):  # NaN or inf: no rate yet
        return "?"
    seconds = round(seconds)
    if seconds < 60:
        return f"{seconds} s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {seconds:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


def terminal_columns(stream: TextIO) -> int:
    """The width of the terminal ``stream`` writes to; 0 when it is none or its width is unknown.

    A terminal of unknown width (a pseudo-terminal sized 0 x 0, as some CI runners and
    ``script`` give) gets plain lines: a tqdm bar there prints nothing at all.
    """
    try:
        if not stream.isatty():
            return 0
        columns = os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, OSError, ValueError):
        return 0
    if columns <= 0:
        try:
            columns = int(os.environ.get("COLUMNS", "0"))
        except ValueError:
            columns = 0
    return max(columns, 0)


class Progress:
    """Reports ``done/total`` runs, failures, rate and ETA of one study invocation.

    ``done`` counts the runs already stored before this invocation (``initial``) too;
    the rate and ETA use only the runs computed now. Given ``runs`` (those left to
    compute), the ETA is their expected cost, learned per configuration from the
    records passed to :meth:`update`; ``workers``, once the caller knows it, turns that
    cost into wall time. ``clock`` is for tests.
    """

    def __init__(
        self,
        name: str,
        total: int,
        initial: int = 0,
        *,
        enabled: bool = True,
        stream: TextIO | None = None,
        runs: Sequence[RunSpec] = (),
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.name = name
        self.total = total
        self.initial = initial
        self.done = initial
        self.failed = 0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.workers: int | None = None  #: worker processes, once the caller knows them
        self._clock = clock
        self._costs = CostModel(runs) if runs else None
        self._started = clock()
        self._last_line_time = self._started
        self._next_tenth = self._tenth_after(initial)
        self._bar = None
        columns = terminal_columns(self.stream) if enabled else 0
        if columns:
            from tqdm import tqdm

            self._bar = tqdm(
                total=total,
                initial=initial,
                desc=name,
                unit="run",
                file=self.stream,
                ncols=columns,
                bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}, {rate_fmt}{postfix}]",
            )
            self._bar.set_postfix_str(self._postfix(), refresh=False)

    def _tenth_after(self, done: int) -> int:
        step = max(1, self.total // 10)
        return (done // step + 1) * step

    @property
    def rate_runs_s(self) -> float:
        elapsed = self._clock() - self._started
        computed = self.done - self.initial
        return computed / elapsed if elapsed > 0 and computed > 0 else float("nan")

    def eta_s(self) -> float:
        """Wall seconds left (NaN before anything is known)."""
        if self.done >= self.total:
            return 0.0
        if self._costs is not None:
            eta = self._costs.eta_s(self._clock() - self._started, self.workers)
            if eta == eta:
                return eta
        rate = self.rate_runs_s
        return (self.total - self.done) / rate if rate == rate else float("nan")

    def line(self) -> str:
        """The plain line: ``[freq_sweep] 60/120 runs, 0 failed, 41.2 runs/s, ETA 1 s``."""
        rate = self.rate_runs_s
        rate_text = f"{rate:.1f}" if rate == rate else "?"
        return (
            f"[{self.name}] {self.done}/{self.total} runs, {self.failed} failed, "
            f"{rate_text} runs/s, ETA {_eta_text(self.eta_s())}"
        )

    def _postfix(self) -> str:
        return f"{self.failed} failed, ETA {_eta_text(self.eta_s())}"

    def update(self, n_done: int, n_failed: int, records: Iterable[Finished] = ()) -> None:
        """Count ``n_done`` more finished runs, ``n_failed`` of them failed; ``records`` (the
        finished runs' ids and wall times) teach the ETA their configurations' cost."""
        self.done += n_done
        self.failed += n_failed
        if self._costs is not None:
            self._costs.finish(records)
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix_str(self._postfix(), refresh=False)
            self._bar.update(n_done)
            return
        now = self._clock()
        if self.done >= self._next_tenth or now - self._last_line_time >= PLAIN_INTERVAL_S:
            print(self.line(), file=self.stream, flush=True)
            self._last_line_time = now
            self._next_tenth = self._tenth_after(self.done)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
