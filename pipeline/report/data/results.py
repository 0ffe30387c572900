"""What a report is made from: a study's stored results, read once.

Everything is read through the storage room's readers; ``study.yaml`` through the
study room's :func:`~pipeline.study.load_study` (plain YAML if it no longer validates).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from pipeline import storage as _storage
from pipeline.errors import PipelineError, ResultsCorruptedError
from pipeline.metrics import METRICS_VERSION  # a name the metrics own (docs/architecture.md)
from pipeline.model.parameters import PARAMETERS  # a name the model owns (docs/architecture.md)
from pipeline.report.words.labels import display_factor, set_unit_system
from pipeline.study import load_study
from pipeline.study.objective import DEFAULT_OBJECTIVE, Objective
from pipeline.study.types import StudySpec


def reference_point() -> dict[str, float | int | str]:
    """The model's default of every parameter by dotted name (model.md §8, the operating
    point), in the report's unit system as the runs are."""
    return {name: shown_value(name, spec.default) for name, spec in PARAMETERS.items()}


@dataclass(frozen=True)
class StudyData:
    """One study's results as the report sees them.

    ``axes`` are the varied parameters with their values in study order; ``fixed``
    the parameters the study sets to one value; ``maps`` the named map pairs.
    """

    name: str
    directory: Path
    description: str
    summary: pd.DataFrame
    manifest: dict[str, Any]
    provenance: dict[str, Any]
    axes: dict[str, tuple[Any, ...]]
    fixed: dict[str, Any]
    maps: tuple[tuple[str, str], ...]
    study_text: str
    has_timeseries: bool
    notes: tuple[str, ...] = field(default_factory=tuple)
    #: Natural frequencies of the reference point by block ("axial", "torsional") [rad/s],
    #: given by the caller (the report computes no physics); empty when unknown.
    natural_frequencies: dict[str, tuple[float, ...]] = field(default_factory=dict)
    #: The linear stability boundary over the maps and each run's growth rate, given by the
    #: caller (see :mod:`pipeline.report.figures.boundaries`); None when the study has none.
    linear: dict[str, Any] | None = None
    #: What "best" means: the study's ``report.objective`` (default: most ROP, no stick-slip).
    objective: Objective = DEFAULT_OBJECTIVE
    #: The stored study file, validated; None when it is missing or no longer validates.
    spec: StudySpec | None = None

    @property
    def ok(self) -> pd.DataFrame:
        """The runs that finished."""
        return self.summary[self.summary["status"] == "ok"]

    @property
    def failed(self) -> pd.DataFrame:
        """The runs that failed."""
        return self.summary[self.summary["status"] != "ok"]

    def numeric_axes(self) -> list[str]:
        """Varied axes whose values are numbers."""
        return [name for name in self.axes if pd.api.types.is_numeric_dtype(self.summary[name])]

    def timeseries(self, run_ids: Sequence[str]) -> pd.DataFrame:
        """Stored histories of ``run_ids`` (one frame, ``run_id`` column), possibly empty."""
        if not self.has_timeseries or not run_ids:
            return pd.DataFrame(columns=["run_id", *_storage.TIMESERIES_COLUMNS])
        return in_display_units(_storage.read_timeseries(self.directory, list(run_ids)))


def load_study_data(directory: Path | str) -> StudyData:
    """Read a study's results directory.

    Raises
    ------
    ResultsNotFoundError
        If the directory or its summary is missing.
    ResultsCorruptedError
        If the summary lacks ``run_id`` or ``status`` or cannot be read.
    """
    directory = Path(directory)
    if not directory.is_dir():
        parent = directory.parent
        known = sorted(p.name for p in parent.iterdir() if p.is_dir()) if parent.is_dir() else []
        hint = f"; studies with results: {', '.join(known)}" if known else ""
        raise _storage.ResultsNotFoundError(
            f"no results at {directory}: run `pipeline study {directory.name}` first{hint}"
        )
    summary = _read_summary(directory)
    for column in ("run_id", "status"):
        if column not in summary.columns:
            raise ResultsCorruptedError(
                f"{_storage.summary_path(directory)}: column `{column}` is missing"
            )
    spec, description, axes_declared, maps_declared, text, notes, objective = _read_study_file(
        directory
    )
    # The report's unit system (report.units): values are scaled once, here, and every
    # label asks labels.unit_of, so figures, tables and words show the same units.
    set_unit_system(spec.report_units if spec is not None else "si")
    summary = in_display_units(summary)
    axes_declared = {
        name: tuple(shown_value(name, v) for v in values) for name, values in axes_declared.items()
    }
    manifest = _read_manifest(directory, notes)
    provenance = _read_provenance(directory)
    axes, fixed, axis_notes = _axes_from_summary(summary, axes_declared)
    maps = tuple((x, y) for x, y in maps_declared if x in axes and y in axes)
    dropped = [f"{x} × {y}" for x, y in maps_declared if (x, y) not in maps]
    if dropped:
        notes.append(
            "Maps of the study file over axes without results were left out: "
            + ", ".join(dropped)
            + "."
        )
    name = str(manifest.get("study") or manifest.get("name") or directory.name)
    older = sorted(v for v in _storage.metrics_versions(directory) if v != METRICS_VERSION)
    if older:
        versions = ", ".join(str(v) for v in older)
        notes.append(
            f"Some runs were computed with an older definition of the metrics (version "
            f"{versions}; now {METRICS_VERSION}): run `pipeline study {name}` again to "
            "recompute them."
        )
    has_ts = bool(_storage.timeseries_files(directory))
    return StudyData(
        name=name,
        directory=directory,
        description=description,
        summary=summary,
        manifest=manifest,
        provenance=provenance,
        axes=axes,
        fixed=fixed,
        maps=maps,
        study_text=text,
        has_timeseries=has_ts,
        notes=tuple(notes + axis_notes),
        objective=objective,
        spec=spec,
    )


