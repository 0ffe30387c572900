"""The glossary: every metric a report shows is defined there, in the words the metrics
declare beside their names (the one text ``pipeline params --metrics`` prints too)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from pipeline import storage
from pipeline.metrics import METRIC_MEANINGS, METRIC_NAMES, METRIC_THRESHOLDS
from pipeline.model.parameters import PARAMETERS
from pipeline.report import build_report
from pipeline.report.words.glossary import CORE_TERMS, definitions, meaning
from pipeline.report.words.labels import axis_label
from pipeline.study.objective import DEFAULT_OBJECTIVE, DERIVED_METRICS
from tests.test_report import make_study, parse_page

ROOT = Path(__file__).resolve().parents[1]


def test_every_metric_has_one_declared_line_and_its_thresholds_are_parameters() -> None:
    """Each of METRIC_NAMES has a one-line meaning (no other name has one); every
    threshold named is a parameter the meaning mentions."""
    assert list(METRIC_MEANINGS) == list(METRIC_NAMES)
    for name, text in METRIC_MEANINGS.items():
        assert text and "\n" not in text and text == text.strip(), name
    for name, keys in METRIC_THRESHOLDS.items():
        assert name in METRIC_NAMES
        for key in keys:
            assert key in PARAMETERS, key
    for name, derived in DERIVED_METRICS.items():
        assert meaning(name) == derived.meaning and name not in METRIC_NAMES


@pytest.fixture(scope="module")
def page(tmp_path_factory: pytest.TempPathFactory) -> Any:
    root = tmp_path_factory.mktemp("results")
    columns = set(storage.read_summary(make_study(root)).columns)
    return parse_page(build_report("fixture", results_root=root).html), columns


def test_every_metric_shown_in_a_report_has_a_glossary_entry(page: Any) -> None:
    """Every metric column of every table, every core term the findings and figures speak
    of (those the fixture's summary has), and every limit of the objective has a glossary
    row whose definition is the declared text; the limit's row says its bound."""
    page, columns = page
    glossary = page.tables["glossary-table"]
    rows = {row[0]: row for row in glossary["rows"]}
    shown = {
        key
        for table_id, table in page.tables.items()
        if table_id != "glossary-table"
        for key in table["keys"]
        if key in METRIC_MEANINGS or key in DERIVED_METRICS
    }
    shown |= {c.metric for c in DEFAULT_OBJECTIVE.constraints}
    shown |= {t for t in CORE_TERMS if t in columns}
    assert shown - {"valid", "stalled"}  # the fixture's tables show metrics
    for name in shown:
        label = axis_label(name)
        assert label in rows, name
        assert rows[label][1] == meaning(name), name
    assert "at most 0.25" in rows[axis_label("rop_cv")][2]
    assert "metrics.severity_threshold = 0.2" in rows[axis_label("stick_slip_severity")][2]


def test_params_metrics_prints_the_same_definitions() -> None:
    """`pipeline params --metrics` prints each name with the text the glossary shows."""
    out = subprocess.run(
        [sys.executable, "-m", "pipeline", "params", "--metrics", "--json"],
        capture_output=True, text=True, check=True, cwd=ROOT,
    ).stdout  # fmt: skip
    import json

    printed = {row["name"]: row["meaning"] for row in map(json.loads, out.splitlines())}
    assert printed == definitions()
