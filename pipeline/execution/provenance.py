"""What produced a study's results: package, git commit, library versions, times."""

from __future__ import annotations

import datetime as _dt
import importlib.metadata
import platform
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pipeline.model.parameters import MODEL_VERSION, PARAMETERS

if TYPE_CHECKING:
    from pipeline.study.types import StudySpec

PACKAGE = "drillstring-pipeline"


def utc_iso(timestamp_s: float | None = None) -> str:
    """A POSIX time (default now) as ISO 8601 UTC to the second: ``2026-05-09T07:35:25Z``."""
    when = (
        _dt.datetime.now(_dt.UTC)
        if timestamp_s is None
        else (_dt.datetime.fromtimestamp(timestamp_s, _dt.UTC))
    )
    return when.replace(microsecond=0).isoformat().replace("+00:00", "Z")


def utc_now() -> str:
    """The current time as :func:`utc_iso` writes it."""
    return utc_iso()


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def _git(*args: str) -> str | None:
    source = Path(__file__).resolve().parents[1]  # the package (not imported: it imports us)
    try:
        out = subprocess.run(
            ["git", *args], cwd=source, capture_output=True, text=True, timeout=10, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def git_state() -> dict[str, Any]:
    """``{"git_commit": sha or None, "git_dirty": bool or None}`` of the package source."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {"git_commit": commit or None, "git_dirty": None if status is None else bool(status)}


def environment() -> dict[str, Any]:
    """Versions of the package, its model, Python and the numerical libraries."""
    return {
        "package": PACKAGE,
        "package_version": _version(PACKAGE),
        "model_version": MODEL_VERSION,
        **git_state(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        **{
            f"{name}_version": _version(name)
            for name in ("numpy", "scipy", "pandas", "pyarrow", "joblib")
        },
    }


def study_provenance(
    spec: StudySpec, started_utc: str, state: str, versions: Mapping[str, Any], **options: Any
) -> dict[str, Any]:
    """One invocation of a study, as its manifest records it: the study, when it ran (it ends
    now), the ``options`` it ran with (in their order), how it ended, and ``versions``
    (:func:`environment`)."""
    return {
        "study": spec.name,
        "study_file": None if spec.path is None else str(spec.path),
        "started_utc": started_utc,
        "finished_utc": utc_now(),
        **options,
        "state": state,
        **versions,
        # What each parameter the study did not set stood at: the rows' whole state points
        # (the ``params`` view of pipeline query) from these, whatever later models change.
        "parameter_defaults": {name: spec.default for name, spec in PARAMETERS.items()},
    }
