"""Sequential sweeps (``sweep:``): one axis stepped with the state carried from run to run.

```yaml
sweep:
  axis: rock.wob_kn              # any numeric parameter that keeps the mesh
  values: {range: [60, 200, 5]}  # the up leg, in order (any axis form)
  direction: up-down             # up | down | up-down (default): 60 → 200 → 60
  start: steady                  # steady (default) | default: how the first run starts
```

Each point of ``grid``/``zip``/``sample`` (or the base alone) is one *chain*: the
runs of the sweep in order, each starting from the previous run's final state.
``up-down`` runs the values up and then back down without repeating the top
value, so both branches of a hysteresis loop are visited. A run's id hashes its
parameters together with its place in the chain (the swept values, direction,
start and step), since the same parameters are visited once going up and once
going down, from different states.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from pipeline.errors import ParameterError
from pipeline.model.parameters import build_params
from pipeline.study._problem import SpecProblem, check_keys, mapping
from pipeline.study.budget import DEFAULT_RUN_MEMORY_GIB, check_run, memory_key
from pipeline.study.expand import Point, Value, parse_axis, spec_for
from pipeline.study.hashing import run_id_for
from pipeline.study.run import Expanded, Expansion, RunSpec

SWEEP_KEYS = ("axis", "values", "direction", "start")
DIRECTIONS = ("up-down", "up", "down")
STARTS = ("steady", "default")  #: as pipeline.model.continuation.STARTS
BRANCHES = ("up", "down")


@dataclass(frozen=True)
class SweepStep:
    """One run's place in its chain."""

    chain: int  #: index of the chain (the grid/zip/sample point)
    step: int  #: position in the chain, from 0
    branch: str  #: "up" or "down"


@dataclass(frozen=True)
class SweepSpec:
    """A validated ``sweep:`` section and its chains of run ids, in run order."""

    axis: str
    values: tuple[Value, ...]  #: the up leg as written
    direction: str
    start: str
    chains: tuple[tuple[str, ...], ...]  #: run ids of each chain, in order
    steps: Mapping[str, SweepStep]  #: run id → its place

    def sequence(self) -> list[tuple[Value, str]]:
        """``(value, branch)`` of every step of one chain."""
        return sweep_sequence(self.values, self.direction)


def sweep_sequence(values: Sequence[Value], direction: str) -> list[tuple[Value, str]]:
    """The swept values in run order with their branch (the top value once in ``up-down``)."""
    up = [(v, "up") for v in values]
    down = [(v, "down") for v in reversed(values)]
    if direction == "up":
        return up
    if direction == "down":
        return down
    return up + down[1:]


def parse_sweep(raw: object, limit: int) -> tuple[str, tuple[Value, ...], str, str]:
    """``(axis, values, direction, start)`` of a ``sweep:`` section."""
    section = mapping(raw, "sweep", optional=False)
    check_keys(section, SWEEP_KEYS, "sweep")
    for required in ("axis", "values"):
        if required not in section:
            raise SpecProblem(f"sweep.{required}", "missing; a sweep needs axis and values")
    axis = spec_for(section["axis"], "sweep.axis")
    if axis.type is str:
        raise SpecProblem("sweep.axis", f"`{axis.name}` is not numeric; a sweep steps a number")
    if axis.name.startswith(("string.n_elements", "simulation.", "metrics.")):
        raise SpecProblem(
            "sweep.axis", f"`{axis.name}` cannot be swept: the state carried over needs the "
            "same mesh, and simulation/metrics settings are not physics"
        )  # fmt: skip
    values = parse_axis(axis.name, section["values"], "sweep.values", limit)
    if len(set(values)) != len(values):
        raise SpecProblem("sweep.values", "a value appears more than once")
    direction = str(section.get("direction", "up-down"))
    if direction not in DIRECTIONS:
        raise SpecProblem("sweep.direction", f"must be one of {', '.join(DIRECTIONS)}, got "
                          f"{direction!r}")  # fmt: skip
    start = str(section.get("start", "steady"))
    if start not in STARTS:
        raise SpecProblem("sweep.start", f"must be one of {', '.join(STARTS)}, got {start!r}")
    return axis.name, values, direction, start


def sweep_runs(
    raw: object,
    base: Mapping[str, Value],
    chain_points: Sequence[Point],
    limit: int,
    *,
    key_of: Mapping[str, str] | None = None,
    timeseries_dt_s: float | None = None,
    max_run_memory_gib: float = DEFAULT_RUN_MEMORY_GIB,
) -> tuple[SweepSpec, tuple[RunSpec, ...]]:
    """The runs of every chain, each chain's runs in sweep order, and the sweep spec.

    Every run passes the checks of a study's other runs (:func:`~pipeline.study.budget.
    check_run`: its memory budget, and ``timeseries_dt_s`` not finer than its output
    step); ``key_of`` says where the study sets each parameter, for the messages.
    """
    axis, values, direction, start = parse_sweep(raw, limit)
    sequence = sweep_sequence(values, direction)
    total = len(chain_points) * len(sequence)
    if total > limit:
        raise SpecProblem("sweep", f"the study has {len(chain_points)} chains x {len(sequence)} "
                          f"steps = {total} runs, more than the limit of {limit} (raise it with "
                          "--max-runs)")  # fmt: skip
    runs: list[RunSpec] = []
    chains: list[tuple[str, ...]] = []
    steps: dict[str, SweepStep] = {}
    for c, point in enumerate(chain_points):
        if axis in point:  # the places check keeps this out; a clear message all the same
            raise SpecProblem("sweep.axis", f"`{axis}` is also set elsewhere in the study")
        ids: list[str] = []
        for s, (value, branch) in enumerate(sequence):
            overrides = {**base, **point, axis: value}
            try:
                params = build_params(overrides)
            except ParameterError as error:
                raise SpecProblem("sweep", f"{error} (chain {c + 1}, step {s + 1})") from None
            check_run(
                params,
                max_run_memory_gib=max_run_memory_gib,
                timeseries_dt_s=timeseries_dt_s,
                memory_key=memory_key(key_of or {}),
                where=f"chain {c + 1}, step {s + 1}",
            )
            place = {"axis": axis, "values": list(values), "direction": direction,
                     "start": start, "step": s}  # fmt: skip
            run_id = run_id_for(params, place)
            runs.append(RunSpec(run_id=run_id, overrides=overrides, params=params))
            steps[run_id] = SweepStep(chain=c, step=s, branch=branch)
            ids.append(run_id)
        chains.append(tuple(ids))
    spec = SweepSpec(axis, values, direction, start, tuple(chains), steps)
    return spec, tuple(runs)


def expand_sweep(context: Expansion) -> Expanded:
    """The ``sweep`` kind: every grid/zip/sample point a chain, the swept axis last."""
    raw = context.data["sweep"]
    axis = spec_for(mapping(raw, "sweep").get("axis"), "sweep.axis").name
    context.claim(axis, "sweep.axis")
    axes = context.varied(context.points)
    sweep, runs = sweep_runs(
        raw,
        context.base,
        context.points,
        context.max_runs,
        key_of=context.key_of,
        timeseries_dt_s=context.timeseries_dt_s,
        max_run_memory_gib=context.max_run_memory_gib,
    )
    axes[sweep.axis] = sweep.values
    return Expanded(axes, lambda: runs, lambda _: {"sweep": sweep})
