"""``pipeline simulate``: one run on the command line — table, JSON, Parquet, PNG, user errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.metrics import METRIC_NAMES
from pipeline.model.result import TIMESERIES_NAMES

SHORT = ["--set", "simulation.duration_s=5"]  #: 5 s at the default 0.01 s output step: 501 samples


def _reject_constant(token: str) -> None:
    raise ValueError(f"non-standard JSON constant {token}")


def test_table_lists_every_metric_with_its_unit(capsys: pytest.CaptureFixture[str]) -> None:
    """The default output: a header, then one row per metric (all of METRIC_NAMES, in order) with
    the unit from the name's suffix: rop_mean_m_h in m/h, bit_rpm_max in RPM, tob_max_knm in kN·m,
    wob_mean_kn = 120 kN (no excitation keeps the static WOB), regime with no unit."""
    assert main(["simulate", *SHORT]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["metric", "value", "unit"]
    rows = {line.split()[0]: line.split()[1:] for line in lines[1 : 1 + len(METRIC_NAMES)]}
    assert list(rows) == list(METRIC_NAMES)
    assert rows["rop_mean_m_h"][1] == "m/h"
    assert rows["bit_rpm_max"][1] == "RPM"
    assert rows["tob_max_knm"][1] == "kN·m"
    assert rows["oscillation_period_s"][1] == "s"
    assert rows["wob_mean_kn"] == ["120", "kN"]
    assert len(rows["regime"]) == 1  # a label, no unit
    # every value column lines up: the values end in the same column
    ends = {line.index(line.split()[1]) + len(line.split()[1]) for line in lines[1:25]}
    assert len(ends) == 1


def test_json_has_every_metric_and_run_facts(capsys: pytest.CaptureFixture[str]) -> None:
    """``--json``: one standard JSON object (no NaN token) with every METRIC_NAMES key plus status
    "ok", message "", wall_time_s >= 0, n_steps and n_rhs > 0; without excitation
    locking_ratio is NaN, printed as null; 5 s hold no settled limit cycle (~22 s), so the
    run's flags say settled false, valid false (real JSON booleans)."""
    assert main(["simulate", *SHORT, "--json"]) == 0
    out = capsys.readouterr().out
    assert len(out.strip().splitlines()) == 1
    data = json.loads(out, parse_constant=_reject_constant)
    assert set(METRIC_NAMES) <= set(data)
    assert set(data) - set(METRIC_NAMES) == {"status", "message", "wall_time_s", "n_steps", "n_rhs"}
    assert data["status"] == "ok" and data["message"] == ""
    assert data["wall_time_s"] >= 0 and data["n_steps"] > 0 and data["n_rhs"] > data["n_steps"]
    assert data["locking_ratio"] is None
    assert data["settled"] is False and data["valid"] is False
    assert data["wob_mean_kn"] == pytest.approx(120.0)
    assert isinstance(data["regime"], str)


def test_out_writes_the_full_history_as_parquet(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--out``: a Parquet file with exactly the TIMESERIES_NAMES columns, in order, and
    duration/output_dt + 1 = 2/0.02 + 1 = 101 rows; t_s runs 0 … 2 s; no temporary file left."""
    out = tmp_path / "sub" / "run.parquet"
    argv = ["simulate", "--set", "simulation.duration_s=2", "--set", "simulation.output_dt_s=0.02"]
    assert main([*argv, "--out", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    frame = pd.read_parquet(out)
    assert list(frame.columns) == list(TIMESERIES_NAMES)
    assert len(frame) == 101
    assert frame["t_s"].iloc[0] == 0.0 and frame["t_s"].iloc[-1] == pytest.approx(2.0)
    assert frame["top_rpm"].iloc[0] == pytest.approx(70.0)  # every node starts at 70 RPM
    assert sorted(p.name for p in out.parent.iterdir()) == ["run.parquet"]


def test_plot_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--plot``: a non-trivial PNG file (PNG signature, > 10 kB for four panels)."""
    png = tmp_path / "run.png"
    assert main(["simulate", *SHORT, "--plot", str(png)]) == 0
    capsys.readouterr()
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 10_000


@pytest.mark.parametrize(
    ("setting", "expected"),
    [
        ("rock.wob=100", ["unknown parameter `rock.wob`", "rock.wob_kn"]),
        ("top_drive.kp=fast", ["`top_drive.kp`", "a number", "'fast'"]),
        ("string.n_elements=0", ["`string.n_elements`", "integer >= 1", "0"]),
        ("string.n_elements=2.5", ["`string.n_elements`", "an integer", "'2.5'"]),
        ("rock.rop_law=cubic", ["`rock.rop_law`", "linear, regularized", "'cubic'"]),
        ("rock.wob_kn", ["NAME=VALUE", "'rock.wob_kn'"]),
        ("=5", ["NAME=VALUE", "'=5'"]),
    ],
)
def test_bad_input_exits_2_with_one_line(
    setting: str, expected: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    """A bad --set exits with status 2 before simulating, printing one ``Error: ...`` line on
    stderr that names the parameter and what is allowed (unknown names get the close match)."""
    assert main(["simulate", "--set", setting]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: ")
    for part in expected:
        assert part in lines[0]


def test_failed_simulation_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A run that diverges (divergence_rpm = 50 while the nodes start at 70 RPM) prints the
    solver's reason on stderr, writes no --out file and exits with status 1."""
    out = tmp_path / "run.parquet"
    argv = ["simulate", *SHORT, "--set", "simulation.divergence_rpm=50", "--out", str(out)]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.startswith("Simulation failed: ") and "50 RPM" in err
    assert not out.exists()


def test_unwritable_out_is_a_user_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--out`` naming a directory: status 2 and one line naming the option and the path
    (after the warnings that a 1-s run is neither settled nor valid, printed first)."""
    assert main(["simulate", "--set", "simulation.duration_s=1", "--out", str(tmp_path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in lines if not line.startswith("Warning: ")]
    assert len(errors) == 1 and errors[0].startswith("Error: --out") and str(tmp_path) in errors[0]


def test_overrides_reach_the_model(capsys: pytest.CaptureFixture[str]) -> None:
    """``--set rock.wob_kn=100``: without excitation the WOB stays at its static value, so
    wob_min_kn = wob_max_kn = 100 exactly (to solver round-off)."""
    assert main(["simulate", *SHORT, "--set", "rock.wob_kn=100", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert math.isclose(data["wob_min_kn"], 100.0, rel_tol=1e-9)
    assert math.isclose(data["wob_max_kn"], 100.0, rel_tol=1e-9)
