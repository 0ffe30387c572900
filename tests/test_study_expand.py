"""Axis forms, run expansion (grid, zip, sample and their products) and run ids."""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path
from typing import cast

import pytest

from pipeline.model.parameters import MODEL_VERSION, ModelParams, StringParams, build_params
from pipeline.study import StudySpec, canonical_json, parse_study, run_id_for
from pipeline.study.expand import raw_axis_values


def study(body: str) -> StudySpec:
    """Parse a study whose YAML body follows ``name: t``."""
    return parse_study("name: t\n" + textwrap.dedent(body), path=Path("t.yaml"))


# --- axis forms -------------------------------------------------------------------------


def test_linspace_closed_form() -> None:
    """linspace [0, 1, 5] is exactly 0, 0.25, 0.5, 0.75, 1; n = 1 gives the start only."""
    assert raw_axis_values({"linspace": [0, 1, 5]}, "k", 100) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert raw_axis_values({"linspace": [3, 7, 1]}, "k", 100) == [3.0]


def test_linspace_rounds_float_noise() -> None:
    """linspace [0.05, 1.5, 30] steps by 0.05: value i is exactly round(0.05 (i + 1), 12)."""
    values = raw_axis_values({"linspace": [0.05, 1.5, 30]}, "k", 100)
    assert values == [round(0.05 * (i + 1), 12) for i in range(30)]
    assert values[2] == 0.15


def test_logspace_is_in_decades() -> None:
    """logspace [0, 2, 3] is 1, 10, 100 (numpy's convention: exponents of 10)."""
    assert raw_axis_values({"logspace": [0, 2, 3]}, "k", 100) == [1.0, 10.0, 100.0]
    assert raw_axis_values({"logspace": [3, 5, 9]}, "k", 100)[4] == 10_000.0


def test_range_includes_stop_on_grid() -> None:
    """range [0, 1, 0.1] has 11 values, 0.3 exactly and ends at 1.0; integers stay integers."""
    values = raw_axis_values({"range": [0, 1, 0.1]}, "k", 100)
    assert len(values) == 11 and values[3] == 0.3 and values[-1] == 1.0
    ints = raw_axis_values({"range": [60, 200, 10]}, "k", 100)
    assert ints == list(range(60, 201, 10)) and all(type(v) is int for v in ints)


def test_range_excludes_stop_off_grid_and_runs_down() -> None:
    """range [0, 1, 0.3] is 0, 0.3, 0.6, 0.9; range [10, 0, -5] is 10, 5, 0; [2, 2, 1] is [2]."""
    assert raw_axis_values({"range": [0, 1, 0.3]}, "k", 100) == [0.0, 0.3, 0.6, 0.9]
    assert raw_axis_values({"range": [10, 0, -5]}, "k", 100) == [10, 5, 0]
    assert raw_axis_values({"range": [2, 2, 1]}, "k", 100) == [2]


def test_list_entries_may_be_forms() -> None:
    """[0, {logspace: [3, 5, 3]}] concatenates to 0, 1e3, 1e4, 1e5."""
    assert raw_axis_values([0, {"logspace": [3, 5, 3]}], "k", 100) == [0, 1e3, 1e4, 1e5]


def test_yaml_1_1_exponent_text_is_a_number() -> None:
    """YAML 1.1 reads `1e4` as text; as an axis value and a form argument it is 10000."""
    spec = study("grid:\n  top_drive.kd: [0, 1e4]\n  rock.wob_kn: {linspace: [1e2, 2e2, 2]}\n")
    assert spec.axes["top_drive.kd"] == (0.0, 1e4)
    assert spec.axes["rock.wob_kn"] == (100.0, 200.0)


# --- expansion ----------------------------------------------------------------------------


def test_no_axes_is_one_run_of_base() -> None:
    """A study with only base has exactly one run, whose overrides are the base."""
    spec = study("base:\n  rock.wob_kn: 100\n")
    assert len(spec.runs) == 1 and spec.axes == {}
    assert spec.runs[0].overrides == {"rock.wob_kn": 100.0}
    assert spec.runs[0].params.rock.wob_kn == 100.0


def test_grid_product_order_last_axis_fastest() -> None:
    """grid a: [1, 2, 3] x b: [10, 20] gives 6 runs (1,10), (1,20), (2,10), ... in that order."""
    spec = study(
        """
        base: {simulation.duration_s: 50}
        grid:
          rock.wob_kn: [100, 110, 120]
          top_drive.target_rpm: [80, 90]
        """
    )
    points = [(r.overrides["rock.wob_kn"], r.overrides["top_drive.target_rpm"]) for r in spec.runs]
    assert points == [(100, 80), (100, 90), (110, 80), (110, 90), (120, 80), (120, 90)]
    assert spec.axes == {"rock.wob_kn": (100.0, 110.0, 120.0), "top_drive.target_rpm": (80.0, 90.0)}
    assert all(r.overrides["simulation.duration_s"] == 50.0 for r in spec.runs)


