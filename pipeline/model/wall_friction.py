"""Wall friction of the string on the hole: regularized Coulomb on the sliding velocity.

A node's contact point slides with the velocity ``s = (u̇, r_o φ̇)`` (axial, surface)
and speed ``v = |s|``. The wall pushes back along ``−ŝ`` with the force ``μ(v) N``
(``N`` the node's share of the normal force [N]): the axial drag is ``−μ N u̇ / v``
and the torque ``−μ N r_o · r_o φ̇ / v``, so rotation takes over the friction that
axial sliding would feel (the drag reduction by rotation).

The friction coefficient of the sliding speed, with ``v_s`` the regularization speed,
``v_p = max(v_s, ω_p r_o)`` the end of the static plateau (``ω_p`` an angular speed, 0:
no plateau) and ``v_st`` the Stribeck speed (docs/model.md, wall friction):

    μ(v) = μ_s x (2 − x),  x = v / v_s                      for v ≤ v_s
    μ(v) = μ_s                                              for v_s < v ≤ v_p
    μ(v) = μ_k + (μ_s − μ_k) exp(−((v − v_p) / v_st)²)       for v > v_p

It rises from 0 to ``μ_s`` at ``v_s`` with zero slope there (C¹), stays there up to
``v_p``, then falls to ``μ_k``: a pipe at rest holds any load up to ``μ_s N`` by creeping
slower than ``v_s``, and slides at ``μ_k`` once well above ``v_p``. The plateau is the
set-valued law of Aarsnes & Shor (2018), regularized: a cell turning slower than their
threshold ``ω_p`` is held by up to the static friction, a faster one slides at the
kinetic. ``μ(v) / v`` is finite at ``v = 0``
(``2 μ_s / v_s``), so the force is smooth there.

The laws are plain arithmetic on numbers or arrays (``np.minimum`` / ``np.maximum``, no
branches), for the reference path's vectors of nodes. The compiled kernels evaluate the
force once per node and right-hand side (37 million times in a 100-s run of the deviated
string), so they compile :func:`friction_law_scalar`, the same law for one node with
branches: 6 ns a call against 18 ns for the branch-free form; the tests hold the two to
round-off over every branch.
"""

from __future__ import annotations

import math

import numpy as np

#: Beyond this many Stribeck speeds past the plateau the fall to kinetic is complete to
#: round-off (exp(−36) = 2e-16): the scalar form skips the exponential there.
_STRIBECK_SPAN = 6.0


def law_coefficients(well) -> tuple[float, float, float, float, float]:
    """``(μ_s, μ_k, v_s, v_st, ω_p)`` of a :class:`~pipeline.model.parameters.WellParams`,
    in the order the laws below take them after the node's normal force and radius."""
    return (
        well.friction_static,
        well.friction_kinetic,
        well.friction_speed_m_s,
        well.friction_stribeck_m_s,
        well.friction_plateau_rad_s,
    )


def friction_coefficient(v, mu_s, mu_k, v_s, v_st, v_p=0.0):
    """``(μ(v), μ(v)/v [s/m], dμ/dv [s/m])`` at sliding speed ``v ≥ 0`` [m/s], the static
    plateau ending at ``max(v_s, v_p)`` [m/s]."""
    x = np.minimum(v / v_s, 1.0)
    over = np.maximum(v - np.maximum(v_s, v_p), 0.0)
    decay = np.exp(-((over / v_st) ** 2))
    drop = (mu_s - mu_k) * (1.0 - decay)
    mu = mu_s * x * (2.0 - x) - drop
    per_speed = (mu_s * (2.0 - x) - drop) / np.maximum(v, v_s)  # x (2 − x) / v = (2 − x) / v_s
    slope = 2.0 * mu_s * (1.0 - x) / v_s - 2.0 * (mu_s - mu_k) * over / (v_st * v_st) * decay
    return mu, per_speed, slope


def friction_law(axial_rate, twist_rate, normal_n, radius_m, mu_s, mu_k, v_s, v_st, omega_p):
    """``(axial force [N], torque [N m])`` of the wall on a node, both opposing the sliding.

    ``axial_rate`` u̇ [m/s], ``twist_rate`` φ̇ [rad/s], ``normal_n`` the node's normal
    force N [N], ``radius_m`` its contact radius r_o [m], ``omega_p`` the angular speed
    that ends the static plateau [rad/s] (0: none).
    """
    surface = radius_m * twist_rate
    v = np.sqrt(axial_rate * axial_rate + surface * surface)
    # μ(v)/v of friction_coefficient, written out: the kernels compile this function alone
    x = np.minimum(v / v_s, 1.0)
    plateau = np.maximum(v_s, omega_p * radius_m)
    drop = (mu_s - mu_k) * (1.0 - np.exp(-((np.maximum(v - plateau, 0.0) / v_st) ** 2)))
    k = normal_n * (mu_s * (2.0 - x) - drop) / np.maximum(v, v_s)
    return -k * axial_rate, -k * radius_m * surface


