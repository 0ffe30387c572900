"""``pipeline simulate [--config FILE] [--set NAME=VALUE]... [--out F] [--plot F] [--json]``."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pipeline.cli._common import add_set_option, overrides_of
from pipeline.errors import PipelineError


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="run one simulation and print its metrics",
        description=(
            "Simulate the reference operating point with --set overrides and print the metrics "
            "(over the window from metrics.window_start_s). Exit status 0 on success, 1 when the "
            "simulation failed, 2 on a user error."
        ),
    )
    add_set_option(parser)
    parser.add_argument(
        "--out", type=Path, metavar="FILE",
        help="write the full time history (every output sample) as Parquet",
    )  # fmt: skip
    parser.add_argument(
        "--plot", type=Path, metavar="FILE",
        help="draw speeds, torques, WOB and ROP against time as PNG",
    )  # fmt: skip
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.api import simulate_point

    result = simulate_point(overrides_of(args))
    if not result.ok:
        print(f"Simulation failed: {result.message}", file=sys.stderr)
        return 1
    from pipeline.execution.settling import run_warnings

    for warning in run_warnings(result.params, result.metrics):
        print(f"Warning: {warning}", file=sys.stderr)
    if args.out is not None:
        from pipeline.api import save_history

        with _writing("--out", args.out):
            save_history(args.out, result)
    if args.plot is not None:
        from pipeline.report.figures.histories import run_figure
        from pipeline.report.figures.style import save_png

        with _writing("--plot", args.plot):
            figure = run_figure(
                result.timeseries,
                _title(result.params),
                window_start_s=_window_start(result),
                target_rpm=result.params.top_drive.target_rpm,
                period_s=_period(result.metrics),
            )
            save_png(figure, args.plot)
    if args.json:
        document = {
            **result.metrics,
            "status": result.status,
            "message": result.message,
            "wall_time_s": result.wall_time_s,
            "n_steps": result.n_steps,
            "n_rhs": result.n_rhs,
        }
        print(json.dumps({k: _json_value(v) for k, v in document.items()}, allow_nan=False))
        return 0
    _print_table(result.metrics)
    print(
        f"\n{result.n_steps} steps, {result.n_rhs} right-hand-side evaluations, "
        f"{result.wall_time_s:.2f} s"
    )
    for label, path in (("history", args.out), ("figure", args.plot)):
        if path is not None:
            print(f"{label} -> {path}")
    return 0


@contextlib.contextmanager
def _writing(option: str, path: Path) -> Iterator[None]:
    """Turn a file-system error into a one-line user error naming the option."""
    try:
        yield
    except OSError as error:
        raise PipelineError(f"{option} {path}: cannot write: {error.strerror or error}") from None


def _json_value(value: object) -> object:
    return None if isinstance(value, float) and not math.isfinite(value) else value


def _print_table(metrics: dict[str, Any]) -> None:
    from pipeline.report.words.labels import unit_of

    width = max(len(name) for name in metrics)
    print(f"{'metric':<{width}}  {'value':>14}  unit")
    for name, value in metrics.items():
        if isinstance(value, float):
            text = "nan" if math.isnan(value) else f"{value:.6g}"
        else:
            text = "-" if value is None else str(value)
        print(f"{name:<{width}}  {text:>14}  {unit_of(name)}".rstrip())


def _title(params: Any) -> str:
    """The run's operating point in one line, for the figure."""
    p = params
    return (
        f"WOB {p.rock.wob_kn:g} kN, Ω_r {p.top_drive.target_rpm:g} RPM, "
        f"A_ex {p.excitation.amplitude_kn:g} kN at {p.excitation.frequency_rad_s:g} rad/s, "
        f"k_d {p.top_drive.kd:g} N·s/m, {p.rock.rop_law} ROP law"
    )


def _window_start(result: Any) -> float:
    """Where the analysis window really starts [s]: the later of metrics.window_start_s and
    metrics.window_start_fraction of the run (the plot greys out what comes before)."""
    start = result.metrics.get("analysis_start_s")
    if isinstance(start, float) and math.isfinite(start):
        return start
    return float(result.params.metrics.window_start_s)


def _period(metrics: dict[str, Any]) -> float | None:
    """The run's oscillation period [s] for the plot's close-up, None if it has none."""
    value = metrics.get("oscillation_period_s")
    return float(value) if isinstance(value, float) and math.isfinite(value) else None
