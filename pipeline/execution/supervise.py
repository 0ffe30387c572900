"""Worker processes that may die: a run that kills its worker becomes a failed row.

When the OOM killer, a crash in compiled code or a signal ends a worker, the chunks it
held are lost: on loky every chunk in flight (the executor is rebuilt), on dask those of
the dead worker (its nanny starts a new one; see :mod:`pipeline.execution.dask_pool`).
The runs of lost chunks are retried in steps that narrow down the culprit:

1. ``chunk``: the normal tasks, many runs each, up to 2 per worker in flight;
2. ``single``: after a death, each run of the lost chunks alone in a task, one per
   worker in flight;
3. ``alone``: after a death among singles, each of the runs in flight then runs with
   nothing else in flight. A run that kills its worker there :data:`MAX_DEATHS_ALONE`
   times is recorded as failed, ``"worker died: ..."``, and the study goes on.

Innocent runs that were in flight beside the culprit are simply recomputed. Each
worker also asks the kernel to kill it when its parent dies (Linux
``PR_SET_PDEATHSIG``), so a killed study leaves no worker computing for nobody, and
ignores the signals that reach a whole process group (Ctrl-C, ``timeout``'s and SLURM's
SIGTERM, a terminal's SIGHUP): the parent stops the study, then kills its workers. A
worker killed by such a signal halfway through sending its result would leave loky's
result pipe holding half a message, on which the parent's reader then waits for ever.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import os
import queue as _queue
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from pipeline.execution.backends import SINGLE_THREAD_ENV
from pipeline.execution.exits import exit_reason
from pipeline.study.run import RunSpec

#: Deaths of a worker running one run alone after which that run is a failed row.
MAX_DEATHS_ALONE = 2
#: Seconds an idle worker waits for work before it exits (the executor restarts it).
IDLE_WORKER_TIMEOUT_S = 300

#: Seconds between the supervisor's looks for a held SIGTERM/SIGHUP while it waits.
SIGNAL_POLL_S = 0.1

#: Signals a terminal, ``timeout`` or a batch scheduler sends to a whole process group.
GROUP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

_RANK = {"alone": 0, "single": 1, "chunk": 2}
_PR_SET_PDEATHSIG = 1
_guarded_parent: int | None = None


def exit_with_parent(parent_pid: int) -> None:
    """In a worker: be killed by the kernel when the parent process ends (Linux; once).

    Also ignores SIGINT, SIGTERM and SIGHUP: they reach the whole process group, and it
    is the parent that stops the study (storing what finished) and then kills its
    workers. Does nothing in the parent itself (a run executed in-process); off Linux
    only the signals are ignored. Exits at once if the parent is already gone.
    """
    global _guarded_parent
    if os.getpid() == parent_pid or _guarded_parent == parent_pid:
        return
    _guarded_parent = parent_pid
    if threading.current_thread() is threading.main_thread():  # not in a dask worker thread
        for number in GROUP_SIGNALS:
            signal.signal(number, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:  # orphaned before the guard was set
        os._exit(1)


@dataclass
class _Task:
    runs: list[RunSpec]
    mode: str  #: "chunk" | "single" | "alone"
    deaths_alone: int = 0


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived: the study stops as on Ctrl-C (``signum`` says which)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@dataclass
class _Guard:
    """The signal state of the study this process runs."""

    fired: list[int] = field(default_factory=list)  #: the first SIGTERM/SIGHUP, once it came
    depth: int = 0  #: :func:`shielded` blocks open
    raised: bool = False  #: Terminated was raised for it


_GUARDS: list[_Guard] = []


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM and SIGHUP raise :class:`Terminated` (once).

    ``timeout``, systemd and batch schedulers stop a job with SIGTERM; handled like
    Ctrl-C, the study stores what finished, marks itself interrupted and ends its
    workers. A second signal while that happens is ignored. A signal that arrives
    inside :func:`shielded` is raised when that block ends, or earlier where the block
    asks for it (:func:`raise_held_signal`): :func:`supervised_chunks` holds signals
    for the whole supervision and looks between its waits. Only in the main thread.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    guard = _Guard()

    def handler(signum: int, frame: object) -> None:
        if not guard.fired:
            guard.fired.append(signum)
            if guard.depth == 0:
                guard.raised = True
                raise Terminated(signum)

    caught = (signal.SIGTERM, signal.SIGHUP)
    previous = {number: signal.signal(number, handler) for number in caught}
    _GUARDS.append(guard)
    try:
        yield
    finally:
        _GUARDS.pop()
        for number, old in previous.items():
            signal.signal(number, old)
        _raise_held(guard)


@contextlib.contextmanager
def shielded() -> Iterator[None]:
    """Within :func:`terminate_as_interrupt`, hold SIGTERM/SIGHUP until the block ends.

    For what a signal must not cut: the summary and manifest writes (never left
    half-done), and calls into loky that hold its locks or spawn its workers.
    """
    if not _GUARDS:
        yield
        return
    guard = _GUARDS[-1]
    guard.depth += 1
    try:
        yield
    finally:
        guard.depth -= 1
        if guard.depth == 0:
            _raise_held(guard)


def raise_held_signal() -> None:
    """Raise the SIGTERM/SIGHUP a :func:`shielded` block holds: a point where stopping is safe.

    The supervisor calls it between its waits for tasks, so a study stops within
    :data:`SIGNAL_POLL_S` without the signal being raised wherever the main thread happens
    to be, as inside loky's or multiprocessing's clean-up code, which would then leave a
    semaphore unlinked but still registered (the resource tracker warns of it after the
    study's last line).
    """
    if _GUARDS:
        guard = _GUARDS[-1]
        if guard.fired and not guard.raised:
            guard.raised = True
            raise Terminated(guard.fired[0])


def _raise_held(guard: _Guard) -> None:
    """Raise the signal that arrived while shielded, unless an exception already unwinds."""
    if guard.fired and not guard.raised and sys.exc_info()[0] is None:
        guard.raised = True
        raise Terminated(guard.fired[0])


def death_reason(error: BaseException) -> str:
    """A short reason from loky's error: exit codes, and what they usually mean."""
    codes = re.search(r"exit codes? of the workers? (?:are|is) \{([^}]*)\}", str(error))
    if not codes:
        return f"worker died: {type(error).__name__}"
    return exit_reason(codes.group(1))


def _is_death(error: BaseException) -> bool:
    from joblib.externals.loky.process_executor import BrokenProcessPool, TerminatedWorkerError

    return isinstance(error, TerminatedWorkerError | BrokenProcessPool)


def _executor(workers: int) -> Any:
    # joblib's flavour of loky's reusable executor: a process-wide singleton, so the
    # workers pipeline study starts early (pool.start_workers) are the ones every kind's
    # runs then use (chunks, sweep steps, optimization batches).
    from joblib.executor import get_memmapping_executor

    return get_memmapping_executor(workers, timeout=IDLE_WORKER_TIMEOUT_S, env=SINGLE_THREAD_ENV)


def start_workers(workers: int, task: Callable[..., Any], *args: Any) -> Any:
    """Start ``workers`` loky processes now, each given ``task(*args)`` (a warm-up); no waiting.

    Returns the executor, the one :func:`supervised_chunks` then uses. A warm-up that
    fails is forgotten; one that kills its worker leaves a broken executor, which the
    study's first submission replaces.
    """
    executor = _executor(workers)
    for _ in range(workers):
        executor.submit(task, *args)
    return executor


class Pool(Protocol):
    """Where :func:`supervised_chunks` sends tasks, and how it learns that a worker died."""

    #: a death loses every task in flight (loky), not only the dead worker's (dask)
    loses_all: bool

    def submit(self, function: Callable[..., Any], *args: Any) -> cf.Future[Any]: ...

    def death(self, error: BaseException) -> tuple[str, int] | None:
        """``(reason, deaths)`` if ``error`` says the task's worker died, else None."""

    def renew(self) -> None:
        """After a death: make the pool usable again."""

    def stop(self) -> None:
        """An interrupt or an error: end the tasks in flight and their workers now."""

    def close(self) -> None:
        """The supervision ended (the workers may be reused)."""


def _forget_queued_tasks(executor: Any) -> None:
    """Empty loky's queue of the ids of tasks no worker has been handed yet.

    A shutdown that kills the workers drops those tasks but leaves their ids queued; the
    executor's manager thread then looks one up and dies on a ``KeyError``, whose
    traceback lands on stderr above the study's ``Interrupted`` line (loky 3.6, when more
    tasks are in flight than its call queue holds). The tasks are dropped either way.
    """
    ids = getattr(executor, "_work_ids", None)
    if ids is None:
        return
    with contextlib.suppress(_queue.Empty):
        while True:
            ids.get_nowait()


class LokyPool:
    """joblib's shared loky executor: a death breaks it, and a new one is made."""

    loses_all = True

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.executor = self._new()

    def _new(self) -> Any:
        with shielded():  # a signal while loky spawns its workers waits for it
            return _executor(self.workers)

    def submit(self, function: Callable[..., Any], *args: Any) -> cf.Future[Any]:
        with shielded():  # ... and while it files the task under its locks
            future: cf.Future[Any] = self.executor.submit(function, *args)
        return future

    def death(self, error: BaseException) -> tuple[str, int] | None:
        return (death_reason(error), 1) if _is_death(error) else None

    def renew(self) -> None:
        self.executor = self._new()

    def stop(self) -> None:
        with shielded(), contextlib.suppress(Exception):
            _forget_queued_tasks(self.executor)
            self.executor.shutdown(wait=True, kill_workers=True)

    def close(self) -> None:
        pass


def supervised_chunks(
    chunks: Sequence[list[RunSpec]],
    workers: int,
    function: Callable[..., list[Any]],
    arguments: Callable[[list[RunSpec]], tuple[Any, ...]],
    failed: Callable[[RunSpec, str], Any],
    *,
    ahead: int = 2,
    backend: str = "loky",
) -> Generator[list[Any], None, None]:
    """Run ``function(*arguments(chunk))`` for every chunk in workers; yield as they end.

    Parameters
    ----------
    chunks
        The runs, cut into tasks.
    workers
        Worker processes (at least 1: even one run goes to a worker, never in-process).
    function, arguments
        The task and how its arguments are made from a list of runs.
    failed
        ``failed(run, reason)`` makes the record of a run that killed its worker.
    ahead
        Normal tasks in flight per worker (1 keeps results in study order on one worker,
        which fail-fast needs).
    backend
        ``"loky"``, or ``"dask"`` (the client of the current
        :func:`~pipeline.execution.backends.execution_context`).

    Yields
    ------
    list
        The records of one finished task (or of one run that killed its worker).
    """
    if backend == "dask":
        from pipeline.execution.dask_pool import DaskPool

        pool: Pool = DaskPool()
    else:
        pool = LokyPool(workers)
    try:
        # SIGTERM/SIGHUP are held for the whole supervision (also while the reader stores
        # what it was given) and raised between waits, where nothing is half-done.
        with shielded():
            yield from _supervise(pool, chunks, workers, function, arguments, failed, ahead)
    finally:
        pool.close()


def _supervise(
    pool: Pool,
    chunks: Sequence[list[RunSpec]],
    workers: int,
    function: Callable[..., list[Any]],
    arguments: Callable[[list[RunSpec]], tuple[Any, ...]],
    failed: Callable[[RunSpec, str], Any],
    ahead: int,
) -> Generator[list[Any], None, None]:
    queue = [_Task(list(chunk), "chunk") for chunk in chunks if chunk]
    in_flight: dict[cf.Future[Any], _Task] = {}  # in submission order
    try:
        while queue or in_flight:
            queue.sort(key=lambda task: _RANK[task.mode])  # stable: order kept within a mode
            while queue and _may_start(queue[0], in_flight, workers, ahead):
                try:
                    future = pool.submit(function, *arguments(queue[0].runs))
                except Exception as refused:  # a worker died since the last look
                    if pool.death(refused) is None:
                        raise
                    if not in_flight:  # nothing to collect: take a fresh executor
                        time.sleep(0.1)
                        pool.renew()
                    break
                in_flight[future] = queue.pop(0)
            if not in_flight:
                continue
            done = _wait_any(list(in_flight))
            lost: list[_Task] = []
            reason, deaths = "", 0
            for future in [f for f in in_flight if f in done]:
                task = in_flight.pop(future)
                error = future.exception()
                death = None if error is None else pool.death(error)
                if error is None:
                    yield future.result()
                elif death is not None:
                    lost.append(task)
                    reason, deaths = death
                else:
                    raise error
            if lost and pool.loses_all:  # every task still in flight is lost too
                lost += list(in_flight.values())
                in_flight.clear()
                pool.renew()
            for task in lost:
                if task.mode == "chunk":
                    queue += [_Task([run], "single") for run in task.runs]
                elif task.mode == "single":
                    queue.append(_Task(task.runs, "alone"))
                else:
                    task.deaths_alone += deaths
                    if task.deaths_alone >= MAX_DEATHS_ALONE:
                        note = f"{reason}; it did {task.deaths_alone} times running alone"
                        yield [failed(run, note) for run in task.runs]
                    else:
                        queue.append(task)
    except GeneratorExit as closed:
        if closed.__context__ is None:  # fail-fast stopped reading: cancel what has not started
            for future in in_flight:
                future.cancel()
        else:  # closed by an interrupt or an error in the reader: end the workers now
            pool.stop()
        raise
    except BaseException:  # an interrupt or an error here: end the workers now
        pool.stop()
        raise


def _wait_any(futures: list[cf.Future[Any]]) -> set[cf.Future[Any]]:
    """The futures done once one is, raising a held signal within :data:`SIGNAL_POLL_S`."""
    while True:
        done, _ = cf.wait(futures, timeout=SIGNAL_POLL_S, return_when=cf.FIRST_COMPLETED)
        raise_held_signal()
        if done:
            return done


def _may_start(
    task: _Task, in_flight: dict[cf.Future[Any], _Task], workers: int, ahead: int
) -> bool:
    """A task starts when all in flight share its mode and there is room for it."""
    if any(other.mode != task.mode for other in in_flight.values()):
        return False
    room = {"alone": 1, "single": workers, "chunk": ahead * workers}[task.mode]
    return len(in_flight) < room
