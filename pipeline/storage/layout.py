"""Where a study's results live: ``<results_root>/<study>/`` and the names inside it.

::

    results/<study>/
        parts/part-<ns>-<pid>-<rand>.parquet       one row per finished run (the commit record)
        timeseries/part-<ns>-<pid>-<rand>.parquet  decimated histories of the ok runs of the
                                                   part of the same name
        summary.parquet                            compaction of all parts, one row per run id
        manifest.json                              provenance and counts of the last invocation
        study.yaml                                 the study file as run
        report.html, report.pdf                    the report (pipeline report)
        headline.json                              the report's headline sentences (the
                                                   results index shows them)
        stale/<UTC time>/parts/, timeseries/       runs that no longer belong to the study,
                                                   set aside (delete the folder to prune)

A part file is the only record that a run finished; a timeseries file counts only
while the part of the same name exists and only for the run ids listed there.
"""

from __future__ import annotations

from pathlib import Path

from pipeline.errors import PipelineError

PARTS_DIR = "parts"
TIMESERIES_DIR = "timeseries"
SUMMARY_FILE = "summary.parquet"
MANIFEST_FILE = "manifest.json"
STUDY_FILE = "study.yaml"
REPORT_HTML_FILE = "report.html"
REPORT_PDF_FILE = "report.pdf"
HEADLINE_FILE = "headline.json"
LOCK_FILE = ".lock"
STALE_DIR = "stale"

#: Glob of committed part files (temporary and quarantined files never match it).
PART_GLOB = "part-*.parquet"
#: Suffix given to files that could not be read, so no reader looks at them again.
CORRUPT_SUFFIX = ".corrupt"


class ResultsNotFoundError(PipelineError, FileNotFoundError):
    """A study has no stored results (or not the file asked for)."""


def study_dir(results_root: Path | str, name: str) -> Path:
    """The results directory of study ``name`` under ``results_root``.

    Raises
    ------
    PipelineError
        If ``name`` is empty or is not a plain directory name.
    """
    if not name or name in (".", "..") or "/" in name or "\\" in name:
        raise PipelineError(f"study name must be a plain directory name, got {name!r}")
    return Path(results_root) / name


def parts_dir(directory: Path) -> Path:
    return Path(directory) / PARTS_DIR


def timeseries_dir(directory: Path) -> Path:
    return Path(directory) / TIMESERIES_DIR


def summary_path(directory: Path) -> Path:
    return Path(directory) / SUMMARY_FILE


def manifest_path(directory: Path) -> Path:
    return Path(directory) / MANIFEST_FILE


def study_file_path(directory: Path) -> Path:
    return Path(directory) / STUDY_FILE


def report_paths(directory: Path) -> tuple[Path, Path]:
    """``(report.html, report.pdf)`` of the study's results directory."""
    return Path(directory) / REPORT_HTML_FILE, Path(directory) / REPORT_PDF_FILE


def headline_path(directory: Path) -> Path:
    """``headline.json`` beside the report: the headline sentences the report opens with."""
    return Path(directory) / HEADLINE_FILE


def read_headline(directory: Path) -> list[str]:
    """The headline sentences the last report of ``directory`` wrote ([] when none, or the
    file is unreadable: the index that reads it must not fail on it)."""
    import json

    try:
        sentences = json.loads(headline_path(directory).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    if not isinstance(sentences, list):
        return []
    return [str(s) for s in sentences]


def part_files(directory: Path) -> list[Path]:
    """Committed part files, oldest first (their names start with a nanosecond clock)."""
    return sorted(parts_dir(directory).glob(PART_GLOB))


def timeseries_files(directory: Path) -> list[Path]:
    """Timeseries files whose part exists, oldest first."""
    parts = {p.name for p in part_files(directory)}
    return [p for p in sorted(timeseries_dir(directory).glob(PART_GLOB)) if p.name in parts]
