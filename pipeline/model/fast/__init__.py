"""Compiled integration path (numba): Dormand–Prince 5(4) and Rosenbrock ROS34PW2."""

from pipeline.model.fast.driver import choose_method, simulate_fast, stiffness_ratio

__all__ = ["choose_method", "simulate_fast", "stiffness_ratio"]
