"""``pipeline stability [--config FILE] [--set NAME=VALUE]... [--json]``.

Linear stability of steady drilling.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from pipeline.cli._common import add_set_option, overrides_of


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "stability",
        help="eigenvalues of steady drilling and the critical WOB, without simulating",
        description=(
            "Linearize the torsional model at its steady state (every node turning at the "
            "target speed, constant WOB) and print the leading eigenvalue, the mode it "
            "belongs to and the WOB at the same speed and gains where the controller mode, "
            "and where any mode, turns unstable."
        ),
    )
    add_set_option(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.api import stability_point

    result: Any = stability_point(overrides_of(args))
    if result.params.excitation.amplitude_kn != 0.0:
        print(
            "Note: the axial excitation is left out; the analysis is about steady drilling at "
            "constant WOB, which excited runs never reach.",
            file=sys.stderr,
        )
    document = result.as_dict()
    if args.json:
        print(json.dumps(document, allow_nan=False))
        return 0
    if result.params.bit.law == "rgd":
        return _print_rgd(result)
    p = result.params
    print(
        f"Steady drilling at {p.rock.wob_kn:g} kN, {p.top_drive.target_rpm:g} RPM, "
        f"ε = {p.rock.eps_rad_s:g} rad/s; controller {p.top_drive.controller} "
        f"(k_p = {result.kp:.6g} N·m·s/rad, k_i = {result.ki:.6g} N·m/rad)"
    )
    print(
        f"  bit torque slope c = {result.steady.bit_slope:.6g} N·m·s/rad "
        f"(critical: controller mode {_number(result.critical_slope)}, "
        f"any mode {_number(result.critical_slope_any)})"
    )
    verdict = "stable" if result.stable else "UNSTABLE"
    print(
        f"  {verdict}: leading eigenvalue {result.growth_rate_1_s:+.6g} "
        f"± {result.frequency_rad_s:.6g}i 1/s ({result.mode})"
    )
    print(
        f"  critical WOB at {p.top_drive.target_rpm:g} RPM: controller mode "
        f"{_kn(result.critical_wob_kn)}, any mode {_kn(result.critical_wob_any_kn)}"
    )
    shown = len(result.spectrum.eigenvalues)
    total = 2 * (p.string.n_elements + 1) - (result.ki == 0.0)
    print("\n  growth [1/s]   frequency [rad/s]  mode")
    if shown < total:
        print(f"  (the {shown} eigenvalues of lowest frequency, of {total})")
    for lam, mode in zip(result.spectrum.eigenvalues, result.spectrum.modes, strict=True):
        if lam.imag < 0:
            continue  # one line per conjugate pair
        print(f"  {lam.real:+12.6g}   {abs(lam.imag):17.6g}  {mode}")
    return 0


def _print_rgd(result: Any) -> int:
    """The text report of the delayed analysis (``bit.law = rgd``)."""
    p, st = result.params, result.steady
    print(
        f"Steady RGD drilling at {p.top_drive.target_rpm:g} RPM: ROP {st.rop_m_s * 3600:.4g} m/h, "
        f"depth of cut {st.depth_of_cut_m * 1e3:.4g} mm/rev, WOB {st.wob_n / 1e3:.4g} kN, "
        f"TOB {st.tob_n_m / 1e3:.4g} kN·m"
    )
    verdict = "stable" if result.stable else "UNSTABLE"
    print(
        f"  {verdict}: rightmost root {result.growth_rate_1_s:+.6g} "
        f"± {result.frequency_rad_s:.6g}i 1/s ({result.mode}); torsional analysis (bit's "
        f"axial motion frozen) {result.torsional_growth_rate_1_s:+.6g} 1/s"
    )
    print(
        f"  critical WOB at {p.top_drive.target_rpm:g} RPM: torsional "
        f"{_kn(result.critical_wob_kn)}, any mode {_kn(result.critical_wob_any_kn)}"
    )
    print("\n  growth [1/s]   frequency [rad/s]  mode")
    for root, mode in zip(result.roots, result.modes, strict=True):
        print(f"  {root.real:+12.6g}   {abs(root.imag):17.6g}  {mode}")
    return 0


def _number(value: float) -> str:
    return "none" if not math.isfinite(value) else f"{value:.6g}"


def _kn(value: float | None) -> str:
    return "none (no crossing at WOB ≥ 0)" if value is None else f"{value:.2f} kN"
