"""Running an optimization study: Optuna asks, stored runs answer, batches run in parallel.

Optuna's ask-and-tell interface drives a seeded TPE sampler (multivariate, with
constraints set on each trial, and the "constant liar" for points asked while others
of the batch are still running). Every evaluation is an ordinary run: its id is the hash of its
parameters, its row goes to the study's Parquet parts with a ``trial`` column (the
evaluation's index), its history to the timeseries.

Resumption is replay: the sampler is deterministic for a seed and a sequence of told
values, so a rerun asks the same points in the same order, finds them stored and
tells the stored values; only evaluations never stored are computed. The manifest
lists every invocation under ``sessions`` (start, end, evaluations computed, how it
ended), as a resumed study's does. An evaluation
stored as an ok run by another study under the same results root (same run id, so
the same parameters and model version) is copied into this study instead of
computed. The batch size is a key of the study, not ``--jobs``, so the points asked
do not depend on how many workers run them.
"""

from __future__ import annotations

import math
import os
import sys
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from pipeline.errors import ParameterError, PipelineError, SimulationError
from pipeline.execution.backends import check_backend, execution_context
from pipeline.execution.progress import Progress
from pipeline.execution.provenance import environment, study_provenance, utc_now
from pipeline.execution.records import SimulateFn, failed_record, run_chunk
from pipeline.execution.runner import MAX_FAILURES_KEPT, StudyOutcome
from pipeline.execution.supervise import shielded, supervised_chunks, terminate_as_interrupt
from pipeline.metrics.names import METRICS_VERSION
from pipeline.model.parameters import PARAMETERS
from pipeline.storage import (
    RUN_COLUMNS,
    TIMESERIES_COLUMNS,
    metrics_versions,
    read_manifest,
    read_parts,
    read_timeseries,
    repair,
    retract,
    run_statuses,
    set_aside_stale,
    study_dir,
    study_lock,
    with_sessions,
    write_manifest,
    write_runs,
    write_study_file,
    write_summary,
)
from pipeline.study.optimize import OptimizeSpec, better
from pipeline.study.types import RunSpec, StudySpec

#: Violation told for a constraint whose metric has no value (Optuna needs a finite number).
NO_VALUE_VIOLATION = 1e12

Row = dict[str, Any]


@dataclass
class _Store:
    """The rows this study holds and the ok runs of the other studies beside it."""

    directory: Path
    own: dict[str, Row]
    others: dict[str, Path] = field(default_factory=dict)  #: run id -> its study's directory
    _rows: dict[Path, dict[str, Row]] = field(default_factory=dict)
    reused: int = 0  #: evaluations copied from other studies

    @classmethod
    def open(cls, directory: Path, results_root: Path, reuse_others: bool) -> _Store:
        own = _rows_by_id(read_parts(directory).to_dict("records"))
        others: dict[str, Path] = {}
        if reuse_others and results_root.is_dir():
            for other in sorted(p for p in results_root.iterdir() if p.is_dir()):
                if other.resolve() == directory.resolve():
                    continue
                if metrics_versions(other) - {METRICS_VERSION}:
                    continue  # numbers of another definition of the metrics: not reused
                for run_id, status in run_statuses(other).items():
                    if status == "ok":
                        others.setdefault(run_id, other)
        return cls(directory, own, others)

    def copy_from_other(self, run: RunSpec, trial: int | None, keep_timeseries: bool) -> bool:
        """Copy ``run``'s ok row (and history) from another study; False if none has it."""
        source = self.others.get(run.run_id)
        if source is None:
            return False
        if source not in self._rows:
            self._rows[source] = _rows_by_id(read_parts(source).to_dict("records"))
        stored = self._rows[source].get(run.run_id)
        if stored is None or stored.get("status") != "ok":
            return False
        metrics = {
            k: v
            for k, v in stored.items()
            if k not in RUN_COLUMNS and k not in PARAMETERS and k != "trial"
        }
        row = _with_trial(
            {**{c: stored[c] for c in RUN_COLUMNS}, **run.overrides, **metrics}, trial
        )
        histories = None
        if keep_timeseries:
            frame = read_timeseries(source, [run.run_id])
            if len(frame):
                histories = {
                    run.run_id: {c: frame[c].to_numpy(dtype=float) for c in TIMESERIES_COLUMNS}
                }
        write_runs(self.directory, [row], histories, metrics_version=METRICS_VERSION)
        self.own[run.run_id] = row
        self.reused += 1
        return True


