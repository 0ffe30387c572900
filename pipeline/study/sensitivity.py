"""Global sensitivity: the ``sensitivity:`` section, its Saltelli design and Sobol indices.

A study's ``sensitivity`` section reads::

    sensitivity:
      method: sobol            # the only method: Sobol' indices, Saltelli's design
      n: 128                   # base samples N, a power of 2; the study runs N (D + 2) points
      seed: 1                  # scrambling seed of the Sobol' sequence (default 0)
      ranges: {rock.wob_kn: [80, 160], top_drive.target_rpm: [60, 140]}
      outputs: [rop_mean_m_h, stick_slip_severity]
      confidence: 0.95         # level of the bootstrap intervals (default 0.95)
      resamples: 1000          # bootstrap resamples (default 1000)

The design is SALib's (:func:`SALib.sample.sobol.sample`, first-order and total
indices only, so ``D + 2`` rows per base sample); the indices are SALib's
(:func:`SALib.analyze.sobol.analyze`, Jansen's total-effect and Saltelli's 2010
first-order estimators, intervals by bootstrap). The same three steps, sample →
evaluate → analyze, run for a study (each row a stored run) and for a test function.

A base sample whose block of ``D + 2`` rows holds a failed run or a NaN output is
left out of that output's analysis (the estimators need whole blocks); the result
says how many were used.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pipeline.study._problem import SpecProblem, check_keys, mapping
from pipeline.study.expand import Point, count, number, spec_for
from pipeline.study.metric_names import numeric_metrics
from pipeline.study.run import Expanded, Expansion, RunSpec

METHODS = ("sobol",)
_KEYS = ("method", "n", "seed", "ranges", "outputs", "confidence", "resamples")


@dataclass(frozen=True)
class SensitivityDesign:
    """A validated ``sensitivity`` section (or any box of named inputs, for tests)."""

    n: int  #: base samples N (a power of 2)
    seed: int
    ranges: dict[str, tuple[float, float]]  #: input -> (low, high)
    outputs: tuple[str, ...]  #: metrics analysed
    confidence: float = 0.95
    resamples: int = 1000
    method: str = "sobol"
    row_run_ids: tuple[str, ...] = ()  #: the run of each design row (set by the study)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.ranges)

    @property
    def rows_per_sample(self) -> int:
        """``D + 2``: A, the D mixed rows AB_j, B."""
        return len(self.ranges) + 2

    @property
    def n_rows(self) -> int:
        return self.n * self.rows_per_sample

    def problem(self) -> dict[str, object]:
        """The SALib problem dictionary."""
        return {
            "num_vars": len(self.ranges),
            "names": list(self.ranges),
            "bounds": [list(b) for b in self.ranges.values()],
        }

    def matrix(self) -> np.ndarray:
        """The Saltelli design, shape ``(N (D + 2), D)``, rows grouped by base sample."""
        from SALib.sample import sobol as sobol_sample  # lazy: SALib imports take ~0.5 s

        return np.asarray(
            sobol_sample.sample(
                self.problem(), self.n, calc_second_order=False, scramble=True, seed=self.seed
            ),
            dtype=float,
        )

    def points(self) -> list[Point]:
        """The design rows as run points (dotted name -> value)."""
        return [dict(zip(self.names, row.tolist(), strict=True)) for row in self.matrix()]


@dataclass(frozen=True)
class SobolIndices:
    """First-order and total Sobol indices of one output, with bootstrap half-widths."""

    output: str
    names: tuple[str, ...]
    first: np.ndarray  #: S1, one per input
    first_conf: np.ndarray  #: half-width of the S1 interval at ``confidence``
    total: np.ndarray  #: ST
    total_conf: np.ndarray
    n_used: int  #: base samples analysed (whole blocks without NaN)
    n_total: int
    confidence: float

    def ranking(self) -> list[str]:
        """Inputs by decreasing total index (ties by first-order index)."""
        order = sorted(
            range(len(self.names)),
            key=lambda i: (-_finite(float(self.total[i])), -_finite(float(self.first[i]))),
        )
        return [self.names[i] for i in order]


def _finite(value: float) -> float:
    return float(value) if math.isfinite(value) else -math.inf


def sobol_indices(
    design: SensitivityDesign, output: str, values: Sequence[float] | np.ndarray
) -> SobolIndices:
    """Sobol indices of ``output`` from its ``values`` at the design rows (NaN = no value).

    Raises
    ------
    ValueError
        If ``values`` does not have one entry per design row.
    """
    y = np.asarray(values, dtype=float)
    if y.shape != (design.n_rows,):
        raise ValueError(f"{output}: expected {design.n_rows} values, got {y.shape}")
    step = design.rows_per_sample
    blocks = y.reshape(design.n, step)
    whole = np.all(np.isfinite(blocks), axis=1)
    d = len(design.ranges)
    nan = np.full(d, np.nan)
    used = int(whole.sum())
    if used < 2:
        return SobolIndices(output, design.names, nan, nan, nan, nan, used, design.n,
                            design.confidence)  # fmt: skip
    from SALib.analyze import sobol as sobol_analyze

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a constant output divides 0 by 0
        result = sobol_analyze.analyze(
            design.problem(),
            blocks[whole].reshape(-1),
            calc_second_order=False,
            num_resamples=design.resamples,
            conf_level=design.confidence,
            seed=design.seed,
        )
    if float(np.var(blocks[whole])) == 0.0:
        # A constant output: no input explains any of its (zero) variance.
        zero = np.zeros(d)
        return SobolIndices(output, design.names, zero, zero, zero, zero, used, design.n,
                            design.confidence)  # fmt: skip
    return SobolIndices(
        output=output,
        names=design.names,
        first=np.asarray(result["S1"], dtype=float),
        first_conf=np.asarray(result["S1_conf"], dtype=float),
        total=np.asarray(result["ST"], dtype=float),
        total_conf=np.asarray(result["ST_conf"], dtype=float),
        n_used=used,
        n_total=design.n,
        confidence=design.confidence,
    )


def parse_sensitivity(
    raw: object, key: str, limit: int, metric_names: Sequence[str]
) -> SensitivityDesign:
    """Validate a ``sensitivity`` section (see the module docstring for its keys)."""
    section = mapping(raw, key, optional=False)
    check_keys(section, _KEYS, key)
    for required in ("method", "n", "ranges", "outputs"):
        if required not in section:
            raise SpecProblem(
                f"{key}.{required}",
                "missing; sensitivity needs method, n, ranges and outputs "
                "(seed, confidence and resamples are optional)",
            )
    method = section["method"]
    if method not in METHODS:
        raise SpecProblem(f"{key}.method", f"must be one of {', '.join(METHODS)}, got {method!r}")
    n = count(section["n"], f"{key}.n", minimum=2)
    if n & (n - 1):
        raise SpecProblem(
            f"{key}.n",
            f"Sobol' designs need a power of 2 base samples, got {n} "
            f"(nearest: {2 ** math.floor(math.log2(n))} or {2 ** math.ceil(math.log2(n))})",
        )
    seed = count(section.get("seed", 0), f"{key}.seed", minimum=0)
    ranges = parse_ranges(section["ranges"], f"{key}.ranges")
    outputs = parse_outputs(section["outputs"], f"{key}.outputs", metric_names)
    confidence = float(number(section.get("confidence", 0.95), f"{key}.confidence"))
    if not 0 < confidence < 1:
        raise SpecProblem(f"{key}.confidence", f"expected a level in (0, 1), got {confidence!r}")
    resamples = count(section.get("resamples", 1000), f"{key}.resamples", minimum=10)
    design = SensitivityDesign(n, seed, ranges, outputs, confidence, resamples, str(method))
    if design.n_rows > limit:
        raise SpecProblem(
            f"{key}.n",
            f"{n} base samples x ({len(ranges)} inputs + 2) = {design.n_rows} runs, more than "
            f"the limit of {limit} (raise it with --max-runs)",
        )
    return design


def parse_ranges(raw: object, key: str) -> dict[str, tuple[float, float]]:
    """``{parameter: [low, high]}`` over numeric parameters, ``low < high``, at least one."""
    section = mapping(raw, key, optional=False)
    if not section:
        raise SpecProblem(key, "needs at least one parameter: [low, high]")
    ranges: dict[str, tuple[float, float]] = {}
    for name, bounds in section.items():
        where = f"{key}.{name}"
        spec = spec_for(name, where)
        if spec.type is not float:
            kind = "takes one of " + ", ".join(spec.choices or ()) if spec.choices else "is an int"
            raise SpecProblem(where, f"`{spec.name}` {kind}; only real-valued parameters vary here")
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise SpecProblem(where, f"expected [low, high], got {bounds!r}")
        low, high = (float(number(b, f"{where}[{i}]")) for i, b in enumerate(bounds))
        if not low < high:
            raise SpecProblem(where, f"empty range: expected [low, high] with low < high, got "
                              f"{bounds!r}")  # fmt: skip
        ranges[spec.name] = (low, high)
    return ranges


def parse_outputs(raw: object, key: str, metric_names: Sequence[str]) -> tuple[str, ...]:
    """A non-empty list of distinct metric names."""
    if isinstance(raw, str):
        raw = [raw]
    if not isinstance(raw, list) or not raw:
        raise SpecProblem(key, "expected a list of metric names, such as [rop_mean_m_h]")
    names: list[str] = []
    for i, name in enumerate(raw):
        check_metric(name, f"{key}[{i}]", metric_names)
        if name in names:
            raise SpecProblem(f"{key}[{i}]", f"{name!r} is listed twice")
        names.append(str(name))
    return tuple(names)


def check_metric(name: object, key: str, metric_names: Sequence[str]) -> None:
    """A problem at ``key`` unless ``name`` is one of ``metric_names``."""
    if name not in metric_names:
        import difflib

        close = difflib.get_close_matches(str(name), list(metric_names), n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise SpecProblem(
            key, f"{name!r} is not a metric{hint}; metrics: {', '.join(metric_names)}"
        )


def design_values(
    design: SensitivityDesign, run_ids: Sequence[str], values_by_run: Mapping[str, float]
) -> np.ndarray:
    """One output's value at each design row, from the stored runs (NaN where none)."""
    return np.array([values_by_run.get(run_id, math.nan) for run_id in run_ids], dtype=float)


def expand_sensitivity(context: Expansion) -> Expanded:
    """The ``sensitivity`` kind: the design's distinct rows are the runs (a row repeated,
    rare, is one run); each row's run id is kept for the indices."""
    design = parse_sensitivity(
        context.data["sensitivity"], "sensitivity", context.max_runs, numeric_metrics()
    )
    for name in design.ranges:
        context.claim(name, f"sensitivity.ranges.{name}")
    rows = design.points()
    points = list({tuple(p.values()): p for p in rows}.values())

    def fields(runs: tuple[RunSpec, ...]) -> dict[str, object]:
        run_of = {tuple(run.overrides[n] for n in design.names): run.run_id for run in runs}
        row_ids = tuple(run_of[tuple(p.values())] for p in rows)
        return {"sensitivity": dataclasses.replace(design, row_run_ids=row_ids)}

    return Expanded(context.varied(points), lambda: context.runs(points), fields)
