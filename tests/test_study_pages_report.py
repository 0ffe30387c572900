"""Reports of optimization and sensitivity studies: their own pages, drawn from stored runs."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from pipeline.execution.runner import run_optimization, run_study
from pipeline.report import build_report, load_study_data
from pipeline.report.data.sobol import indices_from_summary
from pipeline.report.pages.optimize import best_row, evaluations, importance
from pipeline.storage import read_manifest
from pipeline.study import parse_study
from tests.test_optimize import _study, analytic_simulate


def _sections(html: str) -> list[str]:
    return re.findall(r'<section id="([^"]+)">', html)


@pytest.mark.slow
def test_optimization_report(tmp_path: Path) -> None:
    """Sections: optimization (convergence + points over the two variables), histories of the
    best feasible and the reference point, the optimum tables and failed runs; the best
    feasible point of the report is the optimizer's (manifest)."""
    text = _study(40)
    spec = parse_study(text)
    outcome = run_optimization(spec, results_root=tmp_path, jobs=1, progress=False,
                               simulate=analytic_simulate)  # fmt: skip
    (outcome.directory / "study.yaml").write_text(text)
    output = build_report("opt", results_root=tmp_path)
    html = output.html.read_text()
    assert _sections(html) == [
        "findings", "grid", "optimize", "optimum-histories", "optimum", "failed-runs",
        "glossary",
    ]  # fmt: skip
    assert output.n_figures == 4
    for anchor in ("optimize-convergence", "optimize-points", "optimum-table",
                   "top-evaluations-table"):  # fmt: skip
        assert f'id="{anchor}"' in html
    data = load_study_data(outcome.directory)
    assert spec.optimize is not None
    rows = evaluations(data, spec.optimize)
    best = best_row(rows, spec.optimize)
    assert best is not None
    assert best["run_id"] == read_manifest(outcome.directory)["optimization"]["best_run_id"]
    assert best["excitation.amplitude_kn"] <= 10.0 and bool(rows["feasible"].any())
    assert f"run {best['run_id']}" in html and f"run {spec.optimize.reference.run_id}" in html
    trial = read_manifest(outcome.directory)["optimization"]["best_trial"]
    assert f"Best feasible mean ROP: {best['rop_mean_m_h']:.4g} m/h at " in html
    assert f"(evaluation {trial})" in html and "are feasible; 0 are not valid" in html


def test_importance_ranks_the_variable_that_matters() -> None:
    """η² of y = x1 (x2 irrelevant) on 200 random points: x1 first, near 1; x2 near 0."""
    import pandas as pd

    spec = parse_study(_study(10))
    assert spec.optimize is not None
    rng = np.random.default_rng(0)
    x1, x2 = rng.uniform(0.05, 2, 200), rng.uniform(0, 40, 200)
    frame = pd.DataFrame({"excitation.frequency_rad_s": x1, "excitation.amplitude_kn": x2,
                          "objective": x1})  # fmt: skip
    shares = importance(frame, spec.optimize)
    assert list(shares) == ["excitation.frequency_rad_s", "excitation.amplitude_kn"]
    assert shares["excitation.frequency_rad_s"] > 0.9 and shares["excitation.amplitude_kn"] < 0.1


SENSITIVITY = """\
name: sens
base:
  simulation.duration_s: 1
  simulation.output_dt_s: 0.1
sensitivity:
  method: sobol
  n: 32
  seed: 4
  ranges: {excitation.frequency_rad_s: [0.05, 2.0], excitation.amplitude_kn: [0, 40],
           rock.wob_kn: [100, 140]}
  outputs: [rop_mean_m_h, stick_slip_severity]
  resamples: 100
"""


@pytest.mark.slow
def test_sensitivity_report(tmp_path: Path) -> None:
    """Bars and scatter per output, a ranked table per output; WOB (no effect on the stand-in)
    ranks last with a zero total index; amplitude alone drives severity
    (ST = 1 within the estimator's error at N = 32, the others exactly 0)."""
    spec = parse_study(SENSITIVITY)
    outcome = run_study(spec, results_root=tmp_path, jobs=1, progress=False,
                        simulate=analytic_simulate)  # fmt: skip
    output = build_report("sens", results_root=tmp_path)
    html = output.html.read_text()
    assert _sections(html)[:4] == ["findings", "grid", "sensitivity", "sensitivity-scatter"]
    assert "target WOB does not matter (S_T &lt; 0.01)" in html  # one parameter: "does"
    assert output.n_figures == 4
    assert 'id="sobol-table-0"' in html and 'id="sobol-table-1"' in html
    data = load_study_data(outcome.directory)
    rop, severity = indices_from_summary(spec, data.summary)
    assert rop.ranking()[-1] == "rock.wob_kn" and abs(rop.total[2]) < 1e-9
    assert severity.total[0] == severity.total[2] == 0.0
    np.testing.assert_allclose(severity.total, [0, 1, 0], atol=0.02)
    np.testing.assert_allclose(severity.first, [0, 1, 0], atol=0.05)