def _rows_by_id(records: list[Any]) -> dict[str, Row]:
    return {str(r["run_id"]): {str(k): v for k, v in r.items()} for r in records}


def _with_trial(row: Mapping[str, Any], trial: int | None) -> Row:
    """``row`` with a ``trial`` column after the run columns (None: not an evaluation)."""
    head = {c: row[c] for c in RUN_COLUMNS}
    return {**head, "trial": trial, **{k: v for k, v in row.items() if k not in head}}


def _sampler_study(opt: OptimizeSpec) -> Any:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(
            seed=opt.seed,
            multivariate=True,
            constant_liar=True,
        )
    direction = optuna.study.StudyDirection[opt.objective.sense.upper()]
    return optuna.create_study(direction=direction, sampler=sampler, study_name="optimize")


def _distributions(opt: OptimizeSpec) -> dict[str, Any]:
    from optuna.distributions import FloatDistribution

    return {name: FloatDistribution(low, high) for name, (low, high) in opt.variables.items()}


def _tell(study: Any, trial: Any, opt: OptimizeSpec, row: Row | None) -> None:
    from optuna.trial import TrialState

    value = math.nan if row is None or row.get("status") != "ok" else opt.value(row)
    if row is not None:
        for constraint, violation in zip(opt.constraints, opt.violations(row), strict=True):
            trial.set_constraint(constraint.describe(), min(violation, NO_VALUE_VIOLATION))
    if math.isnan(value):
        study.tell(trial, state=TrialState.FAIL)
    else:
        study.tell(trial, value)


@dataclass
class _Counts:
    computed: int = 0
    failures: list[tuple[str, str]] = field(default_factory=list)


@dataclass(frozen=True)
class _Workers:
    """Where evaluations run: ``count`` workers of ``backend``; ``parent`` the pid they
    exit with (None for a Dask scheduler's workers, which are not this process's)."""

    count: int
    backend: str
    parent: int | None


def _run_missing(
    runs: list[tuple[RunSpec, int | None]],
    store: _Store,
    spec: StudySpec,
    bar: Progress,
    counts: _Counts,
    workers: _Workers,
    run_timeout_s: float | None,
    simulate: SimulateFn | None,
) -> None:
    """Compute the runs no store holds, in parallel; commit each as it finishes.

    Supervised as a study's chunks are: an evaluation that kills its worker is retried
    alone, then stored as failed ("worker died: ...") and told to the sampler as such.
    """
    trial_of = {run.run_id: trial for run, trial in runs}

    def arguments(chunk: list[RunSpec]) -> tuple[Any, ...]:
        keep = spec.timeseries
        return (chunk, run_timeout_s, simulate, keep, spec.timeseries_dt_s, False, workers.parent)

    results = supervised_chunks(
        [[run] for run, _ in runs], workers.count, run_chunk, arguments, failed_record,
        backend=workers.backend,
    )  # fmt: skip
    try:
        for records in results:
            rows = [_with_trial(r.row(), trial_of[r.run_id]) for r in records]
            histories = {r.run_id: r.timeseries for r in records if r.timeseries is not None}
            write_runs(store.directory, rows, histories or None, metrics_version=METRICS_VERSION)
            for record, row in zip(records, rows, strict=True):
                store.own[record.run_id] = row
                if not record.ok and len(counts.failures) < MAX_FAILURES_KEPT:
                    counts.failures.append((record.run_id, record.error))
            counts.computed += len(records)
            bar.update(len(records), sum(not r.ok for r in records))
    finally:
        results.close()


