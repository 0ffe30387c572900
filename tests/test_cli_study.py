"""The study, query and list sub-commands: exit codes, one-line errors, output forms."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.cli import main

STUDY = """\
name: clitest
description: two short real runs
base:
  simulation.duration_s: 2
grid:
  rock.wob_kn: [100, 120]
"""


@pytest.fixture()
def study(tmp_path: Path) -> Path:
    path = tmp_path / "studies" / "clitest.yaml"
    path.parent.mkdir()
    path.write_text(STUDY)
    return path


def _study(study: Path, results: Path, *extra: str) -> int:
    return main(["study", str(study), "--results", str(results), "--jobs", "1", "--quiet", *extra])


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("Error: ")
    return err[0]


def test_study_runs_then_resumes(study: Path, tmp_path: Path, capsys) -> None:
    """First call: '2 runs: 2 ok, 0 failed, 0 pending (2 computed'; exit 0. Second: 2 stored."""
    results = tmp_path / "results"
    assert _study(study, results) == 0
    assert "[clitest] 2 runs: 2 ok, 0 failed, 0 pending (2 computed" in capsys.readouterr().out
    assert _study(study, results) == 0
    assert "(0 computed, 2 already stored)" in capsys.readouterr().out
    assert (results / "clitest" / "summary.parquet").is_file()


def test_study_with_failures_exits_1(study: Path, tmp_path: Path, capsys) -> None:
    """A divergence limit of 50 RPM fails both runs: exit 1 and a 'failed <id>: diverged' line."""
    study.write_text(STUDY.replace("  simulation.duration_s: 2", "  simulation.duration_s: 2\n"
                                   "  simulation.divergence_rpm: 50"))  # fmt: skip
    assert _study(study, tmp_path / "results") == 1
    out = capsys.readouterr().out
    assert "2 runs: 0 ok, 2 failed" in out
    assert out.count("  failed ") == 2 and "diverged" in out


def test_dry_run_exit_0_writes_nothing(study: Path, tmp_path: Path, capsys) -> None:
    """--dry-run prints '[clitest] 2 runs: 0 already done, 2 to run' and creates no results."""
    assert _study(study, tmp_path / "results", "--dry-run") == 0
    out = capsys.readouterr().out
    assert "[clitest] 2 runs: 0 already done, 2 to run" in out
    assert "rock.wob_kn: 2 values (100, 120)" in out
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--jobs", "0"], "--jobs"),
        (["--backend", "dask", "--scheduler", "tcp://127.0.0.1:1", "--dry-run"], None),
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --backend dask"),
        (["--run-timeout", "-1"], "--run-timeout"),
        (["--max-runs", "1"], "max"),
    ],
)
def test_study_user_errors_exit_2(study, tmp_path, capsys, extra, needle) -> None:
    """Bad options give exit 2 and one 'Error: ...' line naming the option (dry run: exit 0)."""
    status = _study(study, tmp_path / "results", *extra)
    if needle is None:
        assert status == 0  # a dry run contacts no scheduler
        return
    assert status == 2
    assert needle in _error_line(capsys)


def test_unknown_study_and_bad_yaml_exit_2(study: Path, tmp_path: Path, capsys) -> None:
    """A missing study and a study with an unknown key: exit 2, one line naming the problem."""
    assert main(["study", "nosuch", "--studies", str(study.parent)]) == 2
    assert "nosuch" in _error_line(capsys)
    study.write_text(STUDY + "colour: blue\n")
    assert _study(study, tmp_path / "results") == 2
    assert "colour" in _error_line(capsys)


def test_query_table_csv_and_errors(study: Path, tmp_path: Path, capsys) -> None:
    """After the study: count(*) of runs is 2 (table and CSV); timeseries has 2 x 21 rows;
    bad SQL and an unknown study exit 2 with one line."""
    results = tmp_path / "results"
    _study(study, results)
    capsys.readouterr()
    base = ["query", "clitest", "--results", str(results)]
    assert main([*base[:2], "SELECT count(*) AS n FROM runs", *base[2:], "--csv"]) == 0
    assert capsys.readouterr().out == "n\n2\n"
    sql = 'SELECT "rock.wob_kn" AS wob, status FROM runs ORDER BY wob'
    assert main([*base[:2], sql, *base[2:]]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["wob", "status"]
    assert [line.split() for line in lines[1:3]] == [["100.0", "ok"], ["120.0", "ok"]]
    assert lines[3] == "(2 rows)"
    sql = "SELECT count(*) AS n, count(DISTINCT run_id) AS runs FROM timeseries"
    assert main([*base[:2], sql, *base[2:], "--csv"]) == 0
    assert capsys.readouterr().out == "n,runs\n42,2\n"
    assert main([*base[:2], "SELEC 1", *base[2:]]) == 2
    assert "SQL: Parser Error" in _error_line(capsys)
    assert main(["query", "nosuch", "SELECT 1", "--results", str(results)]) == 2
    assert "run `pipeline study nosuch` first" in _error_line(capsys)


def test_query_reads_parts_without_summary(study: Path, tmp_path: Path, capsys) -> None:
    """With summary.parquet gone (a killed first run), `runs` comes from the parts: 2 rows."""
    results = tmp_path / "results"
    _study(study, results)
    (results / "clitest" / "summary.parquet").unlink()
    capsys.readouterr()
    assert main(["query", "clitest", "SELECT count(*) AS n FROM runs", "--results",
                 str(results), "--csv"]) == 0  # fmt: skip
    assert capsys.readouterr().out == "n\n2\n"


def test_list_states(study: Path, tmp_path: Path, capsys) -> None:
    """list: clitest 'partial 2 of 3' after adding a point, other 'not run', broken 'invalid'."""
    results = tmp_path / "results"
    _study(study, results)
    study.write_text(STUDY.replace("[100, 120]", "[100, 120, 140]"))
    other = STUDY.replace("clitest", "other")
    (study.parent / "other.yaml").write_text(other)
    (study.parent / "broken.yaml").write_text("name: broken\nbase: 3\n")
    capsys.readouterr()
    assert main(["list", "--results", str(results), "--studies", str(study.parent)]) == 0
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert lines["STUDY"].split()[:3] == ["STUDY", "RUNS", "STATE"]
    assert "partial 2 of 3" in lines["clitest"] and lines["clitest"].split()[1] == "3"
    assert "not run" in lines["other"]
    assert "invalid:" in lines["broken"]
    _study(study, results)
    capsys.readouterr()
    main(["list", "--results", str(results), "--studies", str(study.parent)])
    clitest = next(line for line in capsys.readouterr().out.splitlines() if "clitest" in line)
    assert clitest.split()[2:4] == ["complete", "0"] and clitest.endswith("Z (2 sessions)")


@pytest.mark.slow
def test_cli_subprocess_one_line_error(tmp_path: Path) -> None:
    """`python -m pipeline study missing.yaml`: exit 2, stderr exactly one 'Error:' line."""
    done = subprocess.run(
        [sys.executable, "-m", "pipeline", "study", str(tmp_path / "missing.yaml")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: ")


def test_sigterm_while_the_workers_start_is_an_interrupt(
    study: Path, tmp_path: Path, capsys, monkeypatch
) -> None:
    """SIGTERM while `pipeline study` starts its workers (before the study's own handling)
    waits until they have started, then stops the command as an interrupt: exit 143 and
    'Interrupted (SIGTERM).', no run computed (it used to kill the process outright, and
    loky's resource tracker then warned of the semaphores the dead parent left)."""
    import os
    import signal
    import time

    from pipeline.execution import pool

    started: list[int] = []

    def start_then_signal(jobs: int) -> int:
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)  # the handler has run by now: the signal is held, not raised here
        started.append(jobs)
        return jobs

    monkeypatch.setattr(pool, "start_workers", start_then_signal)
    monkeypatch.setattr(pool, "end_workers_at_exit", lambda: None)
    monkeypatch.setattr(pool, "worth_starting", lambda *args: True)
    results = tmp_path / "results"
    before = signal.getsignal(signal.SIGTERM)
    status = main(["study", str(study), "--results", str(results), "--jobs", "2", "--quiet"])
    assert status == 128 + signal.SIGTERM
    assert started == [2]
    assert capsys.readouterr().err.strip().splitlines()[-1] == "Interrupted (SIGTERM)."
    assert not (results / "clitest" / "summary.parquet").exists()
    assert signal.getsignal(signal.SIGTERM) == before  # the command's handlers are gone
