"""Drill-string vibration simulator and parametric-study pipeline.

``simulate_point(overrides)`` runs one simulation from dotted parameter names
and returns its status, metrics and time histories.
"""

from __future__ import annotations

from typing import Any

__all__ = ["PointResult", "simulate_point"]


def __getattr__(name: str) -> Any:
    # Lazy, so that importing a light sub-package (storage, study) does not load the model.
    if name in __all__:
        from pipeline.execution import point

        return getattr(point, name)
    raise AttributeError(f"module 'pipeline' has no attribute {name!r}")