def _optimize(
    spec: StudySpec,
    store: _Store,
    bar: Progress,
    counts: _Counts,
    order: list[str],
    *,
    workers: _Workers,
    fail_fast: bool,
    run_timeout_s: float | None,
    simulate: SimulateFn | None,
) -> Any:
    """The ask–evaluate–tell loop over the whole budget; returns the Optuna study."""
    opt = spec.optimize
    assert opt is not None
    study = _sampler_study(opt)
    distributions = _distributions(opt)
    pending_reference = not opt.reference_in_bounds
    if opt.reference_in_bounds:
        study.enqueue_trial({k: float(opt.reference.overrides[k]) for k in opt.variables})
    for point in opt.initial:
        study.enqueue_trial({k: float(v) for k, v in point.items()})
    while len(study.trials) < opt.budget:
        size = min(opt.batch, opt.budget - len(study.trials))
        asked: list[tuple[Any, RunSpec | None]] = []
        for _ in range(size):
            trial = study.ask(distributions)
            try:
                asked.append((trial, opt.run_for(trial.params)))
            except ParameterError:  # the model refuses this point: no run, a failed trial
                asked.append((trial, None))
        batch: list[tuple[RunSpec, int | None]] = []
        if pending_reference:
            batch.append((opt.reference, None))
            pending_reference = False
        batch += [(run, trial.number) for trial, run in asked if run is not None]
        missing: dict[str, tuple[RunSpec, int | None]] = {}
        for run, number in batch:
            if run.run_id in order:  # asked twice: told the same stored value
                continue
            order.append(run.run_id)
            if run.run_id in store.own or store.copy_from_other(run, number, spec.timeseries):
                bar.update(1, 0)
            else:
                missing[run.run_id] = (run, number)
        if missing:
            _run_missing(
                list(missing.values()), store, spec, bar, counts, workers, run_timeout_s, simulate
            )
        for trial, asked_run in asked:
            row = None if asked_run is None else store.own.get(asked_run.run_id)
            _tell(study, trial, opt, row)
        if fail_fast and any(store.own[r.run_id]["status"] != "ok" for r, _ in batch):
            break
    return study


def is_evaluation(row: Mapping[str, Any]) -> bool:
    """True for a row the optimizer asked for (the reference outside the bounds is not)."""
    trial = row.get("trial")
    return trial is not None and not (isinstance(trial, float) and math.isnan(trial))


def _best(opt: OptimizeSpec, rows: list[Row]) -> Row | None:
    best: Row | None = None
    for row in rows:
        if not is_evaluation(row) or not opt.feasible(row):
            continue
        value = opt.value(row)
        if best is None or better(opt.objective, value, opt.value(best)):
            best = row
    return best


def _dry_run(spec: StudySpec, directory: Path, out: TextIO) -> StudyOutcome:
    opt = spec.optimize
    assert opt is not None
    stored = run_statuses(directory) if directory.is_dir() else {}
    print(
        f"[{spec.name}] optimization: {opt.goal}, budget {opt.budget} "
        f"evaluations in batches of {opt.batch}, seed {opt.seed}; {len(stored)} runs stored",
        file=out,
    )
    for name, (low, high) in opt.variables.items():
        print(f"  {name}: [{low:g}, {high:g}]", file=out)
    for constraint in opt.constraints:
        print(f"  subject to {constraint.describe()}", file=out)
    where = "the first evaluation" if opt.reference_in_bounds else "outside the bounds, extra"
    print(f"reference point ({where}): run {opt.reference.run_id}", file=out)
    print(f"results: {directory}", file=out)
    return StudyOutcome(spec.name, directory, opt.budget, 0, 0, 0, 0, 0.0, dry_run=True)


