"""Study files: the shipped studies load, and every kind of bad input is a one-line error."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from pipeline.errors import StudySpecError
from pipeline.study import available_studies, load_study

STUDIES_DIR = Path(__file__).resolve().parents[1] / "studies"

#: Shipped study -> number of runs (grid product x zip length x sample n).
SHIPPED = {
    "paper": 2 * 3,
    "freq_sweep": 30 * 4,
    "wob_rpm_map": 15 * 17,
    "stick_slip_map": 15 * 17,
    "gains_map": 13 * 13,
    "feedback_sweep": 10 * 4,
    "mesh_convergence": 14 * 3,
    "smoke": 4,
    "controllers": 2 * 15 * 17 * 4,
    "bistability": 2 * 3 * (29 + 28),
    "stability_map": 2 * 99 * 97,
    "optimize_excitation": 0,  # an optimization plans its evaluations as it goes
    "sensitivity": 2560,  # the Saltelli design's rows
}


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_study_loads_with_unique_run_ids(name: str) -> None:
    """Each shipped study loads by bare name, has the expected run count and unique run ids."""
    spec = load_study(name, studies_dir=STUDIES_DIR)
    assert spec.name == name
    assert len(spec.runs) == SHIPPED[name]
    assert len({r.run_id for r in spec.runs}) == len(spec.runs)
    assert spec.description
    for m in spec.maps:
        assert m.x in spec.axes and m.y in spec.axes


def test_every_shipped_study_is_tested() -> None:
    """Every study listed here is in the studies folder (a user's own study may sit beside
    them: it is not ours to test)."""
    assert set(SHIPPED) <= set(available_studies(STUDIES_DIR))


def test_paper_is_the_three_experiments_times_both_rop_laws() -> None:
    """paper: (A, kd) = (0, 0), (25, 0), (25, 1e4) at ω_ex = 0.286 rad/s, each ROP law."""
    spec = load_study("paper", studies_dir=STUDIES_DIR)
    rows = [
        (r.params.rock.rop_law, r.params.excitation.amplitude_kn, r.params.top_drive.kd)
        for r in spec.runs
    ]
    experiments = [(0.0, 0.0), (25.0, 0.0), (25.0, 1e4)]
    assert rows == [(law, a, kd) for law in ("linear", "regularized") for a, kd in experiments]
    assert {r.params.excitation.frequency_rad_s for r in spec.runs} == {0.286}


def test_freq_sweep_settings() -> None:
    """freq_sweep: 1000 s runs (all of them settle), window from 300 s, frequencies
    0.05..1.5 rad/s, one map."""
    spec = load_study("freq_sweep", studies_dir=STUDIES_DIR)
    assert {r.params.simulation.duration_s for r in spec.runs} == {1000.0}
    assert {r.params.metrics.window_start_s for r in spec.runs} == {300.0}
    freqs = spec.axes["excitation.frequency_rad_s"]
    assert freqs[0] == 0.05 and freqs[-1] == 1.5 and len(freqs) == 30
    assert spec.timeseries and spec.timeseries_dt_s == 0.1
    assert spec.source_text.startswith("name: freq_sweep")


def test_load_by_path_and_outputs(tmp_path: Path) -> None:
    """A path loads directly; outputs are read; the path is kept."""
    path = tmp_path / "mine.yaml"
    path.write_text("name: other_name\noutputs: {timeseries: false, timeseries_dt_s: 0.5}\n")
    spec = load_study(path)
    assert spec.name == "other_name" and spec.path == path
    assert spec.timeseries is False and spec.timeseries_dt_s == 0.5


def test_unknown_study_name_lists_available() -> None:
    """An unknown bare name lists the studies and suggests the close one (freq_sweep)."""
    with pytest.raises(StudySpecError) as info:
        load_study("freq_sweap", studies_dir=STUDIES_DIR)
    message = str(info.value)
    assert "did you mean freq_sweep" in message and "smoke" in message and "paper" in message


def test_missing_file_is_an_error(tmp_path: Path) -> None:
    """A path that does not exist names the path."""
    with pytest.raises(StudySpecError, match="nothere.yaml"):
        load_study(tmp_path / "nothere.yaml")


# --- every bad-input class: (yaml body, key path and words the message must contain) ------

BAD = {
    "not_a_mapping": ("- a\n- b\n", ["top level", "name, description"]),
    "unknown_top_key": ("name: t\ngird: {}\n", ["gird", "did you mean grid", "valid keys"]),
    "missing_name": ("description: x\n", ["name", "missing"]),
    "name_not_slug": ("name: My Study\n", ["name", "slug"]),
    "name_wrong_type": ("name: 5\n", ["name", "slug"]),
    "description_type": ("name: t\ndescription: [1]\n", ["description", "expected text"]),
    "grid_not_mapping": ("name: t\ngrid: [1, 2]\n", ["grid", "expected a mapping"]),
    "unknown_param": (
        "name: t\ngrid:\n  excitation.frequncy_rad_s: [1, 2]\n",
        ["grid.excitation.frequncy_rad_s", "did you mean excitation.frequency_rad_s"],
    ),
    "group_mapping": (
        "name: t\nbase:\n  simulation: {duration_s: 5}\n",
        ["base.simulation", "dotted names", "simulation.duration_s"],
    ),
    "scalar_in_grid": ("name: t\ngrid:\n  rock.wob_kn: 100\n", ["grid.rock.wob_kn", "use base:"]),
    "list_in_base": ("name: t\nbase:\n  rock.wob_kn: [1, 2]\n", ["base.rock.wob_kn", "grid:"]),
    "empty_axis": ("name: t\ngrid:\n  rock.wob_kn: []\n", ["grid.rock.wob_kn", "at least one"]),
    "zip_lengths": (
        "name: t\nzip:\n  top_drive.kp: [1, 2, 3]\n  top_drive.ki: [1, 2]\n",
        ["zip", "top_drive.kp: 3", "top_drive.ki: 2"],
    ),
    "linspace_n_zero": (
        "name: t\ngrid:\n  rock.wob_kn: {linspace: [1, 2, 0]}\n",
        ["grid.rock.wob_kn.linspace[2]", "integer >= 1"],
    ),
    "linspace_n_fraction": (
        "name: t\ngrid:\n  rock.wob_kn: {linspace: [1, 2, 2.5]}\n",
        ["grid.rock.wob_kn.linspace[2]", "integer >= 1"],
    ),
    "linspace_arity": (
        "name: t\ngrid:\n  rock.wob_kn: {linspace: [1, 2]}\n",
        ["grid.rock.wob_kn", "[start, stop, n]"],
    ),
    "logspace_text": (
        "name: t\ngrid:\n  top_drive.kp: {logspace: [a, 2, 3]}\n",
        ["grid.top_drive.kp.logspace[0]", "expected a number"],
    ),
    "range_step_zero": (
        "name: t\ngrid:\n  rock.wob_kn: {range: [1, 2, 0]}\n",
        ["grid.rock.wob_kn", "non-zero and > 0"],
    ),
    "range_wrong_sign": (
        "name: t\ngrid:\n  rock.wob_kn: {range: [10, 2, 1]}\n",
        ["grid.rock.wob_kn", "< 0"],
    ),
    "unknown_form": (
        "name: t\ngrid:\n  rock.wob_kn: {linspaec: [1, 2, 3]}\n",
        ["grid.rock.wob_kn", "did you mean linspace", "range"],
    ),
    "two_form_keys": (
        "name: t\ngrid:\n  rock.wob_kn: {linspace: [1, 2, 3], range: [1, 2, 1]}\n",
        ["grid.rock.wob_kn", "exactly one key"],
    ),
    "int_not_integer": (
        "name: t\ngrid:\n  string.n_elements: [3, 3.5]\n",
        ["grid.string.n_elements[1]", "integer"],
    ),
    "bad_choice": (
        "name: t\ngrid:\n  rock.rop_law: [linear, quadratic]\n",
        ["grid.rock.rop_law[1]", "linear, regularized"],
    ),
    "repeated_grid_value": (
        "name: t\ngrid:\n  rock.wob_kn: [100, 100]\n",
        ["grid.rock.wob_kn[1]", "more than once"],
    ),
    "out_of_range": (
        "name: t\ngrid:\n  rock.wob_kn: [100, -5]\n",
        ["grid.rock.wob_kn", "finite number >= 0", "run 2 of 2", "rock.wob_kn=-5.0"],
    ),
    "out_of_range_cross": (
        "name: t\nbase:\n  metrics.window_start_s: 120\ngrid:\n"
        "  simulation.duration_s: [150, 100]\n",
        ["base.metrics.window_start_s", "smaller than", "run 2 of 2", "duration_s=100.0"],
    ),
    "two_places": (
        "name: t\nbase:\n  rock.wob_kn: 100\ngrid:\n  rock.wob_kn: [1, 2]\n",
        ["grid.rock.wob_kn", "base.rock.wob_kn", "only one of"],
    ),
    "zip_and_sample": (
        "name: t\nzip:\n  rock.wob_kn: [1, 2]\n"
        "sample: {method: lhs, n: 4, ranges: {rock.wob_kn: [1, 2]}}\n",
        ["sample.ranges.rock.wob_kn", "zip.rock.wob_kn"],
    ),
    "map_not_varied": (
        "name: t\ngrid:\n  top_drive.kp: [1, 2]\n  top_drive.ki: [1, 2]\n"
        "report:\n  maps:\n    - {x: top_drive.kp, y: rock.wob_kn}\n",
        ["report.maps[0].y", "rock.wob_kn", "allowed: top_drive.kp, top_drive.ki"],
    ),
    "map_same_axis": (
        "name: t\ngrid:\n  top_drive.kp: [1, 2]\n"
        "report:\n  maps:\n    - {x: top_drive.kp, y: top_drive.kp}\n",
        ["report.maps[0]", "different"],
    ),
    "map_unknown_key": (
        "name: t\ngrid:\n  top_drive.kp: [1, 2]\nreport:\n  maps:\n    - {x: top_drive.kp, z: 1}\n",
        ["report.maps[0].z", "valid keys: x, y"],
    ),
    "report_unknown_key": ("name: t\nreport: {map: []}\n", ["report.map", "did you mean maps"]),
    "outputs_type": (
        "name: t\noutputs: {timeseries: 3}\n",
        ["outputs.timeseries", "true or false"],
    ),
    "outputs_dt_finer": (
        "name: t\nbase: {simulation.output_dt_s: 0.5}\noutputs: {timeseries_dt_s: 0.1}\n",
        ["outputs.timeseries_dt_s", "finer than simulation.output_dt_s"],
    ),
    "sample_method": (
        "name: t\nsample: {method: halton, n: 4, ranges: {rock.wob_kn: [1, 2]}}\n",
        ["sample.method", "sobol, lhs"],
    ),
    "sample_n": (
        "name: t\nsample: {method: sobol, n: 0, ranges: {rock.wob_kn: [1, 2]}}\n",
        ["sample.n", "integer >= 1"],
    ),
    "sample_missing_ranges": ("name: t\nsample: {method: sobol, n: 4}\n", ["sample.ranges"]),
    "sample_choice_param": (
        "name: t\nsample: {method: sobol, n: 4, ranges: {rock.rop_law: [1, 2]}}\n",
        ["sample.ranges.rock.rop_law", "grid:"],
    ),
    "sample_low_high": (
        "name: t\nsample: {method: sobol, n: 4, ranges: {rock.wob_kn: [2, 1]}}\n",
        ["sample.ranges.rock.wob_kn", "low < high"],
    ),
    "sample_unknown_key": (
        "name: t\nsample: {method: sobol, n: 4, sead: 1, ranges: {rock.wob_kn: [1, 2]}}\n",
        ["sample.sead", "did you mean seed"],
    ),
    "duplicate_yaml_key": (
        "name: t\ngrid:\n  rock.wob_kn: [1, 2]\n  rock.wob_kn: [3]\n",
        ["line 4", "duplicate key 'rock.wob_kn'"],
    ),
    "yaml_syntax": ("name: t\ngrid:\n  rock.wob_kn: [1, 2\n", ["line", "invalid YAML"]),
    "duplicate_runs": (
        "name: t\nzip:\n  rock.wob_kn: [1, 1]\n  top_drive.kp: [5, 5]\n",
        ["zip", "runs 1 and 2 have identical parameters"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_a_one_line_error_naming_file_and_key(case: str, tmp_path: Path) -> None:
    """Each bad study raises StudySpecError whose single-line message has the file and key."""
    body, words = BAD[case]
    path = tmp_path / "bad.yaml"
    path.write_text(textwrap.dedent(body))
    with pytest.raises(StudySpecError) as info:
        load_study(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path)), message
    for word in words:
        assert word in message, f"{word!r} not in {message!r}"


def test_too_many_runs_names_size_limit_and_option(tmp_path: Path) -> None:
    """A 4 x 3 grid with max_runs=10 is refused: the message says 12 runs, 10 and --max-runs."""
    path = tmp_path / "big.yaml"
    path.write_text("name: big\ngrid:\n  rock.wob_kn: [1, 2, 3, 4]\n  top_drive.kp: [1, 2, 3]\n")
    with pytest.raises(StudySpecError) as info:
        load_study(path, max_runs=10)
    message = str(info.value)
    for word in ("big.yaml", "grid", "4 x 3 = 12 runs", "limit of 10", "--max-runs"):
        assert word in message, message
    assert len(load_study(path, max_runs=12).runs) == 12


def test_huge_form_is_refused_before_it_is_built(tmp_path: Path) -> None:
    """linspace with n = 10**12 is refused by the run limit without allocating it."""
    path = tmp_path / "huge.yaml"
    path.write_text("name: huge\ngrid:\n  rock.wob_kn: {linspace: [1, 2, 1000000000000]}\n")
    with pytest.raises(StudySpecError, match=r"huge\.yaml: grid\.rock\.wob_kn: .*--max-runs"):
        load_study(path)


def test_unknown_parameter_message_has_close_match(tmp_path: Path) -> None:
    """base.rock.wob_kN is unknown; the message suggests rock.wob_kn."""
    path = tmp_path / "typo.yaml"
    path.write_text("name: typo\nbase:\n  rock.wob_kN: 100\n")
    with pytest.raises(StudySpecError, match=r"typo\.yaml: base\.rock\.wob_kN: .*rock\.wob_kn"):
        load_study(path)
