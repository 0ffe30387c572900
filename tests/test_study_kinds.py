"""The study-kind table: every room that treats the kinds differently covers every kind.

Exact answers: the kinds are grid, sweep, stability, optimize, sensitivity; the
execution room's :data:`EXECUTORS` and the report's :data:`KIND_PAGES` have exactly
these keys; each shipped study file's kind is the one its top-level key names; a
kind's key beside another's is one error naming both.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.errors import StudySpecError
from pipeline.execution.kinds import EXECUTORS
from pipeline.report.pages.kinds import KIND_PAGES
from pipeline.study import KINDS, load_study, parse_study
from pipeline.study.kinds import kind_of

STUDIES = Path(__file__).resolve().parents[1] / "studies"


def test_every_room_covers_every_kind() -> None:
    assert list(KINDS) == ["grid", "sweep", "stability", "optimize", "sensitivity"]
    assert set(EXECUTORS) == set(KINDS)
    assert set(KIND_PAGES) == set(KINDS)
    for name, executor in EXECUTORS.items():
        assert executor.noun in ("runs", "evaluations"), name
        assert isinstance(executor.pooled, bool) and isinstance(executor.planned, bool)
    assert [k for k, e in EXECUTORS.items() if e.pooled] == ["grid", "sensitivity"]
    assert [k for k, e in EXECUTORS.items() if not e.planned] == ["optimize"]


@pytest.mark.parametrize(
    ("study", "kind"),
    [
        ("smoke", "grid"),
        ("bistability", "sweep"),
        ("stability_map", "stability"),
        ("optimize_excitation", "optimize"),
        ("sensitivity", "sensitivity"),
    ],
)
def test_a_shipped_study_has_the_kind_its_key_names(study: str, kind: str) -> None:
    spec = load_study(STUDIES / f"{study}.yaml", max_runs=50_000)
    assert spec.kind == kind
    assert kind_of({"name": study, **({KINDS[kind].key: KINDS[kind].value or {}}
                   if KINDS[kind].key else {})}) == kind  # fmt: skip


def test_two_kinds_in_one_study_are_one_error_naming_both() -> None:
    text = (
        "name: two\ngrid:\n  rock.wob_kn: [100, 120]\nanalysis: stability\n"
        "sweep:\n  axis: top_drive.target_rpm\n  values: [80, 100]\n"
    )
    with pytest.raises(StudySpecError, match=r"analysis: cannot be combined with sweep"):
        parse_study(text)
