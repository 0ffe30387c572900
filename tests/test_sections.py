"""Strings of sections (docs/model.md §12): mesh, static state, exact frequencies, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from pipeline.errors import ParameterError
from pipeline.model.assembly import assemble
from pipeline.model.mesh import build_mesh, element_counts
from pipeline.model.modal import (
    exact_frequencies,
    fem_frequencies,
    string_pieces,
    transfer_frequencies,
)
from pipeline.model.parameters import build_params
from pipeline.study.hashing import run_id_for

PIPE = {"name": "drill pipe", "length_m": 2000, "od_mm": 127, "id_mm": 108.6}
HWDP = {"name": "HWDP", "length_m": 400, "od_mm": 127, "id_mm": 76.2}
COLLARS = {"name": "collars", "length_m": 600, "od_mm": 171.45, "id_mm": 71.4}
TWO = [{**PIPE, "length_m": 2400}, COLLARS]
THREE = [PIPE, HWDP, COLLARS]
JOINT = {"od_mm": 168.3, "id_mm": 82.55, "length_m": 0.5, "spacing_m": 9.1}


def sectioned(sections: list[dict[str, object]], **more: object) -> object:
    return build_params({"string.sections": sections, **more})


# ------------------------------------------------------------------ the parameter
def test_without_sections_the_string_and_its_run_id_are_todays() -> None:
    """An empty section list is today's uniform pipe: same assembly bit for bit, same id."""
    plain, empty = build_params({}), build_params({"string.sections": []})
    assert run_id_for(plain) == run_id_for(empty)
    a, b = assemble(plain), assemble(empty)
    for x, y in ((a.axial_full, b.axial_full), (a.torsion, b.torsion)):
        for m in ("mass", "stiffness", "damping"):
            assert np.array_equal(getattr(x, m).diag, getattr(y, m).diag)
    assert a.static_hook_load_n == b.static_hook_load_n
    assert a.element_length_m == 3000.0 / 7


def test_sections_set_the_length_and_enter_the_run_id_in_order() -> None:
    """With sections the length is their sum; reordering them changes the run id, the
    same list given as mappings or as JSON text gives the same id."""
    import json

    p = sectioned(THREE)
    assert p.string.length_m == 3000.0
    assert sectioned([PIPE, {**HWDP, "length_m": 500}, COLLARS]).string.length_m == 3100.0
    assert run_id_for(p) != run_id_for(sectioned([PIPE, COLLARS, HWDP]))
    assert run_id_for(p) == run_id_for(build_params({"string.sections": json.dumps(THREE)}))
    assert run_id_for(p) != run_id_for(build_params({}))


@pytest.mark.parametrize(
    ("overrides", "named"),
    [
        ({"string.length_m": 2900}, "string.length_m"),
        ({"string.sections": [PIPE, {**HWDP, "id_mm": 127}, COLLARS]}, "string.sections[1] (HWDP)"),
        ({"string.sections": [PIPE, {**HWDP, "id_mm": 130}, COLLARS]}, "string.sections[1] (HWDP)"),
        ({"string.sections": [{**PIPE, "od_mm": -5}, COLLARS]}, "string.sections[0] (drill pipe)"),
        ({"string.sections": [PIPE, {**COLLARS, "length_m": 0}]}, "string.sections[1] (collars)"),
        ({"string.sections": [PIPE, {**COLLARS, "colour": 3}]}, "string.sections[1] (collars)"),
        (
            {"string.sections": [{**PIPE, "tool_joint": {**JOINT, "id_mm": 200}}]},
            "string.sections[0] (drill pipe)",
        ),
        ({"string.n_elements": 2}, "string.n_elements"),
    ],
)
def test_bad_sections_name_the_section(overrides: dict[str, object], named: str) -> None:
    """Lengths that disagree, an inverted or negative diameter, ID >= OD, an unknown key,
    fewer elements than sections: a ParameterError naming the key or section."""
    base = {"string.sections": THREE, **overrides}
    with pytest.raises(ParameterError, match=f"`{re_escape(named)}"):
        build_params(base)


