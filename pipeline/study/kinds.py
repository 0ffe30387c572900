"""The kinds of study, one entry each: which top-level key makes a study of that kind and
how it expands its section into runs.

Every room that treats the kinds differently keeps its own table keyed by these names
(``pipeline.execution.kinds.EXECUTORS``: how it runs; ``pipeline.report.pages.kinds.
KIND_PAGES``: which pages its report adds); ``tests/test_study_kinds.py`` checks that each
table covers every kind. Nothing branches on a study's sections: it looks up
``spec.kind``. Adding a kind: its section module (parse and :class:`Expanded`), an
entry here, one in the execution table and one in the report's (docs/architecture.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from pipeline.study._problem import SpecProblem
from pipeline.study.optimize import expand_optimize
from pipeline.study.run import Expanded, Expansion
from pipeline.study.sensitivity import expand_sensitivity
from pipeline.study.sweep import expand_sweep


def _expand_grid(context: Expansion) -> Expanded:
    points = context.points
    return Expanded(context.varied(points), lambda: context.runs(points))


def _expand_stability(context: Expansion) -> Expanded:
    grid = _expand_grid(context)
    return dataclasses.replace(grid, fields=lambda runs: {"analysis": "stability"})


@dataclass(frozen=True)
class StudyKind:
    """One kind of study."""

    name: str  #: the key of every room's table
    key: str  #: the top-level key that makes a study this kind ("" for the plain grid)
    value: object  #: the value that key must have (None: any section there)
    summary: str  #: what a study of this kind does, in one line
    expand: Callable[[Expansion], Expanded]  #: its section → axes and runs
    alone: bool = False  #: no grid, zip or sample beside it

    def given(self, data: Mapping[object, object]) -> bool:
        """Whether the study file's mapping selects this kind."""
        if not self.key:
            return False
        found = data.get(self.key)
        return found is not None and (self.value is None or found == self.value)


#: Every kind, the plain grid first (what a study is when no other kind's key is given).
KINDS: dict[str, StudyKind] = {
    kind.name: kind
    for kind in (
        StudyKind("grid", "", None, "every point of grid × zip × sample simulated", _expand_grid),
        StudyKind("sweep", "sweep", None, "chains of runs, each from the previous run's end "
                  "state (hysteresis)", expand_sweep),
        StudyKind("stability", "analysis", "stability", "every point linearized at its steady "
                  "state: growth rates, no simulation", _expand_stability),
        StudyKind("optimize", "optimize", None, "points asked by a seeded sampler in batches, "
                  "evaluated as runs", expand_optimize),
        StudyKind("sensitivity", "sensitivity", None, "a Saltelli design simulated for Sobol "
                  "indices", expand_sensitivity, alone=True),
    )
}  # fmt: skip
DEFAULT_KIND = "grid"


def kind_of(data: Mapping[object, object]) -> str:
    """The kind of the study file's mapping ``data``; a kind's key beside another's, or a
    lone kind beside grid/zip/sample, is a :class:`SpecProblem` naming both."""
    given = [kind for kind in KINDS.values() if kind.given(data)]
    for kind in given:
        if kind.alone:
            beside = [key for key in ("grid", "zip", "sample") if data.get(key)]
            beside += [other.key for other in given if other is not kind]
            if beside:
                raise SpecProblem(kind.key, f"stands alone: remove {', '.join(beside)}")
    if len(given) > 1:
        first, second = given[0], given[1]
        raise SpecProblem(
            second.key,
            f"cannot be combined with {first.key}: a study is of one kind "
            f"({', '.join(KINDS)}); remove {first.key} or {second.key}",
        )
    return given[0].name if given else DEFAULT_KIND
