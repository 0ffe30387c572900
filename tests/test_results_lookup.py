"""One way to find a study's results: ``report`` and ``query`` resolve an argument alike."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.execution.runner import run_study
from pipeline.storage import report_paths
from tests._fakes import fake_simulate, make_spec


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("lookup") / "results"
    run_study(make_spec([100, 120, 140], name="looked"), results_root=root, jobs=1,
              progress=False, simulate=fake_simulate)  # fmt: skip
    return root


def _exit_and_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str]:
    status = main(argv)
    return status, capsys.readouterr().err.strip()


@pytest.mark.parametrize("argument", ["nope", "/tmp/surely/not/here", "looked/.."])
def test_missing_results_give_the_same_error(
    results: Path, argument: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """A name without results, a path that does not exist and a directory without results:
    both sub-commands exit 2 with the same one-line error; a missing name lists the
    studies that have results ("looked")."""
    options = ["--results", str(results)]
    report = _exit_and_error(capsys, ["report", argument, *options])
    query = _exit_and_error(capsys, ["query", argument, "SELECT 1", *options])
    assert report == query
    assert report[0] == 2 and report[1].startswith("Error: ") and "\n" not in report[1]
    if "/" not in argument:
        assert "studies with results: looked" in report[1]


@pytest.mark.slow  # builds a whole report
def test_name_and_directory_reach_the_same_results(
    results: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``looked`` under --results and the directory itself: query counts 3 runs both ways;
    report writes storage's report.html and report.pdf there and leaves no temporary file."""
    directory = results / "looked"
    for argument in ("looked", str(directory)):
        assert main(["query", argument, "SELECT count(*) AS n FROM runs", "--csv",
                     "--results", str(results)]) == 0  # fmt: skip
        assert capsys.readouterr().out.split() == ["n", "3"]
    assert main(["report", str(directory)]) == 0
    html, pdf = report_paths(directory)
    assert html.stat().st_size > 0 and pdf.read_bytes()[:5] == b"%PDF-"
    assert not [p for p in directory.rglob("*") if p.name.endswith(".tmp")]
