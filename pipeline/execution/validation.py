"""The runs of the validation page: the reference study's cases as it reports them, and
the runs that show why a number differs (window, sign of the excitation, ROP law, run length).

Every run is the reference operating point (7 elements) with a few overrides, run in
this process; each is reduced to the quantities the reference study publishes. The
words and the page are the report room's (:mod:`pipeline.report.documents.validation`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from pipeline.execution.point import PointResult, simulate_params
from pipeline.model.bit_rock import rate_of_penetration
from pipeline.model.parameters import SECONDS_PER_HOUR, build_params

#: The excitation of cases 2 and 3 as the reference study gives it.
PUBLISHED_OMEGA_RAD_S = 0.287
#: Bit speeds are compared after the start-up, as the reference study describes them [s].
SPEED_WINDOW_START_S = 20.0
#: Long runs: 400 s, the metrics window starting no earlier than 100 s.
LONG_DURATION_S = 400.0
LONG_WINDOW_START_S = 100.0

_BASE = {"string.n_elements": 7, "simulation.duration_s": 100.0, "metrics.window_start_s": 0.0}
_EXCITED = {"excitation.amplitude_kn": 25.0, "excitation.frequency_rad_s": PUBLISHED_OMEGA_RAD_S}
#: name → overrides of every run the page uses.
RUNS: dict[str, dict[str, object]] = {
    "case 1": {},
    "case 2": dict(_EXCITED),
    "case 3": {**_EXCITED, "top_drive.kd": 1.0e4},
    "case 2, excitation sign reversed": {**_EXCITED, "excitation.amplitude_kn": -25.0},
    "case 1, regularized ROP law": {"rock.rop_law": "regularized"},
    "case 2, regularized ROP law": {**_EXCITED, "rock.rop_law": "regularized"},
    "case 1, 400 s": {
        "simulation.duration_s": LONG_DURATION_S,
        "metrics.window_start_s": LONG_WINDOW_START_S,
    },
    "case 2, 400 s": {
        **_EXCITED,
        "simulation.duration_s": LONG_DURATION_S,
        "metrics.window_start_s": LONG_WINDOW_START_S,
    },
    "case 2, sign reversed, 400 s": {
        **_EXCITED,
        "excitation.amplitude_kn": -25.0,
        "simulation.duration_s": LONG_DURATION_S,
        "metrics.window_start_s": LONG_WINDOW_START_S,
    },
}


@dataclass(frozen=True)
class ValidationRun:
    """One run reduced to the reference study's quantities (NaN where undefined)."""

    name: str
    overrides: dict[str, object]
    ok: bool
    message: str
    target_rpm: float
    rop_full_m_h: float  #: penetration over the whole run / its duration (as published)
    penetration_full_m: float  #: depth drilled from t = 0 to the end
    analysis_start_s: float  #: where the metrics' window starts
    rop_window_m_h: float  #: mean over the metrics window
    rop_cycles_m_h: float  #: mean over the window's last whole cycles (the long-run mean)
    period_s: float
    bit_rpm_max: float  #: after :data:`SPEED_WINDOW_START_S` (or the window start, if later)
    bit_rpm_min: float
    tob_max_knm: float
    first_peak_s: float  #: first local maximum of the bit speed above the target
    regime: str | None


@dataclass(frozen=True)
class ValidationResults:
    """Every run of :data:`RUNS`, and the target ROP of the reference point."""

    runs: dict[str, ValidationRun]
    target_rop_m_h: float


def _number(metrics: Mapping[str, object], name: str) -> float:
    value = metrics.get(name)
    return float(value) if isinstance(value, int | float) else math.nan


def first_peak_s(t_s: np.ndarray, bit_rpm: np.ndarray, target_rpm: float) -> float:
    """Time of the first local maximum of ``bit_rpm`` above ``target_rpm`` [s] (NaN if none)."""
    t, w = np.asarray(t_s, dtype=float), np.asarray(bit_rpm, dtype=float)
    if len(w) < 3:
        return math.nan
    inner = (w[1:-1] >= w[:-2]) & (w[1:-1] > w[2:]) & (w[1:-1] > target_rpm)
    found = np.flatnonzero(inner)
    return float(t[found[0] + 1]) if len(found) else math.nan


def _reduce(name: str, overrides: dict[str, object], point: PointResult) -> ValidationRun:
    params = point.simulation.params
    series = point.simulation.timeseries
    t = np.asarray(series.get("t_s", np.empty(0)), dtype=float)
    bit = np.asarray(series.get("bit_rpm", np.empty(0)), dtype=float)
    tob = np.asarray(series.get("tob_knm", np.empty(0)), dtype=float)
    after = t >= max(SPEED_WINDOW_START_S, params.metrics.window_start_s)
    depth = np.asarray(series.get("penetration_m", np.empty(0)), dtype=float)
    drilled = float(depth[-1] - depth[0]) if len(depth) else math.nan
    duration = float(t[-1] - t[0]) if len(t) > 1 else math.nan
    m = point.metrics
    regime = m.get("regime")
    return ValidationRun(
        name=name,
        overrides=overrides,
        ok=point.ok,
        message=point.message,
        target_rpm=params.top_drive.target_rpm,
        rop_full_m_h=SECONDS_PER_HOUR * drilled / duration,
        penetration_full_m=drilled,
        analysis_start_s=_number(m, "analysis_start_s"),
        rop_window_m_h=_number(m, "rop_window_mean_m_h"),
        rop_cycles_m_h=_number(m, "rop_mean_m_h"),
        period_s=_number(m, "oscillation_period_s"),
        bit_rpm_max=float(bit[after].max()) if after.any() else math.nan,
        bit_rpm_min=float(bit[after].min()) if after.any() else math.nan,
        tob_max_knm=float(tob[after].max()) if after.any() else math.nan,
        first_peak_s=first_peak_s(t, bit, params.top_drive.target_rpm),
        regime=regime if isinstance(regime, str) else None,
    )


def run_validation(runs: Mapping[str, dict[str, object]] = RUNS) -> ValidationResults:
    """Run every entry of ``runs`` (name → overrides of the 7-element, 100-s reference run)."""
    reduced = {}
    for name, overrides in runs.items():
        params = build_params({**_BASE, **overrides})
        reduced[name] = _reduce(name, dict(overrides), simulate_params(params))
    base = build_params(_BASE)
    target = rate_of_penetration(base.top_drive.target_rad_s, base.rock.wob_n, base.rock)
    return ValidationResults(reduced, float(target) * SECONDS_PER_HOUR)
