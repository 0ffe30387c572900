"""Drill-string vibration simulator and parametric-study pipeline.

The public entry points live in :mod:`pipeline.api` and are re-exported here:
``simulate_point(overrides)`` runs one simulation from dotted parameter names and
returns its status, metrics and time histories; ``stability_point(overrides)``
linearizes the same point at its steady state (eigenvalues, critical WOB);
``load_study``, ``run_study``, ``build_report``, ``query_study`` and
``study_states`` do what the sub-commands of ``pipeline`` do.
"""

from __future__ import annotations

import os
from typing import Any

# Before numpy loads: the model's matrices are small (a few hundred rows; the compiled
# kernels use no BLAS), so BLAS threads only contend for the cores, with each other and
# with a study's or report's workers (OpenBLAS also spins a thread per core at start-up,
# 0.1 s of CPU a process). One 202 × 202 eigenproblem took 0.30 s with OpenBLAS's
# threads on a busy two-core machine, 0.03 s on one. An environment that sets them keeps
# its choice.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

__all__ = [
    "build_report",
    "compare_modes",
    "load_study",
    "query_study",
    "run_study",
    "save_history",
    "simulate_point",
    "stability_point",
    "study_states",
    "write_paper",
]


def __getattr__(name: str) -> Any:
    # Lazy, so that importing a light sub-package (storage, study) does not load the others.
    if name in __all__:
        from pipeline import api

        return getattr(api, name)
    raise AttributeError(f"module 'pipeline' has no attribute {name!r}")
