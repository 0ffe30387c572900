"""The linear stability boundary over a study's maps, for the report to draw (docs/model.md §11).

For every map of a study whose two axes enter the linear analysis cheaply (WOB,
target speed, ε, the bit-rock coefficients, or the PI gains), and for every
combination of the study's other varied axes, the controller mode's growth rate
is computed on a fine grid spanning the map (its zero contour is the linear
boundary), and at every finished run's own parameters. Runs with axial
excitation have no steady state and are left out. The result is plain data
(lists and dicts), since the report room computes no physics.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import PipelineError
from pipeline.model.parameters import PARAMETERS, build_params
from pipeline.model.spectrum import CONTROLLER_MODE, spectra, spectrum
from pipeline.model.stability import steady_state, torsional_system
from pipeline.model.stability_maps import GAIN_AXES, SLOPE_AXES, growth_map
from pipeline.storage import read_summary_rows
from pipeline.study import load_study
from pipeline.study.types import StudySpec

#: Kinds of study (:data:`pipeline.study.kinds.KINDS`) whose maps of simulated cells get
#: the linear boundary: the others draw no such map (or are linear already).
OVERLAID_KINDS = ("grid", "sweep")
#: Fine-grid points per axis: slope axes cost one interpolation each, gains one eigenproblem.
FINE_POINTS = {"slope": 300, "gains": 80, "rgd": 16}
#: Axes of an RGD map whose delayed analysis is drawn (one root search per fine point).
RGD_AXES = ("rock.wob_kn", "top_drive.target_rpm", "top_drive.feed_rate_m_h")


def _fine(values: Any, n: int) -> tuple[np.ndarray, str]:
    """``n`` points over the range of a study axis: geometric when the axis spans more than
    a decade of positive values (a log-spaced axis), else even; and the scale's name."""
    low, high = float(values.min()), float(values.max())
    if low > 0.0 and high / low >= 20.0:
        return np.geomspace(low, high, n), "log"
    return np.linspace(low, high, n), "linear"


def _cheap_pair(x: str, y: str) -> str | None:
    if {x, y} <= set(SLOPE_AXES):
        return "slope"
    if {x, y} <= set(GAIN_AXES):
        return "gains"
    if {x, y} <= set(RGD_AXES):
        return "rgd"
    return None


def _pairs(spec: StudySpec) -> list[tuple[str, str]]:
    if spec.maps:
        return [(m.x, m.y) for m in spec.maps]
    numeric = [a for a, v in spec.axes.items() if not isinstance(v[0], str) and len(v) >= 3]
    return list(itertools.combinations(numeric, 2))


def _recorded(value: object) -> bool:
    return value is not None and not (isinstance(value, float) and math.isnan(value))


def _overrides(row: dict[str, Any]) -> dict[str, object]:
    """The parameters a summary row records, as overrides."""
    return {name: row[name] for name in PARAMETERS if name in row and _recorded(row[name])}


def _excited(overrides: dict[str, object]) -> bool:
    return float(overrides.get("excitation.amplitude_kn", 0.0) or 0.0) != 0.0  # type: ignore[arg-type]


