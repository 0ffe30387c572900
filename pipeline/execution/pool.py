"""The study's loky workers started before they are needed, and ended at once at exit.

A loky worker spends about half a second of CPU starting: the interpreter, joblib,
the model, scipy and the metrics (a second with numba, when the kernels' ahead-of-time
module cannot be used: :mod:`pipeline.model.fast.aot`). :func:`start_workers` starts
them while the parent still checks the study's folder, each with :func:`prepare_worker`
as its first task, so that this overlaps the parent's own work; the first chunk of runs
then finds them ready.

``pipeline study`` starts them as soon as it has read the study file's top level (its
name and kind), before its runs are expanded. A kind whose runs are not independent
chunks (:data:`pipeline.execution.kinds.EXECUTORS`) ends them at once
(:func:`end_workers`): a sequential sweep's steps and an optimization's batches run on
the same kind of workers, started when their first wave or batch is submitted (a
sweep's chains and an optimization's batch may be fewer than ``--jobs``), and a
linear-stability study runs in this process; so does a study with nothing left to run.

At exit, Python waits for idle loky workers to shut down by themselves (each tears
down its interpreter: a few tenths of a second). :func:`end_workers_at_exit` (the
``pipeline study`` command) kills them instead, once their results are in.
"""

from __future__ import annotations

import contextlib
import os
import threading
from pathlib import Path
from typing import Any

from pipeline.errors import PipelineError
from pipeline.study.spec import StudyFile

#: Memory of one idle worker process with the model loaded [bytes] (measured: ~330 MB).
WORKER_BASE_BYTES = 400 * 1024**2

_started: list[tuple[Any, int]] = []  #: (executor, workers) :func:`start_workers` started


def prepare_worker(parent_pid: int | None = None) -> None:
    """In a new worker: import what its runs will need (the model, its compiled kernels,
    the metrics).

    With ``parent_pid`` the worker is first tied to the study's process, as its chunks
    tie it (:func:`~pipeline.execution.supervise.exit_with_parent`): it ignores Ctrl-C, SIGTERM
    and SIGHUP, and dies with the parent.
    """
    if parent_pid is not None:
        from pipeline.execution.supervise import exit_with_parent

        exit_with_parent(parent_pid)
    import pipeline.execution.point  # noqa: F401  (model, scipy, metrics)
    import pipeline.execution.records  # noqa: F401  (what every chunk calls)
    from pipeline.model.fast.driver import compiled_functions

    compiled_functions()  # the ahead-of-time module, or numba's dispatchers


def start_workers(jobs: int) -> int:
    """Start up to ``jobs`` loky workers now, each importing the model; returns how many.

    Capped at the CPUs and at what the available memory holds of idle workers (the
    study may cap them further for its runs' memory, and resizes the pool to that).
    Does nothing when this process started some already (the study's first chunks
    resize the pool to its own number of workers).
    """
    if _started:
        return _started[0][1]
    import psutil

    from pipeline.execution.supervise import start_workers as start

    room = max(1, int(psutil.virtual_memory().available // WORKER_BASE_BYTES))
    workers = max(1, min(jobs, os.cpu_count() or 1, room))
    _started.append((start(workers, prepare_worker, os.getpid()), workers))
    return workers


def runs_expected(
    directory: Path, source_text: str, n_runs: int | None, force: bool, retry_failed: bool
) -> bool:
    """Whether an invocation of the study in ``directory`` will likely compute runs.

    Judged from the last invocation's manifest: there is none, it left runs pending, it
    had another number of runs (when ``n_runs`` is known) or another study file, or
    ``force`` (``retry_failed`` with failed runs). A wrong guess costs only time.
    """
    from pipeline import storage

    if force:
        return True
    try:
        counts = storage.read_manifest(directory).get("counts")
    except PipelineError:
        return True
    if not isinstance(counts, dict) or (n_runs is not None and counts.get("total") != n_runs):
        return True
    if counts.get("pending") or (retry_failed and counts.get("failed")):
        return True
    stored = storage.study_file_path(directory)
    return not stored.is_file() or stored.read_text(encoding="utf-8") != source_text


def worth_starting(
    study: StudyFile | Path, results_root: Path, force: bool, retry_failed: bool
) -> bool:
    """A first look at a study file, before its runs are expanded: will its runs go to
    loky workers?

    Its kind's (:data:`pipeline.execution.kinds.EXECUTORS`) runs are not pooled (a sweep,
    an optimization, a linear-stability study), or nothing is left to run: no. A file
    that cannot be read, or whose top level is wrong: no (its reading says what is
    wrong; the study starts its workers itself if it needs them).
    """
    from pipeline import storage
    from pipeline.execution.kinds import EXECUTORS
    from pipeline.study import read_study_file

    try:
        file = study if isinstance(study, StudyFile) else read_study_file(study)
        if not EXECUTORS[file.kind].pooled:
            return False
        directory = storage.study_dir(results_root, file.name)
        return runs_expected(directory, file.text, None, force, retry_failed)
    except (OSError, UnicodeDecodeError, ValueError, PipelineError):  # NUL, damaged files
        return False


def end_workers() -> None:
    """Kill the workers :func:`start_workers` started, if any (the study needs none)."""
    _kill_started()


def _kill_started() -> None:
    for executor, _ in _started:
        with contextlib.suppress(Exception):
            executor.shutdown(wait=False, kill_workers=True)
    _started.clear()


def end_workers_at_exit() -> None:
    """At this process's exit, kill the workers :func:`start_workers` started (once).

    Runs before Python joins its threads (where loky would wait for each worker to
    exit by itself); without CPython's hook for that, the workers exit as before.
    """
    register = getattr(threading, "_register_atexit", None)
    if register is not None and not getattr(end_workers_at_exit, "registered", False):
        register(_kill_started)
        end_workers_at_exit.registered = True  # type: ignore[attr-defined]
