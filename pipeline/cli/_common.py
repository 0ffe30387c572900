"""Helpers shared by the sub-commands: ``--set NAME=VALUE`` parsing."""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.errors import ParameterError


def add_set_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter by its dotted name (repeatable), e.g. rock.wob_kn=100",
    )


def parse_overrides(items: list[str]) -> dict[str, str]:
    overrides: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ParameterError(f"--set expects NAME=VALUE, got {item!r}")
        key = name.strip()
        if key in overrides:
            raise ParameterError(
                f"--set {key} is given twice ({overrides[key]!r} and {value.strip()!r}); "
                "give each parameter once"
            )
        overrides[key] = value.strip()
    return overrides


def add_results_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--results", type=Path, default=Path("results"), metavar="DIR",
        help="folder holding the studies' results (default: results)",
    )  # fmt: skip
