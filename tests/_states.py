"""Random model states shared by the tests that probe the right-hand side and Jacobian."""

from __future__ import annotations

import numpy as np

from pipeline.model.dynamics import DrillStringODE


def random_state(ode: DrillStringODE, seed: int, *, spin_rad_s: float) -> np.ndarray:
    """A free state for energy balances: v ~ 1 cm, v̇ ~ 1 cm/s, φ ~ 1 rad, φ̇ ~ ``spin_rad_s``
    ± 1 rad/s (normal), zero penetration."""
    rng = np.random.default_rng(seed)
    lay = ode.layout
    y = np.zeros(lay.size)
    y[lay.axial] = rng.normal(0.0, 1e-2, lay.n_axial)
    y[lay.axial_rate] = rng.normal(0.0, 1e-2, lay.n_axial)
    y[lay.twist] = rng.normal(0.0, 1.0, lay.n_torsion)
    y[lay.twist_rate] = spin_rad_s + rng.normal(0.0, 1.0, lay.n_torsion)
    return y


def drilling_state(ode: DrillStringODE, seed: int, bit_rad_s: float | None = None) -> np.ndarray:
    """A drilling state: v ~ 1 mm, v̇ ~ 1 cm/s, φ ~ 1 rad, φ̇ = 5…15 rad/s (bit turning
    forwards, WOB near the target, so ROP > 0 and no clipping kink nearby), or the bit
    at ``bit_rad_s``."""
    rng = np.random.default_rng(seed)
    lay = ode.layout
    y = np.zeros(lay.size)
    y[lay.axial] = rng.normal(0.0, 1e-3, lay.n_axial)
    y[lay.axial_rate] = rng.normal(0.0, 1e-2, lay.n_axial)
    y[lay.twist] = rng.normal(0.0, 1.0, lay.n_torsion)
    y[lay.twist_rate] = rng.uniform(5.0, 15.0, lay.n_torsion)
    y[lay.penetration] = rng.uniform(0.0, 1.0)
    if bit_rad_s is not None:
        y[lay.twist_rate.stop - 1] = bit_rad_s
    return y