def re_escape(text: str) -> str:
    import re

    return re.escape(text)


# ------------------------------------------------------------------ the mesh
def test_element_counts_share_out_as_evenly_as_the_boundaries_allow() -> None:
    """n_elements in all, each section >= 1, the longest element as short as can be (no
    move of one element from one section to another shortens it); a target length gives
    ceil(L_i / h) per section; one section gets every element."""
    lengths = [2000.0, 400.0, 600.0]
    for n in (3, 4, 7, 30, 301):
        counts = element_counts(lengths, n)
        assert sum(counts) == n and min(counts) >= 1
        longest = max(length / c for length, c in zip(lengths, counts, strict=True))
        for i in range(3):
            for j in range(3):
                if i != j and counts[j] > 1:
                    moved = list(counts)
                    moved[i] += 1
                    moved[j] -= 1
                    alt = max(length / c for length, c in zip(lengths, moved, strict=True))
                    assert alt >= longest - 1e-12
    assert element_counts(lengths, 7, 10.0) == [200, 40, 60]
    assert element_counts(lengths, 7, 7.0) == [286, 58, 86]
    assert element_counts([3000.0], 7) == [7]


def test_section_boundaries_are_nodes_and_per_element_arrays_follow_the_sections() -> None:
    """Node depths run 0 … L with the section ends among them; radii, lengths and the
    contact radius (the joints' OD where there are joints) follow the sections."""
    joint_pipe = {**PIPE, "tool_joint": JOINT}
    p = sectioned([joint_pipe, HWDP, COLLARS], **{"string.n_elements": 30})
    a = assemble(p)
    n = a.n_elements
    assert n == 30 and a.element_lengths_m.shape == (n,) and a.node_depth_m.shape == (n + 1,)
    assert a.node_depth_m[0] == 0.0 and a.node_depth_m[-1] == pytest.approx(3000.0, abs=1e-9)
    for boundary in (2000.0, 2400.0):
        assert np.min(np.abs(a.node_depth_m - boundary)) < 1e-9
    assert np.allclose(np.diff(a.node_depth_m), a.element_lengths_m)
    mesh = build_mesh(p.string)
    top = mesh.section_of_element == 0
    assert np.allclose(a.element_outer_radius_m[top], 0.16830 / 2)
    assert np.allclose(a.element_outer_radius_m[mesh.section_of_element == 2], 0.17145 / 2)


def test_static_state_against_the_piecewise_hanging_bar() -> None:
    """Buoyed string of three sections with smeared joints, bit pushed up by the WOB: the
    tension at depth x is the buoyed weight below x plus the bit's minus the WOB, and the
    displacement the integral of T / EA from the top; linear elements are exact at the
    nodes (boundaries on nodes)."""
    joint_pipe = {**PIPE, "tool_joint": JOINT}
    p = sectioned(
        [joint_pipe, HWDP, COLLARS],
        **{"string.n_elements": 60, "well.mud_density_kg_m3": 1200.0, "rock.wob_kn": 100},
    )
    a = assemble(p)
    g, mud, rho = 9.81, 1200.0, 8010.0
    buoy = 1 - mud / rho

    def area(od: float, i_d: float) -> float:
        return math.pi / 4 * (od**2 - i_d**2) * 1e-6

    joint_extra = rho * (area(168.3, 82.55) - area(127, 108.6)) * 0.5 / 9.1
    w = [  # buoyed weight per metre of each section
        (rho * area(127, 108.6) + joint_extra) * g * buoy,
        rho * area(127, 76.2) * g * buoy,
        rho * area(171.45, 71.4) * g * buoy,
    ]
    ea = [207e9 * area(127, 108.6), 207e9 * area(127, 76.2), 207e9 * area(171.45, 71.4)]
    tops = [0.0, 2000.0, 2400.0, 3000.0]
    bit = 5000 * g * buoy - 100e3

    def tension(x: float) -> float:
        below = sum(wk * max(0.0, tops[k + 1] - max(x, tops[k])) for k, wk in enumerate(w))
        return below + bit

    def displacement(x: float) -> float:
        total = 0.0
        for k in range(3):
            lo, hi = tops[k], min(x, tops[k + 1])
            if hi > lo:  # T is linear on the section: the midpoint rule is exact
                total += (hi - lo) * tension(0.5 * (lo + hi)) / ea[k]
        return total

    exact_t = np.array([tension(x) for x in a.node_depth_m])
    exact_u = np.array([displacement(x) for x in a.node_depth_m])
    assert np.allclose(a.static_tension_n, exact_t, rtol=1e-10, atol=1e-6)
    assert a.static_tension_n[0] == pytest.approx(a.static_hook_load_n, rel=1e-12)
    assert np.allclose(a.static_displacement_m, exact_u, rtol=1e-9, atol=1e-12)
    assert np.allclose(a.element_buoyed_weight_n_m[:40], w[0], rtol=1e-12)


