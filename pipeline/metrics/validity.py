"""Whether a run's numbers can be believed: validity flags and the regime.

A finished run can still be outside what its numbers claim:

- *bit bounce*: the WOB reaches zero. The locked-bit model (the default
  ``bit.contact``) keeps the bit on the rock with any force, pulling included,
  so such a run has left the model's domain; its ROP and torques are not a
  drilling answer. Under ``unilateral`` contact the bit really leaves the rock:
  the flag says it did, and the run stays valid;
- *stalled*: the bit averages less than ``metrics.stall_ratio`` of the target
  speed. Severity is measured against the run's own mean, so a nearly stopped
  bit with a small swing reads as mild; the run is flagged instead;
- *unsettled*: the window does not show the long-run behaviour
  (:mod:`pipeline.metrics.cycles` documents the test).

``valid`` is: no bit bounce while the bit is locked, and settled. A run that is
``ok`` but not ``valid`` is a row with its flags, not a failure.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.metrics import contact as _c
from pipeline.metrics import definitions as _d
from pipeline.metrics.cycles import MIN_TAPERED_PERIODS
from pipeline.metrics.cycles import settle_drift as _settle_drift
from pipeline.metrics.names import LOCKING_UNLOCKED
from pipeline.metrics.window import Window, per_window


@per_window
def bit_bounce(w: Window) -> bool:
    """True if the weight on bit is ≤ 0 at any sample of the window, or (unilateral
    contact) the bit was off bottom at any time of it. A string turning off bottom
    (``bit.on_bottom: false``) carries no weight on its bit by design: never bit bounce."""
    if not w.params.bit.on_bottom:
        return False
    lowest_kn = _d.wob_range(w)[0]
    if math.isnan(lowest_kn):  # some sample is NaN: whether another is <= 0
        pulled = bool(np.any(w.wob_kn <= 0.0))
    else:
        pulled = lowest_kn <= 0.0
    return pulled or (not _bit_locked(w) and _c.left_the_rock(w))


def wob_negative_fraction(w: Window) -> float:
    """Share of the window's duration with a negative weight on bit (bit pulled) [-]."""
    return _d.time_fraction_below(w, w.wob_kn, 0.0, _d.wob_range(w))


def backward_rotation_fraction(w: Window) -> float:
    """Share of the window's duration with the bit turning backwards faster than
    ``metrics.stick_threshold_rpm`` (bit speed below minus that threshold) [-]."""
    level = -w.params.metrics.stick_threshold_rpm
    return _d.time_fraction_below(w, w.bit_rpm, level, _d.bit_rpm_range(w))


@per_window
def bit_speed_ratio(w: Window) -> float:
    """Long-run mean bit speed over the target, ``bit_rpm_mean / top_drive.target_rpm`` [-]."""
    return _d.bit_rpm_mean(w) / w.params.top_drive.target_rpm


@per_window
def stalled(w: Window) -> bool:
    """True if ``bit_speed_ratio < metrics.stall_ratio`` (or the ratio is undefined)."""
    return not bit_speed_ratio(w) >= w.params.metrics.stall_ratio


def analysis_start_s(w: Window) -> float:
    """Time of the window's first sample [s]: where the metrics start (NaN if empty)."""
    return float(w.t_s[0]) if w.n_samples else math.nan


@per_window
def cycles_in_window(w: Window) -> float:
    """Window length over the oscillation period [-]; NaN for smooth runs."""
    return w.duration_s / _d.oscillation_period_s(w)


@per_window
def settle_drift(w: Window) -> float:
    """Drift of the bit speed between the window's halves, the settled test's measure [-].

    See :mod:`pipeline.metrics.cycles` for the definition; NaN when the window
    holds fewer than two whole cycles.
    """
    return _settle_drift(
        w.t_s,
        w.bit_rpm,
        _d.oscillation_period_s(w),
        w.params.top_drive.target_rpm,
        w.bit_rpm_integrals,
    )


@per_window
def settled(w: Window) -> bool:
    """True if the window shows the run's long-run behaviour (see :mod:`pipeline.metrics.cycles`).

    A run that is not smooth needs ``cycles_in_window >= metrics.min_cycles`` (so
    an oscillation too slow to show a period in the window fails); an excited run
    not locked onto the excitation needs :data:`~pipeline.metrics.cycles.MIN_TAPERED_PERIODS`
    excitation periods in the window, which its tapered means need; every run needs
    ``settle_drift <= metrics.settle_tolerance``.
    """
    m = w.params.metrics
    if not _d.is_smooth(w) and not cycles_in_window(w) >= m.min_cycles:
        return False
    unlocked = _d.excitation_locking(w) == LOCKING_UNLOCKED
    if unlocked and not w.duration_s >= MIN_TAPERED_PERIODS * _d.excitation_period_s(w):
        return False
    return bool(settle_drift(w) <= m.settle_tolerance)


def _bit_locked(w: Window) -> bool:
    return w.params.bit.contact == "locked" and not w.params.bit.rgd


def valid(w: Window) -> bool:
    """True if the model's assumptions hold (no bit bounce while the bit is locked) and
    the window is settled."""
    return not (bit_bounce(w) and _bit_locked(w)) and settled(w)


def regime(w: Window) -> str | None:
    """The run's drilling regime (:data:`~pipeline.metrics.names.REGIMES`): the first that applies.

    ``"bit-bounce"`` if the WOB reaches 0 (:func:`bit_bounce`) with a locked bit, or a
    unilateral bit is off bottom for more than
    :data:`~pipeline.metrics.contact.BOUNCE_REGIME_SHARE` of the window;
    ``"stalled"`` if the bit turns slower than ``metrics.stall_ratio`` of the target
    (:func:`stalled`); ``"stick-slip"`` if the bit ever
    sticks (``stick_time_fraction > 0``); ``"oscillating"`` if
    ``stick_slip_severity >= metrics.severity_threshold``; else ``"smooth"``.
    ``None`` when none can be computed (empty window).
    """
    if w.n_samples == 0:
        return None
    if _bit_locked(w) and bit_bounce(w):
        return "bit-bounce"
    if not _bit_locked(w) and _c.off_bottom_fraction(w) > _c.BOUNCE_REGIME_SHARE:
        return "bit-bounce"
    if stalled(w):
        return "stalled"
    stuck = _d.stick_time_fraction(w)
    if math.isnan(stuck):
        return None
    if stuck > 0:
        return "stick-slip"
    severity = _d.stick_slip_severity(w)
    if math.isnan(severity):
        return None
    return "oscillating" if severity >= w.params.metrics.severity_threshold else "smooth"
