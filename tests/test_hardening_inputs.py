"""Bad input from a hostile but fair user: each case ends in exit 2 with one line naming
the file or option and the key (no traceback), before anything runs or is written."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.errors import ParameterError
from pipeline.model.parameters import build_params


def _study_file(tmp_path: Path, body: str, name: str = "bad") -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(body)
    return path


def _refused(capsys: pytest.CaptureFixture[str], argv: list[str], *needles: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("Error: ") and "\n" not in err and "Traceback" not in err
    for needle in needles:
        assert needle in err, err
    return err


BASE = "name: bad\nbase:\n  simulation.duration_s: 1\n"

#: (study text, what the one line must name)
STUDIES = [
    ("name: bad\nbase:\n  rock.wob_kn: 1" + "0" * 400 + "\n", ["rock.wob_kn", "401 digits"]),
    ("name: bad\nbase:\n  string.n_elements: 1000000000000\n", ["string.n_elements", "100000"]),
    ("name: bad\ngrid:\n  rock.wob_kn: {logspace: [0, 300, 3]}\n", ["rock.wob_kn", "10000 kN"]),
    ("name: b\x00ad\nbase:\n  rock.wob_kn: 100\n", ["NUL byte", "line 1"]),
    ("name: " + "a" * 300 + "\n", ["name", "300 characters"]),
    (
        "name: bad\noptimize:\n  variables:\n    rock.wob_kn: [50, 150]\n"
        "  objective: {maximize: rop_mean_m_h}\n  budget: 1000000000000\n",
        ["optimize.budget", "--max-runs"],
    ),
    (
        "name: bad\noptimize:\n  variables:\n    rock.wob_kn: [-50, 150]\n"
        "  objective: {maximize: rop_mean_m_h}\n  budget: 10\n",
        ["optimize.variables.rock.wob_kn", ">= 0"],
    ),
]


@pytest.mark.parametrize(("text", "needles"), STUDIES)
def test_bad_study_files_are_refused_up_front(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, needles: list[str]
) -> None:
    """Each study is refused with exit 2 and one line naming the file and the key; nothing
    is written under results/."""
    path = _study_file(tmp_path, text)
    results = tmp_path / "results"
    _refused(capsys, ["study", str(path), "--results", str(results), "--jobs", "1"],
             str(path), *needles)  # fmt: skip
    assert not results.exists() or not any(results.rglob("*.parquet"))


def test_a_huge_study_file_is_refused_before_parsing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A 3-MB YAML list is refused by its size (not after parsing, not naming aliases)."""
    values = ", ".join(["1.0"] * 700_000)
    path = _study_file(tmp_path, f"name: bad\ngrid:\n  rock.wob_kn: [{values}]\n")
    err = _refused(capsys, ["study", str(path), "--dry-run"], str(path), "MB", "limit")
    assert "alias" not in err


@pytest.mark.parametrize(
    ("overrides", "needles"),
    [
        (["simulation.duration_s=1e12"], ["simulation.duration_s", "GiB"]),
        (["string.n_elements=1e12"], ["string.n_elements"]),
        (["rock.wob_kn=1e300"], ["rock.wob_kn", "10000 kN"]),
    ],
)
def test_simulate_refuses_what_a_study_would(
    capsys: pytest.CaptureFixture[str], overrides: list[str], needles: list[str]
) -> None:
    """`pipeline simulate` applies the same range checks and memory budget as a study."""
    argv = ["simulate"] + [item for o in overrides for item in ("--set", o)]
    _refused(capsys, argv, *needles)


@pytest.mark.parametrize(
    "argv",
    [["query"], ["nosuch"], ["study", "--jobs", "x", "s"], ["simulate", "--bogus"]],
)
def test_argparse_errors_are_one_line(capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    """argparse's usage block is replaced by one `Error: pipeline …` line, exit 2."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("Error: pipeline") and "\n" not in err


def test_range_checks_name_the_key() -> None:
    """Closed cases of the parameter layer: the limits and the key in the message."""
    with pytest.raises(ParameterError, match=r"`rock.wob_kn` must be at most 10000 kN"):
        build_params({"rock.wob_kn": 1e300})
    with pytest.raises(ParameterError, match=r"`string.n_elements` .* at most 100000"):
        build_params({"string.n_elements": 10**12})
    with pytest.raises(ParameterError, match=r"an integer of 401 digits"):
        build_params({"rock.wob_kn": 10**400})
    assert build_params({"rock.wob_kn": 10_000}).rock.wob_kn == 10_000