def run_optimization(
    spec: StudySpec,
    *,
    results_root: Path = Path("results"),
    jobs: int = 2,
    backend: str = "loky",
    scheduler: str | None = None,
    force: bool = False,
    dry_run: bool = False,
    fail_fast: bool = False,
    run_timeout_s: float | None = 600.0,
    progress: bool = True,
    simulate: SimulateFn | None = None,
    out: TextIO | None = None,
) -> StudyOutcome:
    """Run the ``optimize`` section of ``spec``: every evaluation a stored run (see module doc).

    The parameters are those of :func:`~pipeline.execution.runner.run_study`;
    ``force`` recomputes this study's evaluations and reuses none from other studies.

    Returns
    -------
    StudyOutcome
        Over the evaluations (and the reference point); ``skipped`` counts the ones
        found stored (here or in another study).

    Raises
    ------
    PipelineError
        Bad options, a locked study directory, or lost workers (what finished is stored).
    """
    opt = spec.optimize
    if opt is None:
        raise PipelineError(f"study {spec.name!r} has no optimize section")
    if not isinstance(jobs, int) or jobs < 1:
        raise PipelineError(f"--jobs must be an integer >= 1, got {jobs!r}")
    check_backend(backend, scheduler)
    directory = study_dir(results_root, spec.name)
    if dry_run:
        return _dry_run(spec, directory, out if out is not None else sys.stdout)
    started_utc, started = utc_now(), time.perf_counter()
    order: list[str] = []
    counts = _Counts()
    total = opt.budget + (0 if opt.reference_in_bounds else 1)
    with terminate_as_interrupt(), study_lock(directory):
        repair(directory)
        previous = _previous_manifest(directory)
        write_study_file(directory, spec.source_text)
        if force:
            retract(directory, list(run_statuses(directory)))
        # Evaluations stored under another definition of the metrics are set aside and
        # evaluated again: the search must not rank old numbers beside new ones.
        stored = set(run_statuses(directory))
        stale = set_aside_stale(directory, stored, None, metrics_version=METRICS_VERSION)
        store = _Store.open(directory, Path(results_root), reuse_others=not force)
        bar = Progress(spec.name, total, 0, enabled=progress)
        state = "interrupted"
        best: Row | None = None
        try:
            with execution_context(backend, jobs, scheduler) as count:
                workers = _Workers(count, backend, None if scheduler else os.getpid())
                _optimize(
                    spec, store, bar, counts, order, workers=workers, fail_fast=fail_fast,
                    run_timeout_s=run_timeout_s, simulate=simulate,
                )  # fmt: skip
            state = "finished"
        except PipelineError:
            state = "error"
            raise
        except Exception as error:
            state = "error"
            raise SimulationError(
                f"optimization stopped ({type(error).__name__}: {error}); the finished "
                "evaluations are stored, rerun to resume"
            ) from error
        finally:
            with shielded():  # a signal now would leave no manifest: it waits for the writes
                bar.close()
                rows = [store.own[r] for r in order if r in store.own]
                best = _best(opt, rows)
                provenance = study_provenance(
                    spec, started_utc, state, environment(), backend=backend, scheduler=scheduler,
                    jobs=jobs, force=force, fail_fast=fail_fast, run_timeout_s=run_timeout_s,
                )  # fmt: skip
                write_summary(directory, provenance, order=order)
                ok = sum(r["status"] == "ok" for r in rows)
                failed = len(rows) - ok
                optimization = {
                    "objective": opt.goal,
                    "constraints": [c.describe() for c in opt.constraints],
                    "evaluations": sum(is_evaluation(r) for r in rows),
                    "feasible": sum(opt.feasible(r) for r in rows if is_evaluation(r)),
                    "reused_from_other_studies": store.reused,
                    "best_run_id": None if best is None else best["run_id"],
                    "best_trial": None if best is None else int(best["trial"]),
                    "best_value": None if best is None else opt.value(best),
                    "best_point": None
                    if best is None
                    else {k: float(best[k]) for k in opt.variables},
                    "reference_run_id": opt.reference.run_id,
                }
                counts_block = {
                    "total": total,
                    "ok": ok,
                    "failed": failed,
                    "pending": total - len(rows),
                    "skipped": len(rows) - counts.computed,
                    "computed": counts.computed,
                }
                this = {**provenance, "counts": counts_block, "optimization": optimization}
                write_manifest(directory, with_sessions(previous, this))
    return StudyOutcome(
        name=spec.name,
        directory=directory,
        total=total,
        ok=ok,
        failed=failed,
        skipped=len(rows) - counts.computed,
        computed=counts.computed,
        elapsed_s=time.perf_counter() - started,
        failures=tuple(counts.failures),
        set_aside=stale.runs,
        set_aside_dir=stale.directory,
    )


def _previous_manifest(directory: Path) -> dict[str, Any] | None:
    """The manifest of the optimization's earlier invocations (their sessions), or None."""
    try:
        return read_manifest(directory)
    except PipelineError:
        return None


def best_text(spec: StudySpec, directory: Path) -> str:
    """One line on the best feasible evaluation stored for ``spec`` (for the command line)."""
    opt = spec.optimize
    if opt is None:
        return ""
    block = read_manifest(directory).get("optimization") or {}
    if not block.get("best_run_id"):
        return f"  no feasible evaluation ({opt.goal})"
    point = ", ".join(f"{k} = {v:.6g}" for k, v in (block.get("best_point") or {}).items())
    return (
        f"  best feasible: {opt.objective.metric} = {block['best_value']:.6g} at {point} "
        f"(run {block['best_run_id']}, evaluation {block['best_trial']}; "
        f"{block['feasible']} of {block['evaluations']} feasible)"
    )
