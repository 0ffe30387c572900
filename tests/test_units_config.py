"""Units at the edges, string files and ``--config`` (docs/model.md §12)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.errors import ParameterError, StudySpecError
from pipeline.model.parameters import build_params
from pipeline.study import parse_study, run_id_for
from pipeline.study.strings import load_config, normalize_overrides, sections_value
from pipeline.study.units import convert

VERTICAL = Path(__file__).resolve().parents[1] / "strings" / "vertical_3000m.yaml"


@pytest.mark.parametrize(
    ("name", "raw", "expected"),
    [
        ("rock.wob_kn", "30 klbf", 30 * 4.4482216152605),  # 1 lbf = 4.4482216152605 N
        ("od_mm", "5 in", 127.0),
        ("well.mud_density_kg_m3", "8.5 ppg", 8.5 * 0.45359237 / 3.785411784e-3),
        ("rock.a5_n_m", "12000 ft·lbf", 12000 * 0.3048 * 4.4482216152605),
        ("excitation.frequency_rad_s", "120 rpm", 4 * math.pi),
        ("top_drive.target_rpm", "2 rad/s", 60 / math.pi),
        ("string.length_m", "9842.5 ft", 9842.5 * 0.3048),
        ("rock.wob_kn", "100", "100"),  # a plain number is left to the parameter's type
        ("rock.wob_kn", 100, 100),
    ],
)
def test_values_with_units_are_converted_to_the_unit_the_name_states(
    name: str, raw: object, expected: object
) -> None:
    """Each value in the parameter's own unit, by the definitions of the inch, the pound
    and the US gallon."""
    value = convert(name, raw)
    if isinstance(expected, float):
        assert value == pytest.approx(expected, rel=1e-12)
    else:
        assert value == expected


@pytest.mark.parametrize(
    ("name", "raw", "words"),
    [
        ("rock.wob_kn", "30 kg", ["rock.wob_kn", "kg", "N, kN, lbf, klbf"]),
        ("top_drive.target_rpm", "3 m", ["top_drive.target_rpm", "m", "rpm, rad/s"]),
        ("string.damping_ratio", "0.1 s", ["string.damping_ratio", "takes no unit"]),
        ("rock.wob_kn", "30 blorbs", ["rock.wob_kn", "cannot read"]),
    ],
)
def test_a_wrong_unit_names_the_key_the_unit_and_the_units_allowed(
    name: str, raw: str, words: list[str]
) -> None:
    with pytest.raises(ParameterError) as error:
        convert(name, raw)
    for word in words:
        assert word in str(error.value)


def test_a_study_hashes_the_converted_values_and_takes_sections_by_reference() -> None:
    """A study whose base says 30 klbf and refers to the shipped string has the run id of
    the same parameters given in SI with the sections inline; a grid over strings (the
    shipped one, the uniform pipe) gives two runs with their own lengths."""
    spec = parse_study(
        "name: t\nbase:\n  rock.wob_kn: 30 klbf\n  string.sections: {ref: vertical_3000m}\n",
        path=Path("t.yaml"),
    )
    (run,) = spec.runs
    data = load_config(VERTICAL)
    si = build_params(
        {"rock.wob_kn": 30 * 4.4482216152605, "string.sections": data["string.sections"]}
    )
    assert run.params.rock.wob_kn == pytest.approx(133.446648457815, rel=1e-12)
    assert run_id_for(run.params) == run_id_for(si) == run.run_id
    assert [s.name for s in run.params.string.sections] == ["drill pipe", "HWDP", "drill collars"]
    assert run.params.string.length_m == 3000.0
    grid = parse_study(
        "name: t\ngrid:\n  string.sections: [{ref: vertical_3000m}, []]\n", path=Path("t.yaml")
    )
    assert len(grid.runs) == 2 and grid.runs[0].run_id != grid.runs[1].run_id
    assert (
        grid.runs[1].params.string.sections == () and grid.runs[1].params.string.length_m == 3000.0
    )
    assert json.loads(str(grid.runs[0].overrides["string.sections"]))[0]["od_mm"] == 127.0


def test_study_errors_in_sections_name_the_file_key_and_section() -> None:
    with pytest.raises(StudySpecError, match=r"t.yaml: base.string.sections: .*\[1\] \(b\).*id_mm"):
        parse_study(
            "name: t\nbase:\n  string.sections:\n"
            "    - {name: a, length_m: 10, od_mm: 100, id_mm: 50}\n"
            "    - {name: b, length_m: 10, od_mm: 100, id_mm: 5 in}\n",
            path=Path("t.yaml"),
        )
    with pytest.raises(StudySpecError, match="unknown string 'nope'"):
        parse_study("name: t\nbase:\n  string.sections: {ref: nope}\n", path=Path("t.yaml"))


def test_config_file_serves_the_commands_as_set_does(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """`modes --config strings/vertical_3000m.yaml` equals the same values by --set (sections
    by name), prints the transfer-matrix roots, and --set wins over the file."""
    assert main(["modes", "--config", str(VERTICAL), "--count", "2", "--json"]) == 0
    by_config = json.loads(capsys.readouterr().out)
    sets = [f"{k}={v}" for k, v in load_config(VERTICAL).items() if k != "string.sections"]
    argv = ["modes", "--count", "2", "--json", "--set", "string.sections=vertical_3000m"]
    for item in sets:
        argv += ["--set", item]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out) == by_config
    assert by_config["torsional_exact_rad_s"][0] == pytest.approx(
        by_config["torsional_rad_s"][0], rel=1e-5
    )
    argv = ["modes", "--config", str(VERTICAL), "--set", "string.element_length_m=100", "--json"]
    assert main(argv) == 0
    coarse = json.loads(capsys.readouterr().out)
    assert coarse["torsional_rad_s"][0] != by_config["torsional_rad_s"][0]


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("rock.wob_kn: 30 kg\n", ["rock.wob_kn", "kg"]),
        ("rock.wobkn: 30\n", ["rock.wobkn", "rock.wob_kn"]),
        ("rock.wob_kn: [1, 2]\n", ["rock.wob_kn", "one value"]),
        ("- 1\n", ["a mapping"]),
        ("string.sections:\n  - {name: dp, length_m: 10, od_mm: 5 in, id_mm: 6 in}\n",
         ["string.sections[0] (dp)", "id_mm"]),
    ],
)  # fmt: skip
def test_a_bad_config_file_is_exit_2_naming_the_file_and_key(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, text: str, words: list[str]
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["stability", "--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"Error: {path}") and len(err.strip().splitlines()) == 1
    for word in words:
        assert word in err


def test_the_api_takes_the_same_mapping() -> None:
    """``normalize_overrides`` (what api.simulate_point and friends apply) reads units and
    section references as the CLI does."""
    out = normalize_overrides({"rock.wob_kn": "30 klbf", "string.sections": "vertical_3000m"})
    assert out["rock.wob_kn"] == pytest.approx(133.446648457815)
    assert out["string.sections"] == sections_value({"ref": "vertical_3000m"})


def test_commands_without_units_do_not_load_pint() -> None:
    """pint (a second at a cold start) is loaded only when a value carries a unit."""
    from tests.test_architecture import _loaded_after

    quiet = (
        "import pipeline.cli, pipeline.api; from pipeline.study import load_study;"
        "load_study('smoke'); from pipeline.study.strings import normalize_overrides;"
        "normalize_overrides({'rock.wob_kn': '100'})"
    )
    assert _loaded_after(quiet, ("pint",)) == []
    loud = "from pipeline.study.units import convert; convert('rock.wob_kn', '1 klbf')"
    assert _loaded_after(loud, ("pint",)) == ["pint"]