def cell_growth_rates(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Controller-mode growth rate [1/s] at each finished run's parameters (no excitation).

    ``rows``: the summary's (:func:`~pipeline.storage.read_summary_rows`). Runs that
    differ only along slope axes share one torsional system (a map's cells all do),
    assembled once.
    """
    order: list[str] = []
    systems: dict[Any, tuple[Any, list[str], list[float]]] = {}  # key → system, runs, slopes
    delayed: dict[str, float] = {}
    for row in rows:
        if row.get("status") != "ok":
            continue
        overrides = _overrides(row)
        if _excited(overrides):
            continue
        params = build_params(overrides)
        if params.bit.law == "rgd":  # the delayed analysis, run by run
            from pipeline.model.stability_rgd import torsional_growth_rate

            delayed[str(row["run_id"])] = torsional_growth_rate(params)
            order.append(str(row["run_id"]))
            continue
        key = _critical_key(params)
        if key not in systems:
            systems[key] = (torsional_system(params), [], [])
        system, ids, slopes = systems[key]
        ids.append(str(row["run_id"]))
        slopes.append(steady_state(params, system).bit_slope)
        order.append(ids[-1])
    rates: dict[str, float] = dict(delayed)
    for system, ids, slopes in systems.values():  # each system's eigenproblems in one call
        for run_id, found in zip(ids, spectra(system, np.array(slopes)), strict=True):
            rates[run_id] = found.growth_rate(CONTROLLER_MODE)
    return {run_id: rates[run_id] for run_id in order}


def linear_overlay(directory: Path | str) -> dict[str, Any] | None:
    """Boundaries and per-run growth rates of the study stored in ``directory``; None if none.

    ``{"boundaries": [{"x", "y", "fixed", "x_values", "y_values", "growth"}], "cells":
    {run_id: growth}, "left_out": [text]}``; ``growth`` rows follow ``y_values``.
    """
    directory = Path(directory)
    try:
        spec = load_study(directory / "study.yaml")
        rows = read_summary_rows(directory)  # no pandas: this runs beside the report's imports
    except PipelineError:
        return None
    if spec.kind not in OVERLAID_KINDS:
        return None
    pairs = [(x, y) for x, y in _pairs(spec) if _cheap_pair(x, y)]
    if not pairs or not rows:
        return None
    ok = [row for row in rows if row.get("status") == "ok"]
    columns = set(rows[0])
    boundaries: list[dict[str, Any]] = []
    left_out: list[str] = []
    for x, y in pairs:
        others = [a for a in spec.axes if a not in (x, y) and a in columns]
        # The distinct combinations of the other axes, in order of first appearance.
        combos = list(dict.fromkeys(tuple(row[a] for a in others) for row in ok)) or [()]
        kind = _cheap_pair(x, y)
        n = FINE_POINTS[str(kind)]
        xs, x_scale = _fine(_column(ok, x), n)
        ys, y_scale = _fine(_column(ok, y), n)
        for combo in combos:
            fixed = dict(zip(others, combo, strict=True))
            overrides = {**spec.base, **fixed}
            if _excited(overrides):
                left_out.append(", ".join(f"{k} = {v}" for k, v in fixed.items()))
                continue
            grid = growth_map(build_params(overrides), x, xs, y, ys)
            entry = {"x": x, "y": y, "fixed": fixed, "x_values": xs.tolist(),
                     "y_values": ys.tolist(), "growth": grid.tolist(),
                     "x_scale": x_scale, "y_scale": y_scale}  # fmt: skip
            uniform = reference_string_overrides(overrides)
            if uniform is not None and kind == "slope":
                reference = growth_map(build_params(uniform), x, xs, y, ys)
                entry["reference_growth"] = reference.tolist()
            boundaries.append(entry)
    return {"boundaries": boundaries, "cells": cell_growth_rates(rows), "left_out": left_out}


#: Parameters that describe the string in the hole rather than the reference study's
#: uniform pipe in air: sections, tool joints, mesh rule, mud, drag, path and wall.
#: The reference study lumps its BHA into the bit's mass and inertia, so those go too.
_REAL_STRING_GROUPS = ("string.", "well.")
_REAL_STRING_KEYS = ("bit.mass_kg", "bit.inertia_kg_m2", "bit.on_bottom")


def reference_string_overrides(overrides: dict[str, object]) -> dict[str, object] | None:
    """``overrides`` on the reference study's uniform string in air (every string, well and
    bit-body parameter at its default), or None when they describe that string already.

    The boundary of the same map on it shows how the real string (its sections, the mud,
    the well's friction) moves the stick-slip boundary. None off bottom too: no bit there."""
    if overrides.get("bit.on_bottom", True) in (False, "false", "False"):
        return None  # off bottom no bit law acts: there is no boundary to set against
    real = {k: v for k, v in overrides.items()
            if k.startswith(_REAL_STRING_GROUPS) or k in _REAL_STRING_KEYS}  # fmt: skip
    if not any(
        k in real
        for k in (
            "string.sections",
            "well.friction_static",
            "well.hold_inclination_deg",
            "well.mud_density_kg_m3",
        )
    ):
        return None
    return {k: v for k, v in overrides.items() if k not in real}


def _column(rows: list[dict[str, Any]], name: str) -> np.ndarray:
    """The recorded values of column ``name`` over ``rows``, as floats."""
    return np.array([float(row[name]) for row in rows if _recorded(row.get(name))])


#: Columns of a ``analysis: stability`` study's rows, after the run columns and parameters.
STABILITY_COLUMNS = (
    "growth_rate_1_s", "frequency_rad_s", "mode", "stable", "controller_growth_rate_1_s",
    "bit_slope_n_m_s", "critical_wob_kn", "critical_wob_any_kn",
)  # fmt: skip
#: Rows committed per part by :func:`execute_stability`.
STABILITY_CHUNK = 2000


def _critical_key(params: Any) -> Any:
    """The parameters with every slope axis at its default: what c* depends on."""
    return params.with_overrides({name: PARAMETERS[name].default for name in SLOPE_AXES})


def stability_record(run: Any, cache: dict[Any, Any]) -> Any:
    """The linear analysis of one run as a stored record.

    ``cache`` keeps the torsional system and its critical slopes per set of the
    parameters they depend on (everything but the slope axes).
    """
    from pipeline.execution.records import RunRecord

    started = time.perf_counter()
    params = run.params
    metrics: dict[str, float | str | None]
    try:
        if params.bit.law == "rgd":
            metrics = _rgd_metrics(params)
        else:
            metrics = _tucker_wang_metrics(params, cache)
        status, error = "ok", ""
    except Exception as exc:  # a failed point is a row, not a crash
        metrics = {name: None for name in STABILITY_COLUMNS}
        status, error = "failed", f"{type(exc).__name__}: {exc}"
    return RunRecord(
        run_id=run.run_id, status=status, error=error,
        elapsed_s=time.perf_counter() - started, n_steps=0, n_rhs=0,
        overrides=dict(run.overrides), metrics=metrics,
    )  # fmt: skip


def _shared_system(params: Any, cache: dict[Any, Any]) -> tuple[Any, float, float]:
    """``(system, c*, c* of any mode)`` of the points sharing ``params``' torsional system
    (everything but the slope axes), assembled and searched once per ``cache``."""
    from pipeline.model.spectrum import critical_slope

    key = _critical_key(params)
    if key not in cache:
        shared = torsional_system(params)
        cache[key] = (shared, critical_slope(shared), critical_slope(shared, None))
    return cache[key]


def _point_metrics(
    params: Any, steady: Any, slopes: Sequence[float], lam: complex, mode: str, control: float
) -> dict[str, float | str | None]:
    """The stability columns of one point from its leading eigenvalue ``lam`` (of mode
    ``mode``), its controller mode's growth ``control`` and its system's critical slopes."""
    from pipeline.model.stability import critical_wob_n

    wobs = [float(critical_wob_n(params, c, steady.speed_rad_s)) / 1e3
            if math.isfinite(c) else math.nan for c in slopes]  # fmt: skip
    return {
        "growth_rate_1_s": lam.real,
        "frequency_rad_s": abs(lam.imag),
        "mode": mode,
        "stable": bool(lam.real < 0.0),
        "controller_growth_rate_1_s": control,
        "bit_slope_n_m_s": steady.bit_slope,
        "critical_wob_kn": wobs[0],
        "critical_wob_any_kn": wobs[1],
    }


def _tucker_wang_metrics(params: Any, cache: dict[Any, Any]) -> dict[str, float | str | None]:
    """The stability columns of one point under the Tucker–Wang law (§11)."""
    system, *slopes = _shared_system(params, cache)
    steady = steady_state(params, system)
    found = spectrum(system, steady.bit_slope)
    return _point_metrics(params, steady, slopes, complex(found.eigenvalues[0]), found.modes[0],
                          found.growth_rate(CONTROLLER_MODE))  # fmt: skip


def _rgd_metrics(params: Any) -> dict[str, float | str | None]:
    """The stability columns of one point under ``bit.law = rgd``: the delayed analysis."""
    from pipeline.model.stability_rgd import analyze_rgd

    result = analyze_rgd(params)
    return {
        "growth_rate_1_s": result.growth_rate_1_s,
        "frequency_rad_s": result.frequency_rad_s,
        "mode": result.mode,
        "stable": result.stable,
        "controller_growth_rate_1_s": result.torsional_growth_rate_1_s,
        "bit_slope_n_m_s": None,
        "critical_wob_kn": result.critical_wob_kn,
        "critical_wob_any_kn": result.critical_wob_any_kn,
    }


def execute_stability(todo: list[Any], session: Any) -> None:
    """Linearize every run of an ``analysis: stability`` study in this process; commit each
    part through the session (:meth:`~pipeline.execution.session.Session.commit`).

    No simulation: the points sharing a torsional system are solved together
    (:func:`_batched_records`), plus a critical-slope search per distinct set of gains
    and mesh, so a 300 × 300 map takes seconds.
    """
    cache: dict[Any, Any] = {}
    # Every point sharing a torsional system in one batch (its fixed cost, a few hundred
    # eigenproblems, paid once), then committed part by part.
    batched = _batched_records(todo, cache)
    for start in range(0, len(todo), STABILITY_CHUNK):
        chunk = todo[start : start + STABILITY_CHUNK]
        session.commit([batched.get(run.run_id) or stability_record(run, cache) for run in chunk])


def _batched_records(runs: list[Any], cache: dict[Any, Any]) -> dict[str, Any]:
    """The records of the Tucker–Wang points of ``runs``, those sharing a torsional system
    (all but their slope axes) solved together by :func:`~pipeline.model.roots.leading_roots`:
    a few hundred eigenproblems per system instead of one per point, the same numbers to
    round-off. Points it cannot take (RGD, a failure) are left to :func:`stability_record`."""
    from pipeline.execution.records import RunRecord
    from pipeline.model.roots import leading_roots

    groups: dict[Any, list[tuple[Any, Any]]] = {}
    for run in runs:
        if run.params.bit.law == "rgd":
            continue
        try:
            key = _critical_key(run.params)
            steady = steady_state(run.params, _shared_system(run.params, cache)[0])
        except Exception:  # noqa: BLE001  # the point's own record says what failed
            continue
        groups.setdefault(key, []).append((run, steady))
    records: dict[str, Any] = {}
    for key, members in groups.items():
        system, *slopes = cache[key]
        started = time.perf_counter()
        roots = leading_roots(system, np.array([steady.bit_slope for _, steady in members]))
        each_s = (time.perf_counter() - started) / len(members)
        for k, (run, steady) in enumerate(members):
            lam, control = complex(roots.leading[k]), float(roots.controller[k].real)
            metrics = _point_metrics(
                run.params, steady, slopes, lam, roots.leading_mode[k], control
            )
            records[run.run_id] = RunRecord(
                run_id=run.run_id, status="ok", error="", elapsed_s=each_s, n_steps=0, n_rhs=0,
                overrides=dict(run.overrides), metrics=metrics,
            )  # fmt: skip
    return records
