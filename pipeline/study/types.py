"""What a validated study is: its runs, fully resolved, and how to store and report them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pipeline.study.objective import DEFAULT_OBJECTIVE, Objective
from pipeline.study.optimize import OptimizeSpec
from pipeline.study.run import RunSpec
from pipeline.study.sensitivity import SensitivityDesign
from pipeline.study.sweep import SweepSpec

__all__ = ["MapSpec", "RunSpec", "StudySpec"]


@dataclass(frozen=True)
class MapSpec:
    """A stability map the report draws: two varied axes."""

    x: str
    y: str


@dataclass(frozen=True)
class StudySpec:
    """A study definition after validation and expansion."""

    name: str
    description: str
    path: Path | None  #: the YAML file it came from
    source_text: str  #: the YAML as read, stored beside the results
    base: dict[str, float | int | str]
    axes: dict[str, tuple[float | int | str, ...]]  #: every varied parameter and its values
    runs: tuple[RunSpec, ...]
    timeseries: bool = True  #: store decimated time histories of every run
    timeseries_dt_s: float = 0.1
    maps: tuple[MapSpec, ...] = field(default_factory=tuple)
    sensitivity: SensitivityDesign | None = None  #: a ``sensitivity:`` section, its rows' runs
    optimize: OptimizeSpec | None = None  #: an ``optimize:`` section (runs: its start design)
    objective: Objective = DEFAULT_OBJECTIVE  #: what "best" means in the report
    report_units: str = "si"  #: ``report.units``: the report in ``si`` or ``oilfield`` units
    sweep: SweepSpec | None = None  #: a ``sweep:`` section: runs in chains, state carried over
    analysis: str = "simulation"  #: ``simulation`` or ``stability`` (linearize, no simulation)
    #: its kind, a key of :data:`pipeline.study.kinds.KINDS` (every room looks it up there)
    kind: str = "grid"
