"""A function run in a forked process while the caller goes on, its result fetched later.

``pipeline report`` computes the linear stability overlay and the natural
frequencies (scipy, a few thousand small eigenproblems) in a second process while
the first imports matplotlib and reads the study: the two take about as long, and
a report's wall time is what the user waits for. Where processes cannot fork, the
function runs when its result is asked for.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import traceback
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from pipeline.errors import PipelineError
from pipeline.processes import die_with_parent

T = TypeVar("T")


class Pending(Generic[T]):
    """``function()`` being computed in another process; :meth:`result` waits for it."""

    def __init__(self, function: Callable[[], T]) -> None:
        self._function: Callable[[], T] | None = function
        self._process: Any = None
        self._pipe: Any = None
        if "fork" in multiprocessing.get_all_start_methods():
            context = multiprocessing.get_context("fork")
            self._pipe, child_end = context.Pipe(duplex=False)
            self._process = context.Process(
                target=_child,
                args=(function, child_end, os.getpid()),
                daemon=True,
            )
            self._process.start()
            child_end.close()

    def result(self) -> T:
        """The function's return value; its exception is raised here."""
        if self._process is None:
            assert self._function is not None
            return self._function()
        try:
            kind, payload = self._pipe.recv()
        except EOFError:
            self._process.join()
            raise PipelineError(
                f"the background computation died (exit code {self._process.exitcode})"
            ) from None
        finally:
            self._pipe.close()
        self._process.join()
        if kind == "error":
            raise payload
        value: T = payload
        return value

    def cancel(self) -> None:
        """Stop the computation if it still runs (its result is not needed): SIGKILL, as a
        child forked a moment ago still runs the parent's SIGTERM handler, whose
        traceback it would print."""
        if self._process is not None and self._process.is_alive():
            self._process.kill()
            self._process.join()


def _child(function: Callable[[], Any], pipe: Any, parent_pid: int) -> None:
    die_with_parent(parent_pid)
    try:
        message: tuple[str, Any] = ("ok", function())
    except BaseException as error:
        try:
            pickle.dumps(error)
            message = ("error", error)
        except Exception:  # an exception that cannot travel: its traceback does
            message = ("error", PipelineError(traceback.format_exc()))
    pipe.send(message)
    pipe.close()
