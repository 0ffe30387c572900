"""``pipeline modes``: FEM and exact natural frequencies on the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.model.modal import exact_frequencies, fem_frequencies
from pipeline.model.parameters import build_params

KEYS = {"axial_rad_s", "axial_exact_rad_s", "torsional_rad_s", "torsional_exact_rad_s"}


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, list[float]]:
    assert main(["modes", "--json", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_table_lists_five_modes_per_field(capsys: pytest.CaptureFixture[str]) -> None:
    """Default: a table of 5 axial and 5 torsional modes; the first torsional row shows the FEM
    1.133531 rad/s beside the exact 1.133417 rad/s at 7 elements."""
    assert main(["modes"]) == 0
    out = capsys.readouterr().out
    assert "axial" in out and "torsional" in out and "rel. error" in out
    rows = [line.split() for line in out.splitlines() if line.split()[:1] in (["1"], ["5"])]
    assert len(rows) == 4  # modes 1 and 5 of each field
    assert ["1", "1.133531", "1.133417"] == rows[2][:3]
    assert "6" not in [line.split()[0] for line in out.splitlines() if line.strip()]


def test_json_matches_the_library(capsys: pytest.CaptureFixture[str]) -> None:
    """``--json --count 3 --set string.n_elements=12``: the four lists equal fem_frequencies and
    exact_frequencies of the same parameters (3 values each)."""
    data = _json(capsys, "--count", "3", "--set", "string.n_elements=12")
    assert set(data) == KEYS
    params = build_params({"string.n_elements": 12})
    fem, exact = fem_frequencies(params, 3), exact_frequencies(params, 3)
    np.testing.assert_allclose(data["axial_rad_s"], fem.axial_rad_s, rtol=1e-15)
    np.testing.assert_allclose(data["torsional_rad_s"], fem.torsional_rad_s, rtol=1e-15)
    np.testing.assert_allclose(data["axial_exact_rad_s"], exact.axial_rad_s, rtol=1e-15)
    np.testing.assert_allclose(data["torsional_exact_rad_s"], exact.torsional_rad_s, rtol=1e-15)


def test_fine_mesh_agrees_with_exact(capsys: pytest.CaptureFixture[str]) -> None:
    """At 100 elements the first two modes of each field agree with the exact ones to < 5e-4."""
    data = _json(capsys, "--count", "2", "--set", "string.n_elements=100")
    for field in ("axial", "torsional"):
        fem, exact = np.array(data[f"{field}_rad_s"]), np.array(data[f"{field}_exact_rad_s"])
        assert np.all(np.abs(fem / exact - 1) < 5e-4)


def test_coarse_mesh_shows_missing_modes(capsys: pytest.CaptureFixture[str]) -> None:
    """One element has a single flexible mode per field: JSON lists of 1 FEM and 3 exact values;
    the table shows '-' for the modes the mesh lacks."""
    data = _json(capsys, "--count", "3", "--set", "string.n_elements=1")
    assert len(data["axial_rad_s"]) == 1 and len(data["axial_exact_rad_s"]) == 3
    assert main(["modes", "--count", "3", "--set", "string.n_elements=1"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()]
    assert sum(1 for row in rows if row[:2] == ["3", "-"]) == 2


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["--set", "string.n_elements=0"], "string.n_elements"),
        (["--set", "string.inner_radius_m=0.07"], "string.inner_radius_m"),
        (["--set", "rock.wob=100"], "rock.wob_kn"),
        (["--set", "string.mass_matrix=diagonal"], "consistent, lumped"),
        (["--set", "nonsense"], "NAME=VALUE"),
        (["--count", "0"], "--count"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], named: str
) -> None:
    """A bad value or name exits with status 2, one 'Error: …' line naming it, nothing on stdout."""
    assert main(["modes", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: ") and named in lines[0]
