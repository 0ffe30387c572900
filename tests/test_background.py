"""``Pending``: a function computed in a forked process, its value or its error fetched later."""

from __future__ import annotations

import os

import pytest

from pipeline.errors import PipelineError, StudySpecError
from pipeline.execution import background
from pipeline.execution.background import Pending


def test_the_value_comes_from_another_process() -> None:
    """The function runs in a child (another pid) and its return value arrives intact."""
    pending = Pending(lambda: (os.getpid(), {"growth": [[0.5, -1.0]], "cells": {"a": 2.0}}))
    pid, value = pending.result()
    assert pid != os.getpid()
    assert value == {"growth": [[0.5, -1.0]], "cells": {"a": 2.0}}


def test_an_error_in_the_child_is_raised_by_result() -> None:
    """An exception raised in the child is raised again, same type and message."""

    def fail() -> None:
        raise StudySpecError("study.yaml: key `grid` is bad")

    with pytest.raises(StudySpecError, match="key `grid` is bad"):
        Pending(fail).result()


def test_a_child_that_dies_is_an_error_naming_its_exit_code() -> None:
    """A child killed before it answers (here it exits at once, status 3): a PipelineError."""
    with pytest.raises(PipelineError, match="exit code 3"):
        Pending(lambda: os._exit(3)).result()


def test_without_fork_the_function_runs_when_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    """Where processes cannot fork, nothing runs until result(), then in this process."""
    monkeypatch.setattr(background.multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    calls: list[int] = []
    pending = Pending(lambda: calls.append(os.getpid()) or 7)
    assert calls == []
    assert pending.result() == 7
    assert calls == [os.getpid()]
