"""Where the start-up transient ends: the start of an ``auto`` analysis window.

The run's last stretch is taken as its long-run behaviour, and the window
reaches back from the run's end one block at a time for as long as each block
looks like that behaviour. A block is one period of the visible bit-speed
oscillation of the run's second half (a twentieth of the searched span for a
smooth run), so its mean and standard deviation do not depend on where it
starts. A block agrees with the last one when its mean bit speed is within
``metrics.settle_tolerance`` of the target speed of the last block's, and its
standard deviation within that share of the larger of the two (of the target
speed, for a smooth run). The window starts at the earliest block of the
unbroken agreeing run of blocks that ends at the end of the run.

The search never reaches before ``metrics.window_start_s``. A run whose
transient lasts to its end gets a window of one block, which then fails the
settled test (too few cycles): the auto window never hides an unsettled run.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.metrics.integrals import RunningIntegrals
from pipeline.metrics.oscillation import visible_period_s

#: Blocks of a smooth run: the searched span is cut into this many.
SMOOTH_BLOCKS = 20


def transient_end_s(
    t_s: np.ndarray, bit_rpm: np.ndarray, target_rpm: float, tolerance: float
) -> float:
    """Start of the longest tail of the run that agrees with its last block [s].

    Parameters
    ----------
    t_s, bit_rpm : (n,) arrays
        Uniformly sampled times [s] and bit speed [RPM] from the earliest admissible start.
    target_rpm : float
        Target speed [RPM], the scale of mean speeds.
    tolerance : float
        ``metrics.settle_tolerance`` [-].

    Returns
    -------
    float
        A sample time of ``t_s`` (its first one if the whole span agrees).
    """
    if t_s.size < 4:
        return float(t_s[0]) if t_s.size else math.nan
    end_s = float(t_s[-1])
    span_s = end_s - float(t_s[0])
    dt_s = span_s / (t_s.size - 1)
    second_half = t_s >= float(t_s[0]) + 0.5 * span_s
    period_s = visible_period_s(bit_rpm[second_half], dt_s)
    smooth = not math.isfinite(period_s)
    block_s = span_s / SMOOTH_BLOCKS if smooth else period_s
    n_blocks = int(math.floor(span_s / block_s + 1e-9))
    if n_blocks < 2:
        return float(t_s[0])
    integrals = RunningIntegrals(t_s, bit_rpm)
    ref_mean, ref_std = integrals.moments(end_s - block_s, end_s)
    agreeing = 1
    for k in range(1, n_blocks):
        mean, std = integrals.moments(end_s - (k + 1) * block_s, end_s - k * block_s)
        swing_scale = target_rpm if smooth else max(std, ref_std)
        if abs(mean - ref_mean) > tolerance * target_rpm:
            break
        if abs(std - ref_std) > tolerance * swing_scale:
            break
        agreeing = k + 1
    start_s = end_s - agreeing * block_s
    # The first sample at or after the start, so that the window holds whole blocks.
    first = int(np.searchsorted(t_s, start_s - 1e-9 * block_s, side="left"))
    return float(t_s[min(first, t_s.size - 1)])
