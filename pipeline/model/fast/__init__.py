"""Compiled integration path (numba): the kernels of the compiled ``methods.INTEGRATORS``."""

from pipeline.model.fast.driver import choose_method, simulate_fast, stiffness_ratio

__all__ = ["choose_method", "simulate_fast", "stiffness_ratio"]
