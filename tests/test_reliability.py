"""Reliability of results: only the current study's runs, damage found and repaired, hostile
input refused. Real studies (2-s simulations) through the command line, real files."""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipeline.cli import main
from pipeline.storage import part_files, read_summary, read_timeseries, timeseries_files

STUDY = """\
name: rel
base:
  simulation.duration_s: {duration}
grid:
  rock.wob_kn: {wobs}
outputs:
  timeseries_dt_s: {dt}
"""


def _write(path: Path, duration: float = 2, wobs: str = "[100, 120, 140]", dt: float = 0.1) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(STUDY.format(duration=duration, wobs=wobs, dt=dt))
    return path


def _study(path: Path, results: Path, *extra: str) -> int:
    argv = ["study", str(path), "--results", str(results), "--jobs", "1", "--quiet", *extra]
    return main(argv)


def _query(results: Path, sql: str, capsys: pytest.CaptureFixture[str]) -> list[str]:
    assert main(["query", "rel", sql, "--csv", "--results", str(results)]) == 0
    return capsys.readouterr().out.split()


@pytest.fixture()
def done(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[Path, Path]:
    """A complete 3-run study with histories: (study file, results root)."""
    path, results = _write(tmp_path / "studies" / "rel.yaml"), tmp_path / "results"
    assert _study(path, results) == 0
    capsys.readouterr()
    return path, results


@pytest.mark.slow  # runs a real study
def test_a_changed_study_sets_its_old_runs_aside(done, capsys) -> None:
    """A changed base value changes every run id: the rerun says it set the 3 old runs aside
    (in stale/), and summary, `runs` and `timeseries` hold only the 3 new ones, once each."""
    path, results = done
    _write(path, duration=3)
    assert _study(path, results) == 0
    out = capsys.readouterr().out
    assert "set aside 3 stored runs" in out and "delete that folder to prune them" in out
    summary = read_summary(results / "rel")
    assert len(summary) == 3 and set(summary["simulation.duration_s"]) == {3.0}
    assert _query(results, "SELECT count(*) AS n FROM runs", capsys) == ["n", "3"]
    ids = _query(results, "SELECT DISTINCT run_id FROM timeseries ORDER BY 1", capsys)[1:]
    assert ids == sorted(summary["run_id"])
    stale = list((results / "rel" / "stale").glob("*/parts/*.parquet"))
    assert sum(pq.read_table(p).num_rows for p in stale) == 3


@pytest.mark.slow  # runs a real study
def test_a_changed_timeseries_step_recomputes_instead_of_mixing(tmp_path, capsys) -> None:
    """One run stored with histories every 0.1 s; the study then grows to 2 runs at 0.5 s:
    the stored run is set aside and recomputed, and every stored history steps by 0.5 s."""
    path, results = _write(tmp_path / "rel.yaml", wobs="[100]"), tmp_path / "results"
    assert _study(path, results) == 0
    _write(path, wobs="[100, 120]", dt=0.5)
    assert _study(path, results) == 0
    assert "set aside 1 stored runs" in capsys.readouterr().out
    histories = read_timeseries(results / "rel")
    assert histories["run_id"].nunique() == 2
    for _, run in histories.groupby("run_id"):
        assert np.allclose(np.diff(run["t_s"]), 0.5)


@pytest.mark.slow  # runs a real study
def test_runs_stored_under_older_metrics_are_recomputed(done, capsys, monkeypatch) -> None:
    """Every part records the metrics version it was computed with; a study rerun under a
    newer version sets those runs aside (in stale/) and computes them again, and a rerun
    under the same version recomputes nothing. A part that records no version counts as
    version 1."""
    from pipeline.execution import session
    from pipeline.metrics.names import METRICS_VERSION
    from pipeline.storage.commit import part_meta
    from pipeline.storage.stale import UNRECORDED_METRICS_VERSION

    path, results = done

    def versions() -> set[int]:
        return {part_meta(pq.read_table(p))["metrics_version"] for p in part_files(results / "rel")}

    assert versions() == {METRICS_VERSION}
    assert _study(path, results) == 0
    assert "set aside" not in capsys.readouterr().out
    monkeypatch.setattr(session, "METRICS_VERSION", METRICS_VERSION + 1)  # the study session's
    assert _study(path, results) == 0
    assert "set aside 3 stored runs" in capsys.readouterr().out
    assert versions() == {METRICS_VERSION + 1}
    assert len(read_summary(results / "rel")) == 3
    assert UNRECORDED_METRICS_VERSION == 1 < METRICS_VERSION


@pytest.mark.slow  # runs a real study
def test_two_files_of_one_name_are_noted(done, capsys) -> None:
    """A second file with the same `name:` and another base: the rerun notes the other file
    on stderr, and the first file's runs are set aside, not mixed in."""
    path, results = done
    other = _write(path.parent / "copy.yaml", duration=3)
    assert _study(other, results) == 0
    captured = capsys.readouterr()
    assert "a different file with the same name" in captured.err and str(path) in captured.err
    assert len(read_summary(results / "rel")) == 3


def _damage_a_metric_page(part: Path) -> None:
    """Flip bytes inside the data page of a metric column; run_id stays readable."""
    meta = pq.ParquetFile(part).metadata
    names = [meta.schema.column(i).name for i in range(meta.num_columns)]
    column = meta.row_group(0).column(names.index("rop_mean_m_h"))
    offset = column.data_page_offset + column.total_compressed_size - 4  # the page data
    data = bytearray(part.read_bytes())
    data[offset : offset + 4] = bytes(b ^ 0xFF for b in data[offset : offset + 4])
    part.write_bytes(bytes(data))


@pytest.mark.slow  # runs a real study
def test_a_damaged_part_is_recomputed_not_trusted(done, capsys) -> None:
    """A part whose run_id column reads but whose metric page is damaged: list no longer says
    complete, the rerun recomputes its run (1 computed), --force works, summary has 3 rows."""
    path, results = done
    part = part_files(results / "rel")[0]
    _damage_a_metric_page(part)
    assert pq.read_table(part, columns=["run_id"]).num_rows == 1  # the condition
    assert main(["list", "--results", str(results), "--studies", str(path.parent)]) == 0
    assert "partial 2 of 3" in capsys.readouterr().out
    assert _study(path, results) == 0
    assert "(1 computed, 2 already stored)" in capsys.readouterr().out
    assert _study(path, results, "--force") == 0
    assert len(read_summary(results / "rel")) == 3


@pytest.mark.slow  # runs a real study
def test_a_deleted_timeseries_file_is_noticed(done, capsys) -> None:
    """Histories are part of a stored run: delete one timeseries file and the rerun
    recomputes that run; all 3 runs have histories again."""
    path, results = done
    timeseries_files(results / "rel")[1].unlink()
    assert _study(path, results) == 0
    assert "(1 computed, 2 already stored)" in capsys.readouterr().out
    assert read_timeseries(results / "rel")["run_id"].nunique() == 3


@pytest.mark.slow  # runs a real study
def test_a_copied_part_adds_no_rows_and_a_broken_file_is_skipped(done, capsys) -> None:
    """A part and its histories copied under a newer name: the timeseries view still has one
    history per run. Then an unreadable timeseries file: `SELECT count(*) FROM runs` still
    answers, with a warning naming the file."""
    path, results = done
    directory = results / "rel"
    rows = _query(results, "SELECT count(*) AS n FROM timeseries", capsys)[1]
    part, histories = part_files(directory)[0], timeseries_files(directory)[0]
    copy = f"part-{time.time_ns():020d}-1-copy.parquet"
    shutil.copy(part, part.with_name(copy))
    shutil.copy(histories, histories.with_name(copy))
    assert _query(results, "SELECT count(*) AS n FROM timeseries", capsys)[1] == rows
    broken = timeseries_files(directory)[1]
    broken.write_bytes(b"not parquet at all")
    assert _query(results, "SELECT count(*) AS n FROM runs", capsys) == ["n", "3"]
    assert main(["query", "rel", "SELECT count(*) FROM runs", "--results", str(results)]) == 0
    assert f"Warning: skipping unreadable file {broken}" in capsys.readouterr().err


@pytest.mark.slow  # runs a real study
@pytest.mark.parametrize(
    "sql",
    [
        "COPY (SELECT 1) TO '{outside}'",
        "SELECT * FROM read_text('/etc/hostname')",
        "ATTACH '{outside}.db' AS other",
        "INSTALL httpfs",
        "SET enable_external_access = true",
        "CREATE TABLE t AS SELECT 1",
    ],
)
def test_query_is_sandboxed_by_default(done, tmp_path, capsys, sql: str) -> None:
    """Writing, reading outside the study, attaching, installing and reconfiguring all exit
    2 with one line and leave no file behind."""
    _, results = done
    outside = tmp_path / "outside.csv"
    status = main(["query", "rel", sql.format(outside=outside), "--results", str(results)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("Error: SQL:")
    assert not list(tmp_path.glob("outside*"))


@pytest.mark.slow  # runs a real study
def test_unsafe_sql_lifts_the_sandbox_and_empty_sql_is_refused(done, tmp_path, capsys) -> None:
    """--unsafe-sql lets COPY write a file; an empty or comment-only query exits 2."""
    _, results = done
    outside = tmp_path / "out.csv"
    argv = ["query", "rel", f"COPY (SELECT 1 AS a) TO '{outside}'", "--results", str(results)]
    assert main([*argv, "--unsafe-sql"]) == 0 and outside.read_text().split() == ["a", "1"]
    for sql in ("", "   ", "-- nothing"):
        assert main(["query", "rel", sql, "--results", str(results)]) == 2
        assert capsys.readouterr().err.startswith("Error: SQL:")


BOMB = (
    "name: bomb\na0: &a0 [x, x, x, x, x, x, x, x, x, x]\n"
    + "".join(f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]\n" for i in range(1, 8))
    + "grid:\n  rock.wob_kn: *a7\n"
)


def test_hostile_yaml_is_refused_quickly_and_briefly(tmp_path, capsys) -> None:
    """A ~600-byte file whose aliases expand to 10^8 values: refused in well under a second
    with a message under 600 characters; `pipeline list` with it in studies/ answers at
    once. A merge key (<<) gets its own message."""
    studies = tmp_path / "studies"
    studies.mkdir()
    (studies / "bomb.yaml").write_text(BOMB)
    assert len(BOMB) < 1000
    started = time.process_time()
    assert main(["study", str(studies / "bomb.yaml"), "--dry-run"]) == 2
    assert time.process_time() - started < 2.0
    err = capsys.readouterr().err.strip()
    assert "aliases" in err and len(err) < 600
    assert main(["list", "--studies", str(studies), "--results", str(tmp_path / "r")]) == 0
    assert "invalid:" in capsys.readouterr().out
    (studies / "merge.yaml").write_text(
        "name: merge\nbase: &b\n  rock.wob_kn: 100\ngrid:\n  <<: *b\n"
    )
    assert main(["study", str(studies / "merge.yaml"), "--dry-run"]) == 2
    assert "merge keys (<<) are not supported" in capsys.readouterr().err


def test_long_values_are_cut_in_messages(tmp_path, capsys) -> None:
    """A 100 000-character value in a bad place: the error line is cut below 600 characters;
    a 100 000-digit integer is an invalid-YAML error, not a traceback."""
    path = tmp_path / "long.yaml"
    path.write_text(f"name: long\ndescription: [{'x' * 100_000}]\n")
    assert main(["study", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("Error:") and len(err) < 600 and err.endswith("…")
    path.write_text(f"name: long\nbase:\n  rock.wob_kn: {'9' * 100_000}\n")
    assert main(["study", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("Error:") and "invalid YAML" in err and len(err) < 600


def test_small_input_rules(tmp_path, capsys) -> None:
    """A name starting with '-', a repeated --set, and a run whose outputs exceed the memory
    budget (10^6 s at 0.01 s) are refused with exit 2 naming what to change."""
    path = tmp_path / "s.yaml"
    path.write_text("name: -rf\n")
    assert main(["study", str(path), "--dry-run"]) == 2
    assert "not starting with -" in capsys.readouterr().err
    argv = ["simulate", "--set", "rock.wob_kn=100", "--set", "rock.wob_kn=120"]
    assert main(argv) == 2
    assert "--set rock.wob_kn is given twice" in capsys.readouterr().err
    path.write_text("name: huge\nbase:\n  simulation.duration_s: 1000000\n")
    assert main(["study", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "base.simulation.duration_s" in err and "simulation.output_dt_s" in err
    assert "GiB" in err and "--max-run-memory" in err
    assert main(["study", str(path), "--dry-run", "--max-run-memory", "64"]) == 0


@pytest.mark.slow  # runs a real study
def test_file_system_errors_exit_2_with_one_line(done, tmp_path, capsys) -> None:
    """--results that is a file, and a study name too long for the file system: exit 2 and
    one `Error:` line (not a traceback and exit 1)."""
    path, _ = done
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("x")
    assert _study(path, not_a_dir) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("Error:")
    long = tmp_path / "long.yaml"
    long.write_text(f"name: {'n' * 300}\n")
    assert _study(long, tmp_path / "results") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "too long" in err[0].lower()


@contextlib.contextmanager
def _unwritable(directory: Path) -> Iterator[None]:
    """``directory`` and everything in it made unwritable for this process, then restored.

    A user loses write permission (chmod); root ignores permissions, so for root every
    file and folder is made immutable (``chattr +i``: even root gets EPERM). Skips, with
    the reason, when neither can be done here.
    """
    paths = [directory, *directory.rglob("*")]
    if os.geteuid() != 0:
        for p in paths:
            if p.is_dir():
                p.chmod(stat.S_IRUSR | stat.S_IXUSR)
        try:
            yield
        finally:
            for p in paths:
                if p.is_dir():
                    p.chmod(stat.S_IRWXU)
        return
    chattr = shutil.which("chattr")
    if chattr is None:
        pytest.skip("running as root and no chattr to make a folder immutable")
    made = subprocess.run([chattr, "-R", "+i", str(directory)], capture_output=True, text=True)
    try:
        if made.returncode != 0:
            pytest.skip(f"running as root and chattr +i refused: {made.stderr.strip()}")
        probe = directory / "probe"
        try:
            probe.write_text("x")
        except PermissionError:
            pass
        else:
            probe.unlink()
            pytest.skip("running as root and chattr +i left the folder writable")
        yield
    finally:
        subprocess.run([chattr, "-R", "-i", str(directory)], capture_output=True, check=False)


def _listing(directory: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(directory)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in directory.rglob("*")}  # fmt: skip


@pytest.mark.slow  # runs a real study and builds its report
def test_a_read_only_complete_study_is_read_reported_and_queried(done, tmp_path, capsys) -> None:
    """A complete study in a folder this process cannot write (chmod, or chattr +i when run
    as root): the rerun exits 0 writing nothing, the query answers, `report` without --out
    exits 2 with one line naming the folder and --out, `report --out DIR` writes both files
    to DIR and nothing in the results; a new study under an unwritable --results exits 2."""
    path, results = done
    directory = results / "rel"
    before = _listing(results)
    out = tmp_path / "elsewhere" / "report"
    with _unwritable(directory):
        assert _study(path, results) == 0
        assert "nothing was written" in "".join(capsys.readouterr())
        assert _query(results, "SELECT count(*) AS n FROM runs", capsys) == ["n", "3"]
        assert main(["report", "rel", "--results", str(results)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("Error:"), err
        assert str(directory) in err[0] and "not writable" in err[0] and "--out" in err[0]
        assert main(["report", "rel", "--results", str(results), "--out", str(out)]) == 0
        said = capsys.readouterr().out
        assert f"wrote {out / 'report.html'} and {out / 'report.pdf'}" in said
        assert "index.html" not in said
        assert (out / "report.html").stat().st_size > 10_000
        assert (out / "report.pdf").read_bytes().startswith(b"%PDF")
        assert _listing(results) == before  # nothing written, the index included
    other = _write(tmp_path / "other" / "rel.yaml")
    with _unwritable(results):
        assert _study(other, results / "new") == 2  # a folder it cannot create
        assert capsys.readouterr().err.startswith("Error:")


@pytest.mark.slow  # runs a real study
def test_retry_failed_recomputes_only_the_failed_runs(tmp_path, capsys) -> None:
    """A divergence limit fails every run; with the limit lifted, --retry-failed recomputes
    exactly the failed runs (3 computed) and a plain rerun computes none."""
    path = tmp_path / "r.yaml"
    text = STUDY.format(duration=2, wobs="[100, 120, 140]", dt=0.1)
    results = tmp_path / "results"
    failing = text.replace("  simulation.duration_s: 2", "  simulation.duration_s: 2\n"
                           "  simulation.divergence_rpm: 50")  # fmt: skip
    path.write_text(failing)
    assert _study(path, results) == 1
    assert _study(path, results) == 1 and "(0 computed" in capsys.readouterr().out
    assert _study(path, results, "--retry-failed") == 1
    assert "(3 computed, 0 already stored)" in capsys.readouterr().out


def test_a_part_without_a_metrics_version_counts_as_version_one(tmp_path) -> None:
    """Parts written before versions were kept record none: under version 2 their runs
    are set aside; under version 1, or without a version to check, they stay."""
    from pipeline import storage

    rows = [{"run_id": f"r{k}", "status": "ok", "error": "", "elapsed_s": 1.0, "n_steps": 1,
             "n_rhs": 1, "rop_mean_m_h": 17.0} for k in range(2)]  # fmt: skip
    for version, kept in ((None, 2), (1, 2), (2, 0)):
        directory = tmp_path / f"v{version}"
        storage.write_runs(directory, rows)
        moved = storage.set_aside_stale(directory, {"r0", "r1"}, None, metrics_version=version)
        assert moved.runs == 2 - kept
        assert len(storage.completed_run_ids(directory)) == kept
