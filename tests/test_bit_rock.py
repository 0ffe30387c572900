"""Bit–rock law (model.md §6): regularized torque on bit and the two rate-of-penetration laws."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from pipeline.model.bit_rock import (
    bit_torque,
    bit_torque_derivatives,
    rate_of_penetration,
    rate_of_penetration_derivatives,
)
from pipeline.model.parameters import RockParams

ROCK = RockParams()
REGULARIZED = dataclasses.replace(ROCK, rop_law="regularized")
WOB_N = 120e3


def _unregularized_rop(w: np.ndarray, wob: float) -> np.ndarray:
    return -ROCK.a1_m_s + ROCK.a2_m_n_s * wob + ROCK.a3_m_rad * w


def test_bit_torque_is_odd() -> None:
    """T_bit(−w) = −T_bit(w) for w on (0, 50] rad/s at 0, 60 and 120 kN (to round-off), T(0) = 0."""
    w = np.linspace(1e-3, 50.0, 2001)
    for wob in (0.0, 60e3, WOB_N):
        torque = bit_torque(w, wob, ROCK)
        np.testing.assert_allclose(bit_torque(-w, wob, ROCK), -torque, rtol=1e-14, atol=1e-10)
        assert float(bit_torque(0.0, wob, ROCK)) == 0.0


def test_bit_torque_resists_rotation_at_drilling_wob() -> None:
    """T_bit(w > 0) > 0 for WOB ≥ a1/a2 = 60.45 kN (the depth-of-cut term is then ≥ 0). Below
    ≈ 40 kN the correlation, used outside its range, gives T_bit < 0 near w ≈ 1.5 ε
    (at WOB = 0: min ≈ −3.24 kN m at w ≈ 3.05 rad/s): the rock would drive the bit."""
    w = np.linspace(1e-3, 50.0, 20001)
    for wob in (ROCK.a1_m_s / ROCK.a2_m_n_s, 80e3, WOB_N, 300e3):
        assert np.all(bit_torque(w, wob, ROCK) > 0)
    assert float(bit_torque(w, 0.0, ROCK).min()) == pytest.approx(-3243.6, abs=0.5)


def test_bit_torque_tends_to_the_correlation() -> None:
    """For |w| ≫ ε, T_bit → T∞ = a4 · ROP/w + a5 with ROP = −a1 + a2 WOB + a3 w. Expanding
    (1 + ε²/w²)^(−p): T_bit/T∞ − 1 = −(ε/w)² c(w) + O((ε/w)⁴) with
    c = (2 K a4/w + 1.5 a3 a4 + 0.5 a5)/T∞, K = −a1 + a2 WOB (here c ∈ [0.99, 1.35]);
    checked for w = 20…640 rad/s with remainder ≤ 3 (ε/w)⁴; odd, so the same for w < 0."""
    w = np.array([20.0, 40.0, 80.0, 160.0, 320.0, 640.0])
    k = -ROCK.a1_m_s + ROCK.a2_m_n_s * WOB_N
    limit = ROCK.a4_n_rad * _unregularized_rop(w, WOB_N) / w + ROCK.a5_n_m
    c = 2 * k * ROCK.a4_n_rad / w + 1.5 * ROCK.a3_m_rad * ROCK.a4_n_rad + 0.5 * ROCK.a5_n_m
    c /= limit
    ratio = (ROCK.eps_rad_s / w) ** 2
    error = bit_torque(w, WOB_N, ROCK) / limit - 1.0
    assert np.all(np.abs(error) <= 1.5 * ratio)
    assert np.all(np.abs(error + ratio * c) <= 3.0 * ratio**2)
    np.testing.assert_allclose(bit_torque(-w, WOB_N, ROCK) / -limit - 1.0, error, atol=1e-14)


def test_bit_torque_maximum_at_120_kn() -> None:
    """Max of T_bit over w ∈ (0, 20] rad/s at WOB = 120 kN, ε = 2 rad/s: located with bounded
    minimize_scalar, pinned at w* = 3.89223732 rad/s (≈ 37.17 RPM), T* = 7413.36572 N m
    (rtol 1e-6); at w*, ∂T/∂w = 0 (brentq on the analytic derivative gives the same w*)."""
    result = minimize_scalar(
        lambda w: -float(bit_torque(w, WOB_N, ROCK)),
        bounds=(1e-9, 20.0),
        method="bounded",
        options={"xatol": 1e-10},
    )
    assert result.success
    assert result.x == pytest.approx(3.8922373208, rel=1e-6)
    assert -result.fun == pytest.approx(7413.3657244, rel=1e-6)
    stationary = brentq(lambda w: bit_torque_derivatives(w, WOB_N, ROCK)[0], 1.0, 10.0, xtol=1e-13)
    assert stationary == pytest.approx(result.x, rel=1e-6)
    # The torque past the peak decays towards the correlation's ≈ 5.9 kN m at 20 rad/s.
    assert float(bit_torque(20.0, WOB_N, ROCK)) < -result.fun


@pytest.mark.parametrize("w", [-7.0, -0.3, 0.0, 0.05, 1.0, 2.0, 3.9, 10.47, 25.0])
@pytest.mark.parametrize("wob", [0.0, 80e3, 120e3])
def test_bit_torque_derivatives_match_finite_differences(w: float, wob: float) -> None:
    """∂T/∂w and ∂T/∂WOB equal central differences (steps 1e-5 rad/s, 1 N) to rtol 1e-7."""
    d_w, d_wob = bit_torque_derivatives(w, wob, ROCK)
    hw, hf = 1e-5, 1.0
    fd_w = float(bit_torque(w + hw, wob, ROCK) - bit_torque(w - hw, wob, ROCK)) / (2 * hw)
    fd_wob = float(bit_torque(w, wob + hf, ROCK) - bit_torque(w, wob - hf, ROCK)) / (2 * hf)
    assert d_w == pytest.approx(fd_w, rel=1e-7, abs=1e-6)
    assert d_wob == pytest.approx(fd_wob, rel=1e-7, abs=1e-12)


@pytest.mark.parametrize("rock", [ROCK, REGULARIZED], ids=["linear", "regularized"])
@pytest.mark.parametrize("w", [0.5, 2.0, 5.0, 10.47, 30.0])
@pytest.mark.parametrize("wob", [80e3, 120e3, 200e3])
def test_rop_derivatives_match_finite_differences(rock: RockParams, w: float, wob: float) -> None:
    """∂ROP/∂w and ∂ROP/∂WOB equal central differences where ROP > 0 (rtol 1e-7)."""
    assert float(rate_of_penetration(w, wob, rock)) > 0
    d_w, d_wob = rate_of_penetration_derivatives(w, wob, rock)
    hw, hf = 1e-5, 1.0
    fd_w = float(rate_of_penetration(w + hw, wob, rock) - rate_of_penetration(w - hw, wob, rock))
    fd_wob = float(rate_of_penetration(w, wob + hf, rock) - rate_of_penetration(w, wob - hf, rock))
    assert d_w == pytest.approx(fd_w / (2 * hw), rel=1e-7, abs=1e-14)
    assert d_wob == pytest.approx(fd_wob / (2 * hf), rel=1e-7, abs=1e-16)


@pytest.mark.parametrize("rock", [ROCK, REGULARIZED], ids=["linear", "regularized"])
def test_rop_derivatives_vanish_where_clipped(rock: RockParams) -> None:
    """Where ROP is clipped to 0 (w < 0, or a WOB too small to drill) both derivatives are 0."""
    assert rate_of_penetration_derivatives(-3.0, WOB_N, rock) == (0.0, 0.0)
    assert rate_of_penetration_derivatives(1.0, 0.0, rock) == (0.0, 0.0)


def test_linear_rop_at_the_operating_point() -> None:
    """ROP = −a1 + a2·WOB + a3·Ω at 100 RPM, 120 kN = (−3.429e-3 + 5.672e-8·1.2e5
    + 1.374e-4·10π/3) m/s = 4.81620e-3 m/s = 17.338 m/h (spec: about 17.3 m/h)."""
    omega = 100 * math.pi / 30
    exact = (-3.429e-3 + 5.672e-8 * 1.2e5 + 1.374e-4 * omega) * 3600
    rop_m_h = float(rate_of_penetration(omega, WOB_N, ROCK)) * 3600
    assert rop_m_h == pytest.approx(exact, rel=1e-14)
    assert rop_m_h == pytest.approx(17.3, abs=0.05)


def test_regularized_rop_tends_to_linear() -> None:
    """For w ≫ ε the regularized ROP → the linear law ROP∞ with relative error
    −(ε/w)² (2K + 1.5 a3 w)/ROP∞ + O((ε/w)⁴), K = −a1 + a2 WOB; checked for w = 20…640 rad/s
    with remainder ≤ 3 (ε/w)⁴. At w = 0 the regularized ROP is exactly 0."""
    w = np.array([20.0, 40.0, 80.0, 160.0, 320.0, 640.0])
    k = -ROCK.a1_m_s + ROCK.a2_m_n_s * WOB_N
    limit = _unregularized_rop(w, WOB_N)
    ratio = (ROCK.eps_rad_s / w) ** 2
    error = rate_of_penetration(w, WOB_N, REGULARIZED) / limit - 1
    assert np.all(np.abs(error) <= 2.0 * ratio)
    assert np.all(np.abs(error + ratio * (2 * k + 1.5 * ROCK.a3_m_rad * w) / limit) <= 3 * ratio**2)
    np.testing.assert_allclose(rate_of_penetration(w, WOB_N, ROCK), limit, rtol=1e-15)
    assert float(rate_of_penetration(0.0, WOB_N, REGULARIZED)) == 0.0


@pytest.mark.parametrize("rock", [ROCK, REGULARIZED], ids=["linear", "regularized"])
def test_rop_is_zero_backwards_and_never_negative(rock: RockParams) -> None:
    """ROP = 0 for every w < 0; ROP ≥ 0 everywhere, also at WOB = 0 where −a1 + a3 w < 0 for
    small w (the bit cannot drill upwards); positive at the operating point."""
    w = np.linspace(-30.0, 30.0, 601)
    for wob in (0.0, 30e3, WOB_N, 300e3):
        rop = rate_of_penetration(w, wob, rock)
        assert np.all(rop[w < 0] == 0.0)
        assert np.all(rop >= 0.0)
    wob_grid, w_grid = np.meshgrid(np.linspace(0, 3e5, 31), w)
    assert np.all(rate_of_penetration(w_grid, wob_grid, rock) >= 0.0)
    assert float(rate_of_penetration(10.0, WOB_N, rock)) > 0.0
