"""``pipeline params``: every parameter with its default, unit, allowed values and meaning."""

from __future__ import annotations

import json

import pytest

from pipeline.cli import main
from pipeline.model.parameters import PARAMETERS


def test_every_parameter_is_listed_with_default_unit_range_and_meaning(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """One JSON row per PARAMETERS entry, in order, with the model's default; the WOB is in
    kN and ≥ 0, the excitation amplitude any number, the ROP law one of its two choices;
    every row has a meaning."""
    assert main(["params", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["name"] for r in rows] == list(PARAMETERS)
    by_name = {r["name"]: r for r in rows}
    for name, spec in PARAMETERS.items():
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        assert by_name[name]["default"] == default
        assert by_name[name]["meaning"]
    assert (by_name["rock.wob_kn"]["unit"], by_name["rock.wob_kn"]["allowed"]) == ("kN", "≥ 0")
    assert by_name["excitation.amplitude_kn"]["allowed"] == "any number"
    assert by_name["rock.rop_law"]["allowed"] == "linear | regularized"
    assert by_name["top_drive.kp"]["meaning"] == "proportional gain"
    assert by_name["string.n_elements"]["allowed"] == "≥ 1"


def test_table_and_filter(capsys: pytest.CaptureFixture[str]) -> None:
    """`pipeline params top_drive` prints a header and only top_drive.* rows."""
    assert main(["params", "top_drive"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:3] == ["parameter", "default", "unit"]
    assert lines[1:] and all(line.startswith("top_drive.") for line in lines[1:])


@pytest.mark.slow
def test_a_closed_pipe_ends_quietly(tmp_path: object) -> None:
    """`pipeline params | head -1`: the writer gets a broken pipe and exits 0 with no traceback."""
    import subprocess
    import sys

    done = subprocess.run(
        f"{sys.executable} -m pipeline params | head -1",
        shell=True,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.stdout.startswith("parameter")
    assert "Traceback" not in done.stderr and "BrokenPipe" not in done.stderr