def test_zip_varies_together_and_multiplies_grid() -> None:
    """grid of 2 x zip of 3 gives 6 runs; zip values stay paired; axes keep distinct values."""
    spec = study(
        """
        grid:
          rock.rop_law: [linear, regularized]
        zip:
          top_drive.kp: [100, 200, 400]
          top_drive.ki: [50, 100, 100]
        """
    )
    assert len(spec.runs) == 6
    pairs = [(r.params.top_drive.kp, r.params.top_drive.ki) for r in spec.runs[:3]]
    assert pairs == [(100, 50), (200, 100), (400, 100)]
    assert [r.params.rock.rop_law for r in spec.runs] == ["linear"] * 3 + ["regularized"] * 3
    assert spec.axes["top_drive.ki"] == (50.0, 100.0)


@pytest.mark.parametrize("method", ["sobol", "lhs"])
def test_sample_count_ranges_and_integers(method: str) -> None:
    """A sample of n = 20 (not a power of 2) gives 20 runs inside the ranges; ints are ints."""
    spec = study(
        f"""
        sample:
          method: {method}
          n: 20
          seed: 3
          ranges: {{rock.wob_kn: [80, 160], string.n_elements: [5, 9]}}
        """
    )
    assert len(spec.runs) == 20
    wobs = [r.params.rock.wob_kn for r in spec.runs]
    elements = [r.params.string.n_elements for r in spec.runs]
    assert all(80 <= w <= 160 for w in wobs) and len(set(wobs)) == 20
    assert all(type(e) is int and 5 <= e <= 9 for e in elements)


def test_sample_is_reproducible_and_seeded() -> None:
    """The same seed gives the same run ids; another seed gives other points."""
    body = "sample: {method: sobol, n: 8, seed: %d, ranges: {rock.wob_kn: [80, 160]}}\n"
    first, again, other = (study(body % s) for s in (1, 1, 2))
    assert [r.run_id for r in first.runs] == [r.run_id for r in again.runs]
    assert {r.run_id for r in first.runs}.isdisjoint(r.run_id for r in other.runs)


def test_grid_zip_sample_combination_count_and_order() -> None:
    """grid 2 x zip 3 x sample 4 = 24 runs; the sample index varies fastest."""
    spec = study(
        """
        grid: {rock.rop_law: [linear, regularized]}
        zip: {top_drive.kp: [100, 200, 400], top_drive.ki: [50, 100, 200]}
        sample: {method: lhs, n: 4, seed: 0, ranges: {rock.wob_kn: [80, 160]}}
        """
    )
    assert len(spec.runs) == 24
    assert len({r.params.top_drive.kp for r in spec.runs[:4]}) == 1
    assert len({r.params.rock.wob_kn for r in spec.runs[:4]}) == 4
    assert len(spec.axes["rock.wob_kn"]) == 4


def test_integer_and_choice_axes_are_coerced() -> None:
    """n_elements from linspace [4, 8, 3] are the ints 4, 6, 8; rop_law choices pass through."""
    spec = study("grid:\n  string.n_elements: {linspace: [4, 8, 3]}\n  rock.rop_law: [linear]\n")
    assert spec.axes["string.n_elements"] == (4, 6, 8)
    assert all(type(v) is int for v in spec.axes["string.n_elements"])
    assert spec.runs[0].params.rock.rop_law == "linear"


# --- run ids ------------------------------------------------------------------------------


def test_run_id_stable_under_yaml_key_order() -> None:
    """The same study with its sections and keys reordered gives the same run ids in order."""
    a = study("base: {rock.wob_kn: 100, simulation.duration_s: 60}\ngrid: {top_drive.kp: [1, 2]}\n")
    b = study("grid: {top_drive.kp: [1, 2]}\nbase: {simulation.duration_s: 60, rock.wob_kn: 100}\n")
    assert [r.run_id for r in a.runs] == [r.run_id for r in b.runs]


