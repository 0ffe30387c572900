"""``pipeline modes [--config FILE] [--set NAME=VALUE]... [--count K] [--json]``.

FEM vs exact frequencies.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from pipeline.cli._common import add_set_option, overrides_of
from pipeline.errors import PipelineError

WIDTHS = (6, 14, 14, 11, 17)  #: table column widths


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "modes",
        help="natural frequencies of the linear model beside the analytical ones",
        description=(
            "Print the lowest natural frequencies of the linear model (no friction, no control): "
            "axial with the top drive free and the bit locked, torsional free-free without the "
            "rigid rotation; the finite-element values beside the continuous bar's."
        ),
    )
    add_set_option(parser)
    parser.add_argument(
        "--count", type=int, default=5, metavar="K", help="modes per field (default: 5)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.count < 1:
        raise PipelineError(f"--count must be an integer >= 1, got {args.count}")
    from pipeline.api import compare_modes

    modes = compare_modes(overrides_of(args), args.count)
    params, fem, exact = modes.params, modes.fem, modes.exact
    if args.json:
        print(
            json.dumps(
                {
                    "axial_rad_s": fem.axial_rad_s.tolist(),
                    "axial_exact_rad_s": exact.axial_rad_s.tolist(),
                    "torsional_rad_s": fem.torsional_rad_s.tolist(),
                    "torsional_exact_rad_s": exact.torsional_rad_s.tolist(),
                }
            )
        )
        return 0
    s = params.string
    exact_kind = "transfer matrices of the sections" if s.sections else "closed form"
    print(f"Natural frequencies: {s.element_count} elements, {s.mass_matrix} mass; "
          f"exact: {exact_kind}")  # fmt: skip
    _print_table("axial (top drive free, bit locked)", fem.axial_rad_s, exact.axial_rad_s)
    _print_table(
        "torsional (free-free, rigid rotation excluded)", fem.torsional_rad_s, exact.torsional_rad_s
    )
    return 0


def _print_table(title: str, fem_rad_s: np.ndarray, exact_rad_s: np.ndarray) -> None:
    print()
    print(title)
    header = ("mode", "FEM [rad/s]", "exact [rad/s]", "rel. error", "exact period [s]")
    print(" ".join(f"{word:>{width}}" for word, width in zip(header, WIDTHS, strict=True)))
    for k, exact in enumerate(exact_rad_s):
        if k < fem_rad_s.size:  # a coarse mesh has fewer modes than asked
            fem = f"{fem_rad_s[k]:14.6f}"
            error = f"{fem_rad_s[k] / exact - 1.0:11.2e}"
        else:
            fem, error = f"{'-':>14}", f"{'-':>11}"
        print(f"{k + 1:>6} {fem} {exact:14.6f} {error} {2.0 * np.pi / exact:17.4f}")