def test_lumped_and_smeared_joints_carry_the_same_steel() -> None:
    """Lumped tool joints: the same total mass, inertia and weight as smeared ones, as
    point bodies (the matrices differ, the sums do not)."""
    joint_pipe = {**PIPE, "tool_joint": JOINT}
    common = {"string.sections": [joint_pipe, HWDP, COLLARS], "string.element_length_m": 10.0,
              "string.mass_matrix": "lumped"}  # fmt: skip
    smeared = assemble(build_params(common))
    lumped = assemble(build_params({**common, "string.tool_joints": "lumped"}))
    for field in ("axial_full", "torsion"):
        s, m = getattr(smeared, field).mass, getattr(lumped, field).mass
        assert np.sum(m.diag) == pytest.approx(np.sum(s.diag), rel=1e-12)
        assert not np.allclose(m.diag, s.diag)
    assert lumped.suspended_weight_n == pytest.approx(smeared.suspended_weight_n, rel=1e-12)
    assert np.sum(lumped.gravity_load_n) == pytest.approx(np.sum(smeared.gravity_load_n))


# ------------------------------------------------------------------ frequencies
def test_one_section_transfer_matrices_reproduce_the_closed_form() -> None:
    """The uniform pipe as one section: the transfer-matrix roots equal the closed-form
    frequency equations' roots (model.md §9) to round-off."""
    p = build_params({})
    closed, transfer = exact_frequencies(p, 8), transfer_frequencies(p, 8)
    np.testing.assert_allclose(transfer.axial_rad_s, closed.axial_rad_s, rtol=1e-12)
    np.testing.assert_allclose(transfer.torsional_rad_s, closed.torsional_rad_s, rtol=1e-12)
    one = sectioned([{"name": "pipe", "length_m": 3000, "od_mm": 127, "id_mm": 108.6}])
    np.testing.assert_allclose(exact_frequencies(one, 8).axial_rad_s, closed.axial_rad_s,
                               rtol=1e-12)  # fmt: skip


def _shooting(params: object, field: str, omega: float) -> float:
    """The frequency function by integrating ``u' = N/R, N' = −m ω² u`` (scipy's DOP853)
    through every piece, with the point bodies' jumps: an independent computation."""
    pieces = string_pieces(params, field)  # type: ignore[arg-type]
    if field == "axial":
        pieces = pieces[:-1]  # the bit's axial dof is locked
    y = np.array([1.0, 0.0])
    for piece in pieces:
        if piece.length_m == 0.0:
            y = np.array([y[0], y[1] - piece.inertia_per_length * omega**2 * y[0]])
            continue
        m, r = piece.inertia_per_length, piece.rigidity
        sol = solve_ivp(lambda _x, z, m=m, r=r: [z[1] / r, -m * omega**2 * z[0]],
                        (0.0, piece.length_m), y, method="DOP853", rtol=1e-11)  # fmt: skip
        y = sol.y[:, -1]
    return float(y[0] if field == "axial" else y[1])