def test_run_id_equal_params_equal_id_and_different_params_differ() -> None:
    """Equal params (int vs float, -0.0 vs 0.0) hash equal; a changed value hashes differently."""
    reference = run_id_for(ModelParams())
    assert run_id_for(build_params({"excitation.amplitude_kn": -0.0})) == reference
    assert run_id_for(ModelParams(string=StringParams(length_m=3000))) == reference
    assert run_id_for(build_params({"rock.wob_kn": 120.000001})) != reference
    assert len(reference) == 16 and int(reference, 16) >= 0


def test_run_ids_from_a_base_are_the_ids_of_the_whole_parameters() -> None:
    """RunIds re-spells only the changed names, yet gives run_id_for's id: for -0.0, an
    int given for a float, a choice, tiny and huge floats and numpy scalars."""
    import numpy as np

    from pipeline.study.hashing import RunIds

    base = build_params({"rock.wob_kn": 80, "simulation.duration_s": 60})
    ids = RunIds(base)
    assert ids.run_id(base, []) == run_id_for(base)
    changes: list[dict[str, object]] = [
        {"excitation.amplitude_kn": -0.0},
        {"excitation.amplitude_kn": 3, "excitation.frequency_rad_s": 1e-300},
        {"top_drive.kp": np.float64(1.5e300), "rock.wob_kn": np.float64(90)},
        {"string.n_elements": 28, "simulation.method": "fast-rosenbrock"},
        {"rock.wob_kn": 80.0},  # the base's own value
    ]
    for change in changes:
        params = base.with_overrides(change)
        assert ids.run_id(params, change) == run_id_for(params), change


def test_every_run_has_the_id_and_parameters_of_its_whole_overrides() -> None:
    """Runs built from the base's parameters equal those built from scratch, also when
    the base alone is not valid and every point puts it right."""
    spec = study(
        "base: {rock.wob_kn: 100, metrics.window_start_s: 150, top_drive.ki: 2}\n"
        "grid: {simulation.duration_s: [200, 300], top_drive.kp: [1, 3]}\n"
        "zip: {excitation.amplitude_kn: [0, 5], excitation.frequency_rad_s: [0.5, 1]}\n"
    )
    assert len(spec.runs) == 8
    for run in spec.runs:
        assert run.params == build_params(run.overrides)
        assert run.run_id == run_id_for(run.params)


def test_canonical_json_has_every_parameter_and_model_version() -> None:
    """The canonical JSON holds all flat parameters plus model_version, keys sorted; the
    parameters added later are left out at their default (``parameters.ADDED``)."""
    from pipeline.model.parameters import PARAMETERS

    record = json.loads(canonical_json(ModelParams()))
    assert record.pop("model_version") == MODEL_VERSION
    kept = {
        name: value
        for name, value in ModelParams().flat().items()
        if not (PARAMETERS[name].added and value == PARAMETERS[name].default)
    }
    assert record == kept
    keys = list(json.loads(canonical_json(ModelParams())))
    assert keys == sorted(keys)


def test_logspace_top_value_is_exact() -> None:
    """logspace [1, 4, 13] ends at exactly 10000 and has 10**(1 + 0.25 i) to 12 digits."""
    values = cast(list[float], raw_axis_values({"logspace": [1, 4, 13]}, "k", 100))
    assert values[-1] == 10_000.0
    assert all(math.isclose(v, 10 ** (1 + 0.25 * i), rel_tol=1e-11) for i, v in enumerate(values))


def test_an_added_parameter_at_its_default_leaves_the_run_id_alone(monkeypatch):
    """A parameter declared with ``ADDED`` changes no run id while at its default.

    Exact answer: with ``string.damping_ratio`` marked as added, the reference point's id is
    the sha256 of the canonical JSON without that key; a non-default value enters the JSON,
    and :class:`RunIds` gives the same ids as :func:`run_id_for` either way.
    """
    import dataclasses
    import hashlib
    import json

    from pipeline.model.parameters import PARAMETERS, build_params
    from pipeline.study import hashing

    name = "string.damping_ratio"
    monkeypatch.setitem(PARAMETERS, name, dataclasses.replace(PARAMETERS[name], added=True))
    base = build_params()
    record = json.loads(hashing.canonical_json(base))
    assert name not in record
    expected = hashlib.sha256(hashing.canonical_json(base).encode()).hexdigest()[:16]
    assert hashing.run_id_for(base) == expected

    damped = build_params({name: 0.05})
    assert json.loads(hashing.canonical_json(damped))[name] == 0.05
    ids = hashing.RunIds(base)
    assert ids.run_id(damped, [name]) == hashing.run_id_for(damped) != hashing.run_id_for(base)
    back = hashing.RunIds(damped)
    assert back.run_id(base, [name]) == hashing.run_id_for(base)
