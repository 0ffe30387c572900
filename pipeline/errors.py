"""Exceptions shared by every room of the package.

Every error a user can cause derives from :class:`PipelineError`; the CLI prints
its message on one line and exits with status 2 (1 for failed runs).
"""

from __future__ import annotations


class PipelineError(Exception):
    """Base class of the errors the pipeline reports to users."""


class ParameterError(PipelineError, ValueError):
    """A model parameter name, type or value is not allowed."""


class StudySpecError(PipelineError, ValueError):
    """A study definition (YAML) is invalid; the message names file and key."""


class SimulationError(PipelineError, RuntimeError):
    """The time integration failed or diverged (raised with ``throw=True``)."""


class ResultsCorruptedError(PipelineError):
    """Stored results cannot be read back consistently."""
