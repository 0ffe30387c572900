"""Global sensitivity: the Saltelli design, Sobol indices and the ``sensitivity:`` section."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.execution.runner import run_study
from pipeline.report.data.sobol import indices_from_summary
from pipeline.storage import read_summary
from pipeline.study import parse_study
from pipeline.study.sensitivity import SensitivityDesign, sobol_indices

ISHIGAMI_A, ISHIGAMI_B = 7.0, 0.1


def _ishigami(x: np.ndarray) -> np.ndarray:
    return (
        np.sin(x[:, 0])
        + ISHIGAMI_A * np.sin(x[:, 1]) ** 2
        + ISHIGAMI_B * x[:, 2] ** 4 * np.sin(x[:, 0])
    )


def _ishigami_exact() -> tuple[np.ndarray, np.ndarray]:
    """Closed-form S1 and ST of the Ishigami function on [-π, π]³ (Sobol' & Levitan 1999)."""
    a, b, pi = ISHIGAMI_A, ISHIGAMI_B, math.pi
    v1 = 0.5 * (1 + b * pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * pi**8 * (1 / 18 - 1 / 50)
    total_variance = v1 + v2 + v13
    first = np.array([v1, v2, 0.0]) / total_variance
    total = np.array([v1 + v13, v2, v13]) / total_variance
    return first, total


def test_ishigami_indices_match_the_closed_form() -> None:
    """Sample → evaluate → analyze on Ishigami (a=7, b=0.1), N = 1024.

    Exact: S1 = (0.3139, 0.4424, 0), ST = (0.5576, 0.4424, 0.2437). Each estimate is
    within 0.03 of it (about 2σ of the N = 1024 estimators), its bootstrap interval
    (95 %) covers it, and the ranking by total index is x1, x2, x3.
    """
    design = SensitivityDesign(
        n=1024, seed=3, ranges={f"x{i}": (-math.pi, math.pi) for i in (1, 2, 3)}, outputs=("f",)
    )
    x = design.matrix()
    assert x.shape == (1024 * 5, 3)
    result = sobol_indices(design, "f", _ishigami(x))
    first, total = _ishigami_exact()
    np.testing.assert_allclose(first, [0.3139, 0.4424, 0.0], atol=5e-4)
    np.testing.assert_allclose(total, [0.5576, 0.4424, 0.2437], atol=5e-4)
    assert np.all(np.abs(result.first - first) < 0.03), result.first
    assert np.all(np.abs(result.total - total) < 0.03), result.total
    assert np.all(np.abs(result.first - first) <= result.first_conf)
    assert np.all(np.abs(result.total - total) <= result.total_conf)
    assert result.ranking() == ["x1", "x2", "x3"]
    assert result.n_used == result.n_total == 1024


def test_a_failed_run_drops_its_block_only() -> None:
    """One NaN output leaves out its base sample's block: N - 1 samples used, indices finite."""
    design = SensitivityDesign(
        n=256, seed=1, ranges={f"x{i}": (-math.pi, math.pi) for i in (1, 2, 3)}, outputs=("f",)
    )
    y = _ishigami(design.matrix())
    y[7] = np.nan
    result = sobol_indices(design, "f", y)
    assert result.n_used == 255 and np.all(np.isfinite(result.total))


def test_a_constant_output_has_zero_indices() -> None:
    """An output no input changes: every index 0 (not NaN from 0/0)."""
    design = SensitivityDesign(n=16, seed=0, ranges={"a": (0.0, 1.0), "b": (0.0, 1.0)},
                               outputs=("c",))  # fmt: skip
    result = sobol_indices(design, "c", np.full(design.n_rows, 4.2))
    assert np.all(result.total == 0) and np.all(result.first == 0)


SENSITIVITY_STUDY = """\
name: sens_test
description: WOB and speed matter; the excitation frequency does not without amplitude.
base:
  simulation.duration_s: 10
  string.n_elements: 3
  metrics.window_start_s: 2
  excitation.amplitude_kn: 0
sensitivity:
  method: sobol
  n: 16
  seed: 2
  ranges:
    rock.wob_kn: [100, 140]
    top_drive.target_rpm: [80, 120]
    excitation.frequency_rad_s: [0.1, 1.0]
  outputs: [rop_mean_m_h, bit_rpm_mean]
  resamples: 200
outputs:
  timeseries: false
"""


def test_section_expands_to_the_saltelli_rows() -> None:
    """N = 16, D = 3: 16 × 5 = 80 design rows, one run each, every row mapped to its run."""
    spec = parse_study(SENSITIVITY_STUDY)
    assert spec.sensitivity is not None
    assert len(spec.sensitivity.row_run_ids) == 80
    assert len(spec.runs) == len(set(spec.sensitivity.row_run_ids)) == 80
    assert set(spec.axes) == {"rock.wob_kn", "top_drive.target_rpm", "excitation.frequency_rad_s"}


@pytest.mark.slow
def test_real_study_gives_a_parameter_without_effect_a_zero_total_index(tmp_path: Path) -> None:
    """With no excitation amplitude, the excitation frequency cannot change any run.

    Its total index is 0 (< 0.01) for both outputs, while WOB (mean ROP) and target
    speed (mean bit speed) carry most of the variance (total index > 0.3).
    """
    spec = parse_study(SENSITIVITY_STUDY)
    outcome = run_study(spec, results_root=tmp_path, jobs=2, progress=False)
    assert outcome.ok == 80
    results = {r.output: r for r in indices_from_summary(spec, read_summary(outcome.directory))}
    for output in ("rop_mean_m_h", "bit_rpm_mean"):
        total = dict(zip(results[output].names, results[output].total, strict=True))
        assert abs(total["excitation.frequency_rad_s"]) < 0.01, total
    rop = dict(zip(results["rop_mean_m_h"].names, results["rop_mean_m_h"].total, strict=True))
    speed = dict(zip(results["bit_rpm_mean"].names, results["bit_rpm_mean"].total, strict=True))
    assert rop["rock.wob_kn"] > 0.3 and speed["top_drive.target_rpm"] > 0.3
    assert results["rop_mean_m_h"].ranking()[-1] == "excitation.frequency_rad_s"


def test_shipped_sensitivity_study() -> None:
    """studies/sensitivity.yaml: the eight settings of the issue, mean ROP and severity,
    N = 256 (2 560 runs), every design row mapped to a run."""
    from pipeline.study import load_study

    spec = load_study("sensitivity", studies_dir=Path(__file__).parents[1] / "studies")
    design = spec.sensitivity
    assert design is not None
    assert set(design.names) == {
        "rock.wob_kn", "top_drive.target_rpm", "top_drive.kp", "top_drive.ki", "rock.eps_rad_s",
        "excitation.frequency_rad_s", "excitation.amplitude_kn", "top_drive.kd",
    }  # fmt: skip
    assert design.outputs == ("rop_mean_m_h", "stick_slip_severity")
    assert design.n == 256 and len(design.row_run_ids) == len(spec.runs) == 2560
