"""The aarsnes2019 map against cells computed with Aarsnes & van de Wouw's own code.

tests/data/aarsnes2019_cells.csv holds cells of the map (K_a = 10, β = 0.1,
η_a = η_t = 0.7, W_f = 200, c̄ = 1.6, prescribed Ω0 and V0) computed under GNU Octave
with their public code (how: the file's header; docs/validation.md). A cell is
stick-slip at UTR ≥ 0.95 and stable at UTR < 0.1; between, neither.
"""

from __future__ import annotations

import csv
from functools import cache
from pathlib import Path

import pytest

from pipeline.metrics import METRIC_NAMES
from pipeline.model import stability_rgd as sr
from pipeline.model.parameters import ModelParams
from pipeline.study.nondim_numbers import scales
from pipeline.study.spec import load_study
from pipeline.study.types import RunSpec

DATA = Path(__file__).parent / "data" / "aarsnes2019_cells.csv"
STICK_SLIP, STABLE = 0.95, 0.1


def _cells(grid: int = 1000) -> list[dict[str, str]]:
    lines = [line for line in DATA.read_text().splitlines() if not line.startswith("#")]
    return [row for row in csv.DictReader(lines) if int(row["cells"]) == grid]


def _label(utr: float) -> str | None:
    return "stick-slip" if utr >= STICK_SLIP else "stable" if utr < STABLE else None


@cache
def _runs() -> tuple[RunSpec, ...]:
    return load_study(Path("studies/aarsnes2019.yaml")).runs


def _params(row: dict[str, str]) -> ModelParams:
    run = _runs()[15 * int(row["row"]) + int(row["col"])]
    assert run.overrides["nondim.omega0"] == pytest.approx(float(row["omega0"]), rel=1e-9)
    assert run.overrides["nondim.v0"] == pytest.approx(float(row["v0"]), rel=1e-9)
    return run.params


def test_the_reference_cells_are_map_cells_of_both_regions() -> None:
    """The data file's cells lie on the shipped map's grid and include both regions."""
    rows = _cells()
    labels = [_label(float(r["utr"])) for r in rows]
    assert labels.count("stick-slip") >= 3 and labels.count("stable") >= 3
    for row in rows:
        _params(row)


def test_stick_slip_cells_are_torsionally_unstable_when_linearized() -> None:
    """Every cell their code finds in stick-slip (UTR ≥ 0.95) has an unstable steady state
    in the delayed linearization's torsional analysis (40 elements): stick-slip needs no
    large disturbance there. (The converse does not hold near the boundary: see
    docs/validation.md.)"""
    for row in _cells():
        if _label(float(row["utr"])) == "stick-slip":
            params = _params(row)
            rate = sr.torsional_growth_rate(params) * scales(params).time_s
            assert rate > 0.0, row


@pytest.mark.slow
@pytest.mark.skipif(
    "utr" not in METRIC_NAMES,
    reason="the simulator on this branch has no RGD law yet (no `utr` metric, "
    "bit.law: rgd is not simulated); runs once the rgd branch is merged",
)
def _project_label(utr: float, params: ModelParams) -> str | None:
    """The class of a project run: as :func:`_label`, except that the bit counts as stopped
    once its speed falls into the regularized law's stick band (below
    ``bit.rgd_angular_speed_rad_s``, which the study sets to their code's stick threshold,
    0.02 Ω*): inside it the regularized torques hold the bit at a creep, not at rest, so its
    UTR stays below 1 although their set-valued law would have stopped it."""
    lowest = params.top_drive.target_rad_s * (1.0 - utr)
    if lowest < params.bit.rgd_angular_speed_rad_s:
        return "stick-slip"
    return _label(utr)


def test_the_project_classifies_the_cells_as_their_code_does() -> None:
    """The classified reference cells get the same class from the project's simulation
    of the same map point (the study's start at steady drilling, its `utr` over the same
    window) in at least 13 of 14 (93 %; issue 28 asks for 90 %; docs/validation.md says
    which one differs). On the compiled RGD path the 21 runs take about 30 s of CPU."""
    from pipeline.execution.point import simulate_params

    agree = total = 0
    for row in _cells():
        expected = _label(float(row["utr"]))
        if expected is None:
            continue
        params = _params(row)
        result = simulate_params(params)
        assert result.status == "ok", row
        got = _project_label(float(result.metrics["utr"]), params)  # type: ignore[arg-type]
        total += 1
        agree += got == expected
    assert total >= 14 and agree >= 13, (agree, total)