def friction_law_scalar(axial_rate, twist_rate, normal_n, radius_m, mu_s, mu_k, v_s, v_st, omega_p):
    """:func:`friction_law` for one node (floats), with branches instead of ``np.minimum``
    and the exponential left out where it is below round-off."""
    surface = radius_m * twist_rate
    v = math.sqrt(axial_rate * axial_rate + surface * surface)
    if v <= v_s:  # the regularized zone: μ/v = μ_s (2 − x) / v_s
        k = normal_n * mu_s * (2.0 - v / v_s) / v_s
    else:
        over = v - max(v_s, omega_p * radius_m)
        if over <= 0.0:  # on the static plateau
            k = normal_n * mu_s / v
        else:
            z = over / v_st
            kept = math.exp(-z * z) if z < _STRIBECK_SPAN else 0.0
            k = normal_n * (mu_k + (mu_s - mu_k) * kept) / v
    return -k * axial_rate, -k * radius_m * surface


def friction_law_derivatives(
    axial_rate, twist_rate, normal_n, radius_m, mu_s, mu_k, v_s, v_st, omega_p
):
    """``(∂F/∂u̇, ∂F/∂φ̇, ∂T/∂u̇, ∂T/∂φ̇)`` of :func:`friction_law`; ``∂F/∂φ̇ = ∂T/∂u̇``.

    With ``g = μ/v`` and ``μ' = dμ/dv``, ``∂(force)/∂s = −N (g (I − ŝŝᵀ) + μ' ŝŝᵀ)``:
    the friction's slope along the sliding direction and ``μ/v`` across it.
    """
    surface = radius_m * twist_rate
    v = np.sqrt(axial_rate * axial_rate + surface * surface)
    # friction_coefficient's μ/v and dμ/dv, written out (the kernels compile this alone)
    x = np.minimum(v / v_s, 1.0)
    over = np.maximum(v - np.maximum(v_s, omega_p * radius_m), 0.0)
    decay = np.exp(-((over / v_st) ** 2))
    g = (mu_s * (2.0 - x) - (mu_s - mu_k) * (1.0 - decay)) / np.maximum(v, v_s)
    slope = 2.0 * mu_s * (1.0 - x) / v_s - 2.0 * (mu_s - mu_k) * over / (v_st * v_st) * decay
    inv = 1.0 / np.maximum(v, 1e-300)
    a = axial_rate * inv
    b = surface * inv
    cross = -normal_n * (slope - g) * a * b * radius_m
    d_axial = -normal_n * (g * (1.0 - a * a) + slope * a * a)
    d_twist = -normal_n * radius_m * radius_m * (g * (1.0 - b * b) + slope * b * b)
    return d_axial, cross, cross, d_twist


def friction_law_derivatives_scalar(
    axial_rate, twist_rate, normal_n, radius_m, mu_s, mu_k, v_s, v_st, omega_p
):
    """:func:`friction_law_derivatives` for one node (floats), with branches as
    :func:`friction_law_scalar`; the kernels' Jacobian compiles this form."""
    surface = radius_m * twist_rate
    v = math.sqrt(axial_rate * axial_rate + surface * surface)
    if v <= v_s:
        x = v / v_s
        g = mu_s * (2.0 - x) / v_s
        slope = 2.0 * mu_s * (1.0 - x) / v_s
    else:
        over = v - max(v_s, omega_p * radius_m)
        if over <= 0.0:
            g, slope = mu_s / v, 0.0
        else:
            z = over / v_st
            kept = math.exp(-z * z) if z < _STRIBECK_SPAN else 0.0
            g = (mu_k + (mu_s - mu_k) * kept) / v
            slope = -2.0 * (mu_s - mu_k) * over / (v_st * v_st) * kept
    inv = 1.0 / max(v, 1e-300)
    a = axial_rate * inv
    b = surface * inv
    cross = -normal_n * (slope - g) * a * b * radius_m
    d_axial = -normal_n * (g * (1.0 - a * a) + slope * a * a)
    d_twist = -normal_n * radius_m * radius_m * (g * (1.0 - b * b) + slope * b * b)
    return d_axial, cross, cross, d_twist
