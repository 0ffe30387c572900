"""Damaged metadata of a results folder: set aside on the next run and rebuilt, nothing lost."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.errors import ResultsCorruptedError
from pipeline.storage import (
    CorruptPartWarning,
    completed_run_ids,
    read_manifest,
    repair,
    write_manifest,
    write_runs,
    write_summary,
)


def _row(run_id: str) -> dict[str, object]:
    return {"run_id": run_id, "status": "ok", "error": "", "elapsed_s": 0.1, "n_steps": 1,
            "n_rhs": 1, "rock.wob_kn": 1.0}  # fmt: skip


def _damage(path: Path, how: str) -> None:
    if path.is_dir():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)
    if how == "directory":
        path.mkdir()
    else:
        path.write_bytes(b"\xff\xfe\x00{not utf-8")


@pytest.mark.parametrize(
    ("name", "how"),
    [("manifest.json", "bytes"), ("study.yaml", "bytes"), ("manifest.json", "directory"),
     ("summary.parquet", "directory"), ("study.yaml", "directory")],
)  # fmt: skip
def test_repair_sets_damaged_metadata_aside(tmp_path: Path, name: str, how: str) -> None:
    """repair() moves the damaged file to NAME.corrupt with a warning naming it; the
    parts (both runs) stay."""
    write_runs(tmp_path, [_row("a"), _row("b")])
    write_summary(tmp_path, {"study": "s"})
    write_manifest(tmp_path, {"counts": {"total": 2}})
    (tmp_path / "study.yaml").write_text("name: s\n")
    _damage(tmp_path / name, how)
    with pytest.warns(CorruptPartWarning, match=rf"moving aside .*{name}"):
        repair(tmp_path)
    assert not (tmp_path / name).exists()
    assert (tmp_path / f"{name}.corrupt").exists()
    assert completed_run_ids(tmp_path) == {"a", "b"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        repair(tmp_path)  # nothing left to set aside


def test_an_undecodable_manifest_reads_as_corrupted(tmp_path: Path) -> None:
    """read_manifest names the file (no UnicodeDecodeError, no IsADirectoryError)."""
    _damage(tmp_path / "manifest.json", "bytes")
    with pytest.raises(ResultsCorruptedError, match="manifest.json"):
        read_manifest(tmp_path)
    _damage(tmp_path / "manifest.json", "directory")
    with pytest.raises(ResultsCorruptedError, match="manifest.json"):
        read_manifest(tmp_path)


@pytest.mark.slow
def test_a_study_recovers_from_each_damage_on_its_next_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A 4-run stability study; each damage in turn: the rerun exits 0, computes nothing,
    and the folder again holds a readable manifest, study.yaml and summary of 4 rows."""
    study = tmp_path / "dm.yaml"
    study.write_text(
        "name: dm\nanalysis: stability\ngrid:\n  rock.wob_kn: [80, 120]\n"
        "  top_drive.target_rpm: [60, 100]\n"
    )
    results = tmp_path / "results"
    argv = ["study", str(study), "--results", str(results), "--quiet"]
    assert main(argv) == 0
    directory = results / "dm"
    damages = [("manifest.json", "bytes"), ("study.yaml", "bytes"),
               ("manifest.json", "directory"), ("summary.parquet", "directory")]  # fmt: skip
    for name, how in damages:
        _damage(directory / name, how)
        capsys.readouterr()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CorruptPartWarning)
            assert main(argv) == 0
        assert "0 computed, 4 already stored" in capsys.readouterr().out
        assert read_manifest(directory)["counts"]["total"] == 4
        assert (directory / "study.yaml").read_text() == study.read_text()
        assert main(["query", str(directory), "SELECT count(*) AS n FROM runs", "--csv"]) == 0
        assert capsys.readouterr().out.split() == ["n", "4"]
