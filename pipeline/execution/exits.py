"""What a dead worker's exit says: one reason line for its failed rows, on loky and dask.

Its own module so that the supervisor (:mod:`pipeline.execution.supervise`) and the dask
pool it may use (:mod:`pipeline.execution.dask_pool`) both word a death the same way
without importing each other.
"""

from __future__ import annotations


def exit_reason(detail: str) -> str:
    """``worker died (exit DETAIL…)`` with what such an exit usually means."""
    if "SIGKILL" in detail:
        detail += ": killed, often by the out-of-memory killer"
    elif "SIGSEGV" in detail or "SIGBUS" in detail:
        detail += ": crashed"
    return f"worker died (exit {detail})"
