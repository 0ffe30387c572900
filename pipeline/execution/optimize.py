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
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from pipeline.errors import ParameterError
from pipeline.execution.backends import execution_context
from pipeline.execution.progress import Progress
from pipeline.execution.records import failed_record, run_chunk
from pipeline.execution.session import Session, StudyOutcome
from pipeline.execution.supervise import supervised_chunks
from pipeline.metrics.names import METRICS_VERSION
from pipeline.model.parameters import PARAMETERS
from pipeline.storage import (
    RUN_COLUMNS,
    TIMESERIES_COLUMNS,
    metrics_versions,
    read_manifest,
    read_parts,
    read_timeseries,
    run_statuses,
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

    def copy_from_other(self, run: RunSpec, trial: int | None, session: Session) -> bool:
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
        if session.spec.timeseries:
            frame = read_timeseries(source, [run.run_id])
            if len(frame):
                histories = {
                    run.run_id: {c: frame[c].to_numpy(dtype=float) for c in TIMESERIES_COLUMNS}
                }
        session.write([row], histories)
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


def _run_missing(
    runs: list[tuple[RunSpec, int | None]], store: _Store, session: Session, workers: int
) -> None:
    """Compute the runs no store holds, in parallel; commit each as it finishes.

    Supervised as a study's chunks are: an evaluation that kills its worker is retried
    alone, then stored as failed ("worker died: ...") and told to the sampler as such.
    """
    spec, options = session.spec, session.options
    trial_of = {run.run_id: trial for run, trial in runs}
    parent = session.parent_pid

    def arguments(chunk: list[RunSpec]) -> tuple[Any, ...]:
        keep = spec.timeseries
        return (chunk, options.run_timeout_s, options.simulate, keep, spec.timeseries_dt_s,
                False, parent)  # fmt: skip

    results = supervised_chunks(
        [[run] for run, _ in runs], workers, run_chunk, arguments, failed_record,
        backend=options.backend,
    )  # fmt: skip
    try:
        for records in results:
            rows = [_with_trial(r.row(), trial_of[r.run_id]) for r in records]
            session.commit(records, rows)
            for record, row in zip(records, rows, strict=True):
                store.own[record.run_id] = row
    finally:
        results.close()


def _optimize(session: Session, store: _Store, workers: int) -> Any:
    """The ask–evaluate–tell loop over the whole budget; returns the Optuna study."""
    spec, order = session.spec, session.order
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
            if run.run_id in store.own or store.copy_from_other(run, number, session):
                session.bar.update(1, 0)
            else:
                missing[run.run_id] = (run, number)
        if missing:
            _run_missing(list(missing.values()), store, session, workers)
        for trial, asked_run in asked:
            row = None if asked_run is None else store.own.get(asked_run.run_id)
            _tell(study, trial, opt, row)
        if session.options.fail_fast and any(
            store.own[r.run_id]["status"] != "ok" for r, _ in batch
        ):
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


class OptimizeExecutor:
    """The ``optimize`` kind in a study session (:mod:`pipeline.execution.kinds`): its
    runs are asked as it goes, every evaluation a stored run (see the module's doc)."""

    noun = "evaluations"
    pooled = False  #: batches go to joblib's workers as they are asked
    planned = False
    retry_failed = False
    replaces_on_force = False  #: its search resumes from the stored evaluations

    def total(self, spec: StudySpec) -> int:
        opt = spec.optimize
        assert opt is not None
        return opt.budget + (0 if opt.reference_in_bounds else 1)

    def belonging(self, spec: StudySpec, directory: Path) -> tuple[set[str], float | None]:
        # Every stored evaluation belongs, but those stored under another definition of
        # the metrics are set aside and evaluated again: the search must not rank old
        # numbers beside new ones.
        return set(run_statuses(directory)), None

    def plan(self, session: Session) -> None:
        session.total = self.total(session.spec)
        session.order = []  # the evaluations in the order asked
        reuse = not session.options.force  # --force: recomputed, none copied from others
        session.work = _Store.open(session.directory, session.options.results_root, reuse)
        session.bar = Progress(
            session.spec.name, session.total, 0, enabled=session.options.progress
        )

    def execute(self, session: Session) -> None:
        options = session.options
        with execution_context(options.backend, options.jobs, options.scheduler) as workers:
            _optimize(session, session.work, workers)

    def finish(self, session: Session) -> None:
        opt = session.spec.optimize
        assert opt is not None
        store: _Store = session.work
        rows = [store.own[r] for r in session.order if r in store.own]
        best = _best(opt, rows)
        session.manifest["optimization"] = {
            "objective": opt.goal,
            "constraints": [c.describe() for c in opt.constraints],
            "evaluations": sum(is_evaluation(r) for r in rows),
            "feasible": sum(opt.feasible(r) for r in rows if is_evaluation(r)),
            "reused_from_other_studies": store.reused,
            "best_run_id": None if best is None else best["run_id"],
            "best_trial": None if best is None else int(best["trial"]),
            "best_value": None if best is None else opt.value(best),
            "best_point": None if best is None else {k: float(best[k]) for k in opt.variables},
            "reference_run_id": opt.reference.run_id,
        }
        session.lines.append(_best_line(opt, session.manifest["optimization"]))

    def dry_run(self, spec: StudySpec, directory: Path, force: bool, out: TextIO) -> StudyOutcome:
        return _dry_run(spec, directory, out)


def _best_line(opt: OptimizeSpec, block: Mapping[str, Any]) -> str:
    """One line on the best feasible evaluation in a manifest's ``optimization`` block."""
    if not block.get("best_run_id"):
        return f"  no feasible evaluation ({opt.goal})"
    point = ", ".join(f"{k} = {v:.6g}" for k, v in (block.get("best_point") or {}).items())
    return (
        f"  best feasible: {opt.objective.metric} = {block['best_value']:.6g} at {point} "
        f"(run {block['best_run_id']}, evaluation {block['best_trial']}; "
        f"{block['feasible']} of {block['evaluations']} feasible)"
    )


def best_text(spec: StudySpec, directory: Path) -> str:
    """One line on the best feasible evaluation stored for ``spec`` (for the command line)."""
    opt = spec.optimize
    if opt is None:
        return ""
    return _best_line(opt, read_manifest(directory).get("optimization") or {})
