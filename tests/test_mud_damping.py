"""Mud buoyancy and distributed viscous damping (docs/model.md, real strings)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import ParameterError
from pipeline.model.assembly import assemble
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate


def test_buoyancy_scales_the_hook_load_and_the_static_tension():
    """A string in mud of density ρ_m weighs (1 − ρ_m/ρ_s) of its weight in air.

    Exact answer: hook load = (1 − ρ_m/ρ_s)(ρ_s A g L + M_bit g) − WOB, and the static
    stretch of the string with the same WOB removed is that factor times the stretch in air.
    """
    air = assemble(build_params())
    mud = assemble(build_params({"well.mud_density_kg_m3": 1200.0}))
    factor = 1.0 - 1200.0 / 8010.0
    assert mud.suspended_weight_n == pytest.approx(factor * air.suspended_weight_n, rel=1e-12)
    wob = build_params().rock.wob_n
    assert mud.static_hook_load_n == pytest.approx(factor * air.suspended_weight_n - wob, 1e-12)
    free_air = assemble(build_params({"rock.wob_kn": 0.0})).static_displacement_m
    free_mud = assemble(
        build_params({"rock.wob_kn": 0.0, "well.mud_density_kg_m3": 1200.0})
    ).static_displacement_m
    np.testing.assert_allclose(free_mud, factor * free_air, rtol=1e-12, atol=1e-15)


def test_viscous_damping_on_a_uniform_speed_is_c_times_length():
    """A drag ``c v`` per metre on a string moving as a rigid body at unit speed is ``c L``.

    Exact answer: the damping matrix applied to the all-ones vector sums to ``c L``
    (torsion, and the full axial block), with Rayleigh damping off; consistent and lumped.
    """
    for mass_matrix in ("consistent", "lumped"):
        p = build_params(
            {
                "string.viscous_damping_axial": 3.0,
                "string.viscous_damping_torsional": 0.7,
                "string.mass_matrix": mass_matrix,
                "string.n_elements": 13,
            }
        )
        a = assemble(p)
        ones_t = np.ones(a.torsion.damping.size)
        ones_a = np.ones(a.axial_full.damping.size)
        assert a.torsion.damping.matvec(ones_t).sum() == pytest.approx(0.7 * 3000.0, rel=1e-12)
        assert a.axial_full.damping.matvec(ones_a).sum() == pytest.approx(3.0 * 3000.0, 1e-12)


def test_viscous_drag_slows_a_free_spinning_string_exponentially():
    """A free string (no controller, no bit torque) spinning rigidly loses speed as
    ``exp(−c L t / J_total)``.

    Exact answer at t = 20 s with c = 0.005 N m s/rad per m and end bodies of negligible
    inertia: the bit speed is ``Ω0 exp(−c t / (ρ J))``; a rigid rotation stays rigid
    because the drag per unit inertia is the same all along the pipe.
    """
    c = 0.005
    p = build_params(
        {
            "string.viscous_damping_torsional": c,
            "top_drive.kp": 0.0,
            "top_drive.ki": 0.0,
            "rock.a4_n_rad": 0.0,
            "rock.a5_n_m": 0.0,
            "simulation.duration_s": 20.0,
            "simulation.initial_rpm": 100.0,
            "simulation.method": "fast",
            "top_drive.inertia_kg_m2": 1e-3,
            "bit.inertia_kg_m2": 1e-3,
            "simulation.rtol": 1e-9,
            "simulation.atol": 1e-11,
        }
    )
    result = simulate(p)
    s = p.string
    j_total = s.density_kg_m3 * s.polar_moment_m4 * s.length_m + 2e-3
    expected = 100.0 * np.exp(-c * s.length_m * 20.0 / j_total)
    assert result.timeseries["bit_rpm"][-1] == pytest.approx(expected, rel=1e-5)
    assert result.timeseries["top_rpm"][-1] == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("string.viscous_damping_axial", -1.0),
        ("string.viscous_damping_torsional", float("nan")),
        ("well.mud_density_kg_m3", -5.0),
        ("well.mud_density_kg_m3", 9000.0),
    ],
)
def test_bad_mud_and_damping_values_name_the_key(name, value):
    with pytest.raises(ParameterError, match=name.replace(".", r"\.")):
        build_params({name: value})
