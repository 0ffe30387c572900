"""Dask workers for the supervisor: a run that kills its worker ends as on loky.

A worker process that dies takes the tasks it held with it. The scheduler retries such
a task on other workers up to its ``allowed-failures`` and then fails it with
``KilledWorker``; the :class:`~pipeline.execution.supervise.supervised_chunks` loop
takes it from there (chunk, single, alone, a failed row), as it does for loky. The
local cluster this package starts allows no failure (each death is reported at once,
so a culprit costs the same deaths as on loky); a cluster of one's own keeps its own
policy, and a ``KilledWorker`` then counts for all the deaths it stands for.

The exit status of a dead worker is known to its nanny, which logs it; the nannies of
a local cluster run in this process, so their log records give the reason its loky
twin gives (``worker died (exit SIGKILL(-9): …)``).
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import re
import signal
import threading
from collections.abc import Callable
from typing import Any

from pipeline.execution.exits import exit_reason

#: Seconds to wait for the nanny's record of a worker's exit once its task failed.
EXIT_RECORD_WAIT_S = 2.0
#: Seconds a stopped pool waits for its cancelled tasks to settle before the client closes
#: (a result still on its way then raises inside the client's event loop, which prints it).
SETTLE_WAIT_S = 2.0

_EXIT = re.compile(r"Worker process (\d+) (?:was killed by signal (\d+)|exited with status (\d+))")


class _WorkerExits(logging.Handler):
    """Exit statuses of worker processes by pid, from their nannies' log records."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.codes: dict[int, int] = {}
        self.arrived = threading.Condition()

    def emit(self, record: logging.LogRecord) -> None:
        match = _EXIT.search(record.getMessage())
        if match:
            pid, by_signal, status = match.groups()
            with self.arrived:
                self.codes[int(pid)] = -int(by_signal) if by_signal else int(status)
                self.arrived.notify_all()

    def code(self, pid: int | None, wait_s: float) -> int | None:
        """The exit status of worker ``pid`` (negative: a signal), waiting up to ``wait_s``."""
        if pid is None:
            return None
        with self.arrived:
            self.arrived.wait_for(lambda: pid in self.codes, timeout=wait_s)
            return self.codes.get(pid)


def _detail(code: int) -> str:
    """loky's spelling of an exit status: ``SIGKILL(-9)``, or the number."""
    if code < 0:
        try:
            return f"{signal.Signals(-code).name}({code})"
        except ValueError:
            return str(code)
    return str(code)


class DaskPool:
    """The current dask client's workers, through its concurrent.futures executor."""

    loses_all = False

    def __init__(self) -> None:
        from distributed import get_client

        self.executor = get_client().get_executor(pure=False)  # a retry is a new task
        self.futures: list[cf.Future[Any]] = []  #: submitted, not known to be done
        self.exits = _WorkerExits()
        self.logger = logging.getLogger("distributed.nanny")
        self.logger.addHandler(self.exits)

    def submit(self, function: Callable[..., Any], *args: Any) -> cf.Future[Any]:
        future: cf.Future[Any] = self.executor.submit(function, *args)
        self.futures = [f for f in self.futures if not f.done()] + [future]
        return future

    def death(self, error: BaseException) -> tuple[str, int] | None:
        from distributed import KilledWorker

        if not isinstance(error, KilledWorker):
            return None
        deaths = int(error.allowed_failures) + 1
        pid = getattr(error.last_worker, "pid", None)
        code = self.exits.code(pid, EXIT_RECORD_WAIT_S)
        if code is None:
            return f"worker died (dask: {deaths} workers died running it)", deaths
        return exit_reason(_detail(code)), deaths

    def renew(self) -> None:
        pass  # the nanny restarts a dead worker by itself

    def stop(self) -> None:
        self.executor.shutdown(wait=False)  # cancels every task not finished
        cf.wait(self.futures, timeout=SETTLE_WAIT_S)

    def close(self) -> None:
        for future in self.futures:  # fail-fast: what has not started never starts
            future.cancel()
        cf.wait(self.futures, timeout=SETTLE_WAIT_S)
        self.logger.removeHandler(self.exits)
