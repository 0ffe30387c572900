"""Bad ``sensitivity:`` and ``optimize:`` sections: exit 2, one line naming the file and key."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.cli import main

BASE = "name: bad\nbase:\n  simulation.duration_s: 5\n"
SENSITIVITY = """\
sensitivity:
  method: sobol
  n: 16
  ranges: {rock.wob_kn: [80, 160], top_drive.target_rpm: [60, 140]}
  outputs: [rop_mean_m_h]
"""
OPTIMIZE = """\
optimize:
  variables: {excitation.frequency_rad_s: [0.05, 2.0], excitation.amplitude_kn: [0, 40]}
  objective: {maximize: rop_mean_m_h}
  subject_to: {stick_slip_severity: {max: 0.5}}
  budget: 40
"""

CASES = [
    # (section, old, new, key the message names, words it contains)
    (SENSITIVITY, "rock.wob_kn:", "rock.wobb_kn:", "sensitivity.ranges.rock.wobb_kn", "wob_kn"),
    (SENSITIVITY, "[80, 160]", "[160, 160]", "sensitivity.ranges.rock.wob_kn", "empty range"),
    (SENSITIVITY, "[rop_mean_m_h]", "[rop_max]", "sensitivity.outputs[0]", "not a metric"),
    (SENSITIVITY, "n: 16", "n: 20", "sensitivity.n", "power of 2"),
    (SENSITIVITY, "method: sobol", "method: morris", "sensitivity.method", "sobol"),
    (SENSITIVITY, "n: 16", "n: 0", "sensitivity.n", ">= 2"),
    (
        SENSITIVITY,
        "outputs: [rop_mean_m_h]",
        "outputs: [regime]",
        "sensitivity.outputs[0]",
        "not a metric",
    ),
    (
        OPTIMIZE,
        "excitation.amplitude_kn:",
        "excitation.amplitud_kn:",
        "optimize.variables.excitation.amplitud_kn",
        "amplitude_kn",
    ),
    (OPTIMIZE, "[0, 40]", "[40, 0]", "optimize.variables.excitation.amplitude_kn", "empty range"),
    (
        OPTIMIZE,
        "{maximize: rop_mean_m_h}",
        "{maximize: rop_best}",
        "optimize.objective.maximize",
        "not a numeric metric",
    ),
    (
        OPTIMIZE,
        "{maximize: rop_mean_m_h}",
        "{biggest: rop_mean_m_h}",
        "optimize.objective.biggest",
        "maximize",
    ),
    (OPTIMIZE, "budget: 40", "budget: 0", "optimize.budget", ">= 1"),
    (OPTIMIZE, "budget: 40", "budget: -5", "optimize.budget", ">= 1"),
    (
        OPTIMIZE,
        "stick_slip_severity:",
        "stick_severity:",
        "optimize.subject_to.stick_severity",
        "unknown metric",
    ),
    (
        OPTIMIZE,
        "{max: 0.5}",
        "{maxi: 0.5}",
        "optimize.subject_to.stick_slip_severity.maxi",
        "valid keys",
    ),
    (
        OPTIMIZE,
        "{max: 0.5}",
        "{min: 0.6, max: 0.5}",
        "optimize.subject_to.stick_slip_severity",
        "larger than max",
    ),
    (OPTIMIZE, "  budget: 40\n", "", "optimize.budget", "missing"),
    (OPTIMIZE, "{max: 0.5}}", "{max: 0.5}, valid: 3}", "optimize.subject_to.valid", "flag"),
    (
        OPTIMIZE,
        "{maximize: rop_mean_m_h}",
        "{maximize: rop_mean_m_h, subject_to: {}}",
        "optimize.objective.subject_to",
        "optimize.subject_to",
    ),
    (OPTIMIZE, "budget: 40", "budget: 40\n  batch: 0", "optimize.batch", ">= 1"),
]


@pytest.mark.parametrize(("section", "old", "new", "key", "words"), CASES,
                         ids=[f"{c[3]}:{c[4]}" for c in CASES])  # fmt: skip
def test_bad_section_exits_2_naming_file_and_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], section: str, old: str, new: str,
    key: str, words: str,
) -> None:  # fmt: skip
    """The one error line starts with the file path, then the key path, then says why."""
    assert old in section
    path = tmp_path / "bad.yaml"
    path.write_text(BASE + section.replace(old, new))
    status = main(["study", str(path), "--results", str(tmp_path / "results"), "--dry-run"])
    assert status == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"Error: {path}: {key}: "), lines[0]
    assert words in lines[0], lines[0]
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("extra", [
    "grid:\n  rock.wob_kn: [100, 120]\n",
    OPTIMIZE,
])  # fmt: skip
def test_sensitivity_stands_alone(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                  extra: str) -> None:  # fmt: skip
    path = tmp_path / "bad.yaml"
    path.write_text(BASE + SENSITIVITY + extra)
    assert main(["study", str(path), "--dry-run"]) == 2
    assert f"{path}: sensitivity: stands alone" in capsys.readouterr().err


def test_grid_beside_optimize_only_over_its_variables(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """A starting grid over a parameter that is not a variable is refused."""
    path = tmp_path / "bad.yaml"
    path.write_text(BASE + OPTIMIZE + "grid:\n  rock.wob_kn: [100, 120]\n")
    assert main(["study", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert f"{path}: optimize: " in err and "rock.wob_kn" in err


def test_variable_also_in_base_is_refused(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "bad.yaml"
    path.write_text(BASE + "  excitation.amplitude_kn: 10\n" + OPTIMIZE)
    assert main(["study", str(path), "--dry-run"]) == 2
    assert "optimize.variables.excitation.amplitude_kn: " in capsys.readouterr().err


def test_dry_runs_describe_both_sections(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Dry runs: the sensitivity study lists its 16 x 4 = 64 runs; the optimization its plan."""
    path = tmp_path / "ok.yaml"
    path.write_text(BASE + SENSITIVITY)
    assert main(["study", str(path), "--results", str(tmp_path), "--dry-run"]) == 0
    assert "64 runs: 0 already done" in capsys.readouterr().out
    path.write_text(BASE + OPTIMIZE)
    assert main(["study", str(path), "--results", str(tmp_path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "maximize rop_mean_m_h, budget 40 evaluations in batches of 8" in out
    assert "stick_slip_severity <= 0.5" in out
