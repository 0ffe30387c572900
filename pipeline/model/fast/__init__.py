"""Compiled integration path (numba): the kernels of the compiled ``methods.INTEGRATORS``."""

from pipeline.model.fast import cache

cache.configure()  # before any kernel is defined: numba picks its cache folder then

from pipeline.model.fast.driver import choose_method, simulate_fast, stiffness_ratio  # noqa: E402
from pipeline.model.fast.rgd_driver import simulate_rgd  # noqa: E402

__all__ = ["choose_method", "simulate_fast", "simulate_rgd", "stiffness_ratio"]