@pytest.mark.parametrize("sections", [TWO, THREE], ids=["pipe+collars", "pipe+HWDP+collars"])
def test_exact_roots_agree_with_shooting_and_fem_within_a_thousandth(
    sections: list[dict[str, object]],
) -> None:
    """Two- and three-section strings: each transfer-matrix root is a root of the shot ODE
    (to 1e-9) and the 10-m-element FEM frequencies are within 0.1 % of them, 5 per field."""
    p = sectioned(sections, **{"string.element_length_m": 10.0})
    exact, fem = exact_frequencies(p, 5), fem_frequencies(p, 5)
    for field, roots in (("axial", exact.axial_rad_s), ("torsion", exact.torsional_rad_s)):
        for root in roots:
            shot = brentq(lambda w, f=field: _shooting(p, f, w), root * 0.999, root * 1.001,
                          xtol=1e-12)  # fmt: skip
            assert shot == pytest.approx(root, rel=1e-9)
    np.testing.assert_allclose(fem.axial_rad_s, exact.axial_rad_s, rtol=1e-3)
    np.testing.assert_allclose(fem.torsional_rad_s, exact.torsional_rad_s, rtol=1e-3)


def test_fem_converges_at_order_two_on_three_sections() -> None:
    """Three sections (2000 + 400 + 600 m) at 100, 50, 25, 12.5 m elements: the error of
    the first four frequencies of each field falls as h² (log-log slope 2 ± 0.1)."""
    p0 = sectioned(THREE)
    exact = exact_frequencies(p0, 4)
    hs = [100.0, 50.0, 25.0, 12.5]
    errors = {"axial": [], "torsion": []}  # type: dict[str, list[np.ndarray]]
    for h in hs:
        fem = fem_frequencies(p0.with_overrides({"string.element_length_m": h}), 4)
        errors["axial"].append(np.abs(fem.axial_rad_s / exact.axial_rad_s - 1))
        errors["torsion"].append(np.abs(fem.torsional_rad_s / exact.torsional_rad_s - 1))
    for field, e in errors.items():
        for mode in range(4):
            slope = np.polyfit(np.log(hs), np.log([row[mode] for row in e]), 1)[0]
            assert slope == pytest.approx(2.0, abs=0.1), (field, mode, slope)


def test_lumped_joint_frequencies_converge_to_their_own_transfer_roots() -> None:
    """Lumped joints: the FEM at 5-m elements is within 0.1 % of the transfer matrices with
    point bodies at the joints, and smearing moves the lowest five by under 0.5 %."""
    joint_pipe = {**PIPE, "tool_joint": JOINT}
    common = {"string.sections": [joint_pipe, HWDP, COLLARS], "string.element_length_m": 5.0}
    lumped = build_params({**common, "string.tool_joints": "lumped"})
    smeared = build_params(common)
    exact_l, exact_s = exact_frequencies(lumped, 5), exact_frequencies(smeared, 5)
    fem_l = fem_frequencies(lumped, 5)
    np.testing.assert_allclose(fem_l.axial_rad_s, exact_l.axial_rad_s, rtol=1e-3)
    np.testing.assert_allclose(fem_l.torsional_rad_s, exact_l.torsional_rad_s, rtol=1e-3)
    np.testing.assert_allclose(exact_s.axial_rad_s, exact_l.axial_rad_s, rtol=5e-3)
    np.testing.assert_allclose(exact_s.torsional_rad_s, exact_l.torsional_rad_s, rtol=5e-3)


def test_linear_stability_runs_on_the_sectioned_mesh() -> None:
    """`pipeline stability` on three sections: the torsional system is the mesh's (N + 1
    nodes) and the steady twist carries the bit torque down the string."""
    from pipeline.model.stability import analyze, torsional_system

    p = sectioned(THREE, **{"string.element_length_m": 100.0})
    system = torsional_system(p)
    assert system.size == assemble(p).n_elements + 1 == 31
    result = analyze(p)
    assert result.steady.drive_torque_n_m == pytest.approx(result.steady.bit_torque_n_m)
    assert math.isfinite(result.growth_rate_1_s)
