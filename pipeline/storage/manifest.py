"""``manifest.json`` (provenance and counts) and ``study.yaml`` (the study as run)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pipeline.errors import ResultsCorruptedError
from pipeline.storage.atomic import atomic_write_text
from pipeline.storage.layout import ResultsNotFoundError, manifest_path, study_file_path


def write_manifest(directory: Path, manifest: Mapping[str, Any]) -> Path:
    """Write ``manifest`` as indented JSON to ``manifest.json`` (atomically)."""
    path = manifest_path(directory)
    atomic_write_text(path, json.dumps(manifest, indent=2, default=str) + "\n")
    return path


def read_manifest(directory: Path) -> dict[str, Any]:
    """The study's ``manifest.json``.

    Raises
    ------
    ResultsNotFoundError
        If the study has no manifest (never finished an invocation).
    ResultsCorruptedError
        If it is not a JSON object.
    """
    path = manifest_path(directory)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ResultsNotFoundError(f"no manifest at {path}; run the study first") from None
    except (IsADirectoryError, UnicodeDecodeError) as error:
        raise ResultsCorruptedError(f"{path} is not a UTF-8 text file: {error}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ResultsCorruptedError(f"{path} is not valid JSON: {error}") from error
    if not isinstance(data, dict):
        raise ResultsCorruptedError(f"{path} must hold a JSON object")
    return data


#: What each session entry of the manifest records (one entry per invocation of the study).
SESSION_KEYS = ("started_utc", "finished_utc", "computed", "state", "force")


def with_sessions(
    previous: Mapping[str, Any] | None, manifest: Mapping[str, Any]
) -> dict[str, Any]:
    """``manifest`` of this invocation, keeping the history of the earlier ones.

    ``sessions`` lists every invocation (the first, then each resumption) with its
    :data:`SESSION_KEYS`; ``started_utc`` stays the first invocation's start and
    ``finished_utc`` is the latest end. A ``previous`` manifest written before sessions
    existed contributes its own times as the first session.
    """
    sessions: list[dict[str, Any]] = []
    if previous:
        earlier = previous.get("sessions")
        if isinstance(earlier, list):
            sessions = [dict(s) for s in earlier if isinstance(s, dict)]
        elif previous.get("started_utc"):
            counts = previous.get("counts")
            computed = counts.get("computed") if isinstance(counts, dict) else None
            sessions = [
                {
                    "started_utc": previous.get("started_utc"),
                    "finished_utc": previous.get("finished_utc"),
                    "computed": computed,
                    "state": previous.get("state"),
                    "force": previous.get("force"),
                }
            ]
    counts = manifest.get("counts")
    this = {key: manifest.get(key) for key in SESSION_KEYS}
    this["computed"] = counts.get("computed") if isinstance(counts, dict) else None
    sessions.append(this)
    first = sessions[0].get("started_utc") or manifest.get("started_utc")
    return {**manifest, "started_utc": first, "sessions": sessions}


def write_study_file(directory: Path, source_text: str) -> Path:
    """Store the study file as run in ``study.yaml`` (atomically)."""
    path = study_file_path(directory)
    atomic_write_text(path, source_text)
    return path
