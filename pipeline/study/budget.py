"""What one run will need in memory, known before it starts, and the budget it must fit.

A run keeps every output sample of its histories (and the states they come from)
until its metrics are computed: about :data:`BYTES_PER_OUTPUT_SAMPLE` per sample,
measured on the runner's path (integration, metrics, decimation) with an allowance
for copies. ``simulation.duration_s`` and ``simulation.output_dt_s`` set the count.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from pipeline.model.parameters import ModelParams
from pipeline.study._problem import SpecProblem

#: Peak bytes per output sample of one run (model, metrics and runner copies together).
BYTES_PER_OUTPUT_SAMPLE = 500
#: Default memory budget of one run [GiB] (``--max-run-memory``).
DEFAULT_RUN_MEMORY_GIB = 2.0
GIB = 1024**3


def output_samples(params: ModelParams) -> int:
    """Samples every history of a run holds: ``duration_s / output_dt_s + 1``."""
    sim = params.simulation
    return int(math.floor(sim.duration_s / sim.output_dt_s)) + 1


def run_memory_bytes(params: ModelParams) -> int:
    """Estimated peak memory of one run's outputs [bytes]."""
    return output_samples(params) * BYTES_PER_OUTPUT_SAMPLE


def over_budget(params: ModelParams, budget_gib: float) -> str:
    """Why a run does not fit ``budget_gib`` ("" when it does)."""
    need = run_memory_bytes(params)
    if need <= budget_gib * GIB:
        return ""
    sim = params.simulation
    return (
        f"simulation.duration_s = {sim.duration_s:g} s at simulation.output_dt_s = "
        f"{sim.output_dt_s:g} s is {output_samples(params):.3g} output samples, about "
        f"{need / GIB:.1f} GiB for one run, more than the budget of {budget_gib:g} GiB; "
        "raise simulation.output_dt_s, shorten simulation.duration_s or raise --max-run-memory"
    )


def check_run(
    params: ModelParams,
    *,
    max_run_memory_gib: float,
    timeseries_dt_s: float | None,
    memory_key: str,
    where: str,
) -> None:
    """The checks every run of a study passes before any starts: its outputs fit the memory
    budget (else a problem at ``memory_key``) and the stored histories' step
    ``timeseries_dt_s`` (None: none kept) is not finer than its output step. ``where``
    names the run in the message (``run 3 of 8: rock.wob_kn=100``)."""
    too_big = over_budget(params, max_run_memory_gib)
    if too_big:
        raise SpecProblem(memory_key, f"{too_big} ({where})")
    if timeseries_dt_s is not None and timeseries_dt_s < params.simulation.output_dt_s:
        raise SpecProblem(
            "outputs.timeseries_dt_s",
            f"{timeseries_dt_s} is finer than simulation.output_dt_s "
            f"({params.simulation.output_dt_s}); it must be at least that ({where})",
        )


def memory_key(key_of: Mapping[str, str]) -> str:
    """The key a run over the memory budget is blamed on: where the study sets the
    duration, else the output step, else ``base.simulation.duration_s``."""
    return key_of.get("simulation.duration_s") or key_of.get(
        "simulation.output_dt_s", "base.simulation.duration_s"
    )