def shown_value(name: str, value: Any) -> Any:
    """A stored value of ``name`` in the report's unit system."""
    factor = display_factor(name)
    if factor == 1.0 or isinstance(value, bool) or not isinstance(value, int | float):
        return value
    return float(value) * factor


def in_display_units(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` with every numeric column whose unit the report's unit system shows
    otherwise scaled to it (a copy; the same frame in SI)."""
    factors = {
        c: display_factor(str(c))
        for c in frame.columns
        if pd.api.types.is_numeric_dtype(frame[c]) and not pd.api.types.is_bool_dtype(frame[c])
    }
    factors = {c: f for c, f in factors.items() if f != 1.0}
    if not factors:
        return frame
    out = frame.copy()
    for column, factor in factors.items():
        out[column] = out[column].astype(float) * factor
    return out


def _read_summary(directory: Path) -> pd.DataFrame:
    return _storage.read_summary(directory).reset_index(drop=True)


def _read_manifest(directory: Path, notes: list[str]) -> dict[str, Any]:
    try:
        return dict(_storage.read_manifest(directory))
    except _storage.ResultsNotFoundError:
        notes.append("The study has no manifest.json, so when and how it ran is unknown.")
        return {}


def _read_provenance(directory: Path) -> dict[str, Any]:
    try:
        return dict(_storage.read_provenance(directory))
    except PipelineError:
        return {}


def _read_study_file(
    directory: Path,
) -> tuple[
    StudySpec | None,
    str,
    dict[str, tuple[Any, ...]],
    list[tuple[str, str]],
    str,
    list[str],
    Objective,
]:
    """Spec (None if it does not validate), description, declared axes, map pairs, text,
    notes and objective of ``study.yaml``."""
    path = _storage.study_file_path(directory)
    notes: list[str] = []
    if not path.is_file():
        notes.append("The study file (study.yaml) is missing; axes were taken from the results.")
        return None, "", {}, [], "", notes, DEFAULT_OBJECTIVE
    text = path.read_text(encoding="utf-8")
    try:
        spec = load_study(path)
        maps = [(m.x, m.y) for m in spec.maps]
        return spec, spec.description.strip(), dict(spec.axes), maps, text, notes, spec.objective
    except PipelineError as error:
        notes.append(
            f"The stored study file no longer validates ({error}); "
            "its description and maps were read as plain YAML."
        )
    try:
        raw = yaml.safe_load(text) or {}
    except yaml.YAMLError as error:
        notes.append(f"The stored study file is not valid YAML ({error}).")
        return None, "", {}, [], text, notes, DEFAULT_OBJECTIVE
    if not isinstance(raw, dict):
        return None, "", {}, [], text, notes, DEFAULT_OBJECTIVE
    description = str(raw.get("description") or "")
    return None, description, {}, _maps_from_yaml(raw), text, notes, DEFAULT_OBJECTIVE


def _maps_from_yaml(raw: dict[str, Any]) -> list[tuple[str, str]]:
    report = raw.get("report")
    entries = report.get("maps") if isinstance(report, dict) else None
    pairs: list[tuple[str, str]] = []
    for entry in entries or []:
        if isinstance(entry, dict) and "x" in entry and "y" in entry:
            pairs.append((str(entry["x"]), str(entry["y"])))
        elif isinstance(entry, list | tuple) and len(entry) == 2:
            pairs.append((str(entry[0]), str(entry[1])))
    return pairs


def _axes_from_summary(
    summary: pd.DataFrame, declared: dict[str, tuple[Any, ...]]
) -> tuple[dict[str, tuple[Any, ...]], dict[str, Any], list[str]]:
    """Varied and fixed parameters: the declared axes first, then any other varying column.

    A declared axis whose results hold one value only (a zipped constant, or a study
    stopped early) counts as fixed: it has nothing to map or sweep.
    """
    notes: list[str] = []
    params = [c for c in summary.columns if "." in c]
    axes: dict[str, tuple[Any, ...]] = {}
    for name, values in declared.items():
        if name not in summary.columns:
            notes.append(f"Axis `{name}` of the study file has no column in the results.")
        elif summary[name].dropna().nunique() > 1:
            axes[name] = tuple(values)
    fixed: dict[str, Any] = {}
    for name in params:
        if name in axes:
            continue
        distinct = summary[name].dropna().unique().tolist()
        if len(distinct) > 1:
            axes[name] = tuple(sorted(distinct))
        elif len(distinct) == 1:
            fixed[name] = distinct[0]
    return axes, fixed, notes
