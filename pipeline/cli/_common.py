"""Helpers shared by the sub-commands: ``--config FILE`` and ``--set NAME=VALUE`` parsing."""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.errors import ParameterError


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """``--config FILE`` and ``--set NAME=VALUE`` (read together by :func:`overrides_of`)."""
    parser.add_argument(
        "--config", type=Path, metavar="FILE",
        help="a YAML mapping of dotted names to values (as a study's base:, string files of "
        "strings/ among them); --set overrides it",
    )  # fmt: skip
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter by its dotted name (repeatable), e.g. rock.wob_kn=100 or "
        "rock.wob_kn='30 klbf'",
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


def overrides_of(args: argparse.Namespace) -> dict[str, object]:
    """The ``--config`` file's values, then the ``--set`` ones over them."""
    overrides: dict[str, object] = {}
    if getattr(args, "config", None) is not None:
        from pipeline.study.strings import load_config

        overrides.update(load_config(args.config))
    overrides.update(parse_overrides(args.overrides))
    return overrides
