"""Pinned regression: experiment 1 (constant WOB) at the reference operating point.

The numbers below are what this code computed at commit fc2599d (default settings:
7 elements, 100 s, the default ``fast`` integrator at rtol 1e-6, output every 0.01 s),
re-pinned when the mean ROP and bit speed became whole-cycle means (the plain window
mean, ``rop_window_mean_m_h``, kept its pinned values); NOT numbers from the reference
paper: they guard against unintended changes of the physics, the solver or the
metrics. The relative tolerance is 1e-4: changing the integrator (Rosenbrock instead
of Dormand–Prince) or tightening rtol to 1e-8 moves these metrics by at most ~1e-5
relative, while any change to the model or a metric definition moves them by far
more. A deliberate change of the physics should bump
MODEL_VERSION and re-pin these values.

The ROP law only changes the ROP and the penetration (ROP does not feed back into the
dynamics), so the bit-speed and torque metrics are the same under both laws.
"""

from __future__ import annotations

import pytest

from pipeline.api import simulate_point

REL_TOL = 1e-4

#: (rock.rop_law, metrics.window_start_s) → pinned metrics.
PINNED: dict[tuple[str, float], dict[str, float]] = {
    ("linear", 0.0): {
        "rop_mean_m_h": 17.2806374,
        "rop_window_mean_m_h": 16.8302803,
        "bit_rpm_max": 201.6335,
        "bit_rpm_min": 9.15265372,
        "oscillation_period_s": 22.2815325,
        "stick_slip_severity": 0.973276022,
        "penetration_m": 0.467512588,
        "tob_max_knm": 7.41336525,
    },
    ("linear", 30.0): {
        "rop_mean_m_h": 17.3372396,
        "rop_window_mean_m_h": 17.1192437,
        "bit_rpm_max": 201.6335,
        "bit_rpm_min": 20.6145847,
        "oscillation_period_s": 21.9700041,
        "stick_slip_severity": 0.90531451,
        "penetration_m": 0.332882983,
        "tob_max_knm": 7.41336525,
    },
    ("regularized", 0.0): {
        "rop_mean_m_h": 14.1292818,
        "rop_window_mean_m_h": 12.9521084,
        "bit_rpm_max": 201.6335,
        "bit_rpm_min": 9.15265372,
        "oscillation_period_s": 22.2815325,
        "stick_slip_severity": 0.973276022,
        "penetration_m": 0.359783343,
        "tob_max_knm": 7.41336525,
    },
    ("regularized", 30.0): {
        "rop_mean_m_h": 14.1852079,
        "rop_window_mean_m_h": 13.7273901,
        "bit_rpm_max": 201.6335,
        "bit_rpm_min": 20.6145847,
        "oscillation_period_s": 21.9700041,
        "stick_slip_severity": 0.90531451,
        "penetration_m": 0.266937342,
        "tob_max_knm": 7.41336525,
    },
}


@pytest.mark.parametrize(("rop_law", "window_start_s"), list(PINNED))
def test_experiment_1_metrics_are_pinned(rop_law: str, window_start_s: float) -> None:
    """Experiment 1 (A_ex = 0, k_d = 0, 100 s) under ``rop_law`` with the metrics window from
    ``window_start_s``: each pinned metric within relative 1e-4 of the table above (e.g. linear
    law over 30–100 s: mean ROP 17.337 m/h over whole cycles, 17.119 m/h over the window,
    bit-speed period 21.970 s, bit speed 20.61–201.63 RPM)."""
    result = simulate_point(
        {
            "rock.rop_law": rop_law,
            "metrics.window_start_s": window_start_s,
            "metrics.window_start_fraction": 0.0,  # the window starts at window_start_s
        }
    )
    assert result.ok, result.message
    expected = PINNED[(rop_law, window_start_s)]
    actual = {name: result.metrics[name] for name in expected}
    assert actual == pytest.approx(expected, rel=REL_TOL)
