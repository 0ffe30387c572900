"""Progress of a study on stderr: a tqdm bar on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import TextIO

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


class Progress:
    """Reports ``done/total`` runs, failures, rate and ETA of one study invocation.

    ``done`` counts the runs already stored before this invocation (``initial``) too;
    the rate and ETA use only the runs computed now.
    """

    def __init__(
        self,
        name: str,
        total: int,
        initial: int = 0,
        *,
        enabled: bool = True,
        stream: TextIO | None = None,
    ) -> None:
        self.name = name
        self.total = total
        self.initial = initial
        self.done = initial
        self.failed = 0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self._started = time.perf_counter()
        self._last_line_time = self._started
        self._next_tenth = self._tenth_after(initial)
        self._bar = None
        if enabled and getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self._bar = tqdm(
                total=total,
                initial=initial,
                desc=name,
                unit="run",
                file=self.stream,
                dynamic_ncols=True,
            )
            self._bar.set_postfix(failed=0)

    def _tenth_after(self, done: int) -> int:
        step = max(1, self.total // 10)
        return (done // step + 1) * step

    @property
    def rate_runs_s(self) -> float:
        elapsed = time.perf_counter() - self._started
        computed = self.done - self.initial
        return computed / elapsed if elapsed > 0 and computed > 0 else float("nan")

    def line(self) -> str:
        """The plain line: ``[freq_sweep] 60/120 runs, 0 failed, 41.2 runs/s, ETA 1 s``."""
        rate = self.rate_runs_s
        eta = (self.total - self.done) / rate if rate == rate else float("nan")
        rate_text = f"{rate:.1f}" if rate == rate else "?"
        return (
            f"[{self.name}] {self.done}/{self.total} runs, {self.failed} failed, "
            f"{rate_text} runs/s, ETA {_eta_text(eta)}"
        )

    def update(self, n_done: int, n_failed: int) -> None:
        """Count ``n_done`` more finished runs, ``n_failed`` of them failed."""
        self.done += n_done
        self.failed += n_failed
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(n_done)
            if n_failed:
                self._bar.set_postfix(failed=self.failed)
            return
        now = time.perf_counter()
        if self.done >= self._next_tenth or now - self._last_line_time >= PLAIN_INTERVAL_S:
            print(self.line(), file=self.stream, flush=True)
            self._last_line_time = now
            self._next_tenth = self._tenth_after(self.done)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
