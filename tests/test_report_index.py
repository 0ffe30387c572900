"""``results/index.html``: every study, its state, counts and sessions, and what
``make paper`` wrote, as rows; recomputed here from the files the index reads."""

from __future__ import annotations

import json
import re
from pathlib import Path

from pipeline import storage
from pipeline.api import PAPER_OUTPUT_ROW, write_study_index
from tests.test_report import FAILED_POSITIONS, make_study

ROW = re.compile(r"<tr>(.*?)</tr>", re.S)
CELL = re.compile(r"<td[^>]*>(.*?)</td>", re.S)


def _rows(html: str) -> dict[str, list[str]]:
    rows = {}
    for row in ROW.findall(html):
        cells = CELL.findall(row)
        if cells:
            rows[cells[0]] = cells
    return rows


def _paper_output(folder: Path, runs: int, failed: int) -> None:
    """What `pipeline paper` leaves: figures, metrics.json/md, the validation page."""
    folder.mkdir(parents=True, exist_ok=True)
    statuses = ["failed"] * failed + ["ok"] * (runs - failed)
    (folder / "metrics.json").write_text(json.dumps({"runs": [{"status": s} for s in statuses]}))
    (folder / "metrics.md").write_text("| run |\n")
    (folder / "validation.html").write_text("<html></html>")
    for name in ("speeds.png", "wob.png", "penetration.png"):
        (folder / name).write_bytes(b"\x89PNG")


def test_index_rows_hold_state_counts_sessions_and_the_paper_output(tmp_path: Path) -> None:
    """Two fixture studies (20 runs, 2 failed), one resumed (3 sessions in its manifest);
    a paper study's results beside `make paper`'s output in results/paper/; a study file
    never run. The index has one row each: the counts of their parts, the sessions of
    their manifests, and for `make paper` its 6 runs (1 failed), the figures it wrote and
    links to its validation page and metrics table instead of a report."""
    results, studies = tmp_path / "results", tmp_path / "studies"
    studies.mkdir()
    (studies / "never.yaml").write_text("name: never\n")
    make_study(results, "fixture")
    resumed = make_study(results, "resumed")
    manifest = storage.read_manifest(resumed)
    sessions = [{"started_utc": f"T{i}", "finished_utc": f"T{i + 1}"} for i in range(3)]
    storage.write_manifest(resumed, {**manifest, "sessions": sessions})
    make_study(results, "paper")
    _paper_output(results / "paper", runs=6, failed=1)
    rows = _rows(write_study_index(results, studies).read_text(encoding="utf-8"))
    n_runs = len(storage.read_summary(resumed))
    n_failed = len(FAILED_POSITIONS)
    header = ["name", "state", "runs", "stored", "failed", "sessions", "last"]
    for name, sessions in (("fixture", "–"), ("resumed", "3"), ("paper", "–")):
        got = dict(zip(header, rows[name], strict=False))
        assert got["state"] == "complete"
        assert (got["runs"], got["stored"], got["failed"]) == (str(n_runs), str(n_runs),
                                                              str(n_failed))  # fmt: skip
        assert got["sessions"] == sessions
    paper = dict(zip(header, rows[PAPER_OUTPUT_ROW], strict=False))
    assert paper["state"] == "written: 3 figures, metrics.md/json, validation.html"
    assert (paper["runs"], paper["stored"], paper["failed"]) == ("6", "6", "1")
    links = rows[PAPER_OUTPUT_ROW][-1]
    assert 'href="paper/validation.html"' in links and 'href="paper/metrics.md"' in links
    assert "report.html" not in links
    assert rows["never"][1] == "not run"
    assert list(rows).index("paper") + 1 == list(rows).index(PAPER_OUTPUT_ROW)


def test_no_paper_row_without_a_paper_study_or_its_output(tmp_path: Path) -> None:
    """A results folder with one study and no paper study file: no `make paper` row."""
    make_study(tmp_path / "results", "fixture")
    html = write_study_index(tmp_path / "results", tmp_path).read_text(encoding="utf-8")
    assert PAPER_OUTPUT_ROW not in html and "fixture" in html
