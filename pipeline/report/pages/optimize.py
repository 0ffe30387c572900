"""Report pages of an optimization study: the optimum beside the reference, convergence, points.

The evaluations are the summary rows with a ``trial`` number; feasibility and the
objective come from the study's own :class:`~pipeline.study.optimize.OptimizeSpec`,
so the report and the optimizer can never disagree about which point is best.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
import pandas as pd

from pipeline.report.data.choices import Representative, lift_off_margin
from pipeline.report.data.results import StudyData
from pipeline.report.figures.histories import history_figure
from pipeline.report.figures.style import (
    BEST_COLOUR,
    BLUE,
    FAILED_COLOUR,
    REFERENCE_COLOUR,
    ReportFigure,
    new_figure,
)
from pipeline.report.words.labels import (
    axis_label,
    counted,
    format_number,
    lower_first,
    one_or_many,
    point_label,
    pretty_name,
    with_unit,
)
from pipeline.report.words.objective import conditions_words, objective_words
from pipeline.report.words.tables import ROUNDING_NOTE, Table, cell_text
from pipeline.study.optimize import OptimizeSpec

Maker = Callable[[], ReportFigure]
#: Metrics shown beside the objective in the comparison table (when stored).
COMPARED = (
    "rop_mean_m_h", "rop_std_m_h", "stick_slip_severity", "bit_rpm_min", "bit_rpm_max",
    "wob_min_kn", "wob_max_kn", "tob_max_knm", "mse_mpa", "oscillation_period_s", "regime",
)  # fmt: skip
TOP_ROWS = 10
#: Bins per variable of the importance estimate.
IMPORTANCE_BINS = 8


def evaluations(data: StudyData, opt: OptimizeSpec) -> pd.DataFrame:
    """The evaluations in trial order, with ``feasible`` and ``objective`` columns."""
    summary = data.summary
    if "trial" not in summary.columns:
        return summary.iloc[0:0].assign(feasible=[], objective=[])
    rows = summary[summary["trial"].notna()].sort_values("trial", kind="stable").copy()
    records = [_record(r) for r in rows.to_dict("records")]
    rows["feasible"] = [opt.feasible(r) for r in records]
    rows["objective"] = [opt.value(r) for r in records]
    return rows


def _record(row: Any) -> dict[str, Any]:
    """A summary row (a dict or Series) as a plain ``str -> value`` mapping."""
    items = row.items() if hasattr(row, "items") else dict(row).items()
    return {str(k): v for k, v in items}


def best_row(rows: pd.DataFrame, opt: OptimizeSpec) -> pd.Series | None:
    """The best feasible evaluation (the first of equals), or None."""
    feasible = rows[rows["feasible"]]
    if feasible.empty:
        return None
    values = feasible["objective"].to_numpy(dtype=float)
    position = int(np.argmax(values) if opt.objective.sense == "maximize" else np.argmin(values))
    return feasible.iloc[position]


def _reference_row(data: StudyData, opt: OptimizeSpec) -> pd.Series | None:
    at = data.summary[data.summary["run_id"] == opt.reference.run_id]
    return None if at.empty else at.iloc[0]


def importance(rows: pd.DataFrame, opt: OptimizeSpec) -> dict[str, float]:
    """Share of the objective's variance explained by each variable alone (η², binned).

    Over the finished evaluations: the variance of the objective's mean in
    :data:`IMPORTANCE_BINS` equal-count bins of the variable, over its total
    variance (a first-order index estimated from the optimizer's own points, biased
    towards the region it searched). Sorted, largest first.
    """
    finished = rows[np.isfinite(rows["objective"].to_numpy(dtype=float))]
    y = finished["objective"].to_numpy(dtype=float)
    shares: dict[str, float] = {}
    for name in opt.variables:
        if len(finished) < 2 * IMPORTANCE_BINS or float(np.var(y)) == 0.0:
            shares[name] = float("nan")
            continue
        bins = pd.qcut(finished[name].rank(method="first"), IMPORTANCE_BINS, labels=False)
        means = pd.Series(y).groupby(bins.to_numpy()).transform("mean").to_numpy()
        shares[name] = float(np.var(means) / np.var(y))
    return dict(sorted(shares.items(), key=lambda kv: -np.nan_to_num(kv[1], nan=-1.0)))


def _objective_label(opt: OptimizeSpec) -> str:
    return axis_label(opt.objective.metric)


def convergence_figure(
    data: StudyData, opt: OptimizeSpec, reference: pd.Series | None
) -> ReportFigure:
    """Every evaluation's objective (feasible filled, infeasible hollow) and the best so far."""
    rows = evaluations(data, opt)
    page, fig = new_figure()
    title = "Best feasible objective against evaluations"
    fig.suptitle(title)
    ax = fig.subplots()
    trial = rows["trial"].to_numpy(dtype=float)
    value = rows["objective"].to_numpy(dtype=float)
    feasible = rows["feasible"].to_numpy(dtype=bool)
    ax.scatter(trial[feasible], value[feasible], s=16, color=BLUE, label="feasible")
    ax.scatter(trial[~feasible], value[~feasible], s=16, facecolors="none",
               edgecolors=FAILED_COLOUR, label="infeasible")  # fmt: skip
    sign = 1.0 if opt.objective.sense == "maximize" else -1.0
    running = np.where(feasible, sign * value, -np.inf)
    best = sign * np.maximum.accumulate(running) if len(running) else running
    shown = np.isfinite(best)
    ax.step(trial[shown], best[shown], where="post", color=BEST_COLOUR, lw=2,
            label="best feasible so far")  # fmt: skip
    reference_value = np.nan if reference is None else opt.value(_record(reference))
    if np.isfinite(reference_value):
        ax.axhline(reference_value, color=REFERENCE_COLOUR, ls="--", label="reference point")
    ax.set_xlabel("Evaluation")
    ax.set_ylabel(_objective_label(opt))
    hidden = _zoom_to_feasible(ax, value[feasible], reference_value, value[~feasible])
    ax.legend(loc="best")
    n_feasible = int(feasible.sum())
    caption = (
        f"{len(rows)} evaluations of the budget of {opt.budget}, {n_feasible} feasible "
        f"({conditions_words(opt.constraints)}). The "
        f"line is the best feasible {lower_first(pretty_name(opt.objective.metric))} found "
        "up to each evaluation; hollow points violate a constraint or failed to give a value."
    )
    if hidden:
        lie = one_or_many(hidden, "lies", "lie")
        caption += f" {counted(hidden, 'infeasible point')} {lie} outside the range shown."
    return ReportFigure("optimize-convergence", "optimize", title, caption, page)


def _zoom_to_feasible(ax: Any, feasible: np.ndarray, reference: float, others: np.ndarray) -> int:
    """Limit the y range to the feasible values and the reference; count what falls outside."""
    shown = np.concatenate([feasible[np.isfinite(feasible)], [reference]])
    shown = shown[np.isfinite(shown)]
    if len(shown) < 2:
        return 0
    low, high = float(shown.min()), float(shown.max())
    pad = 0.15 * (high - low) or 0.05 * abs(high) or 1.0
    ax.set_ylim(low - pad, high + pad)
    finite = others[np.isfinite(others)]
    return int(((finite < low - pad) | (finite > high + pad)).sum())


def points_figure(data: StudyData, opt: OptimizeSpec, x: str, y: str) -> ReportFigure:
    """The evaluated points over two variables, coloured by the objective."""
    rows = evaluations(data, opt)
    page, fig = new_figure()
    title = f"Evaluated points over {pretty_name(x)} and {pretty_name(y)}"
    fig.suptitle(title)
    ax = fig.subplots()
    feasible = rows["feasible"].to_numpy(dtype=bool)
    value = rows["objective"].to_numpy(dtype=float)
    finite = np.isfinite(value)
    shown = feasible & finite
    art = ax.scatter(rows[x][shown], rows[y][shown], c=value[shown], s=28, cmap="viridis",
                     label="feasible")  # fmt: skip
    ax.scatter(rows[x][~feasible], rows[y][~feasible], s=22, marker="x", color=FAILED_COLOUR,
               label="infeasible or failed")  # fmt: skip
    if feasible.any():
        fig.colorbar(art, ax=ax, label=_objective_label(opt))
    best = best_row(rows, opt)
    if best is not None:
        ax.scatter([best[x]], [best[y]], marker="*", s=380, color=BEST_COLOUR,
                   edgecolors="black", zorder=5, label="best feasible")  # fmt: skip
    reference = opt.reference.overrides
    (x_low, x_high), (y_low, y_high) = opt.variables[x], opt.variables[y]
    rx, ry = float(reference[x]), float(reference[y])
    if x_low <= rx <= x_high and y_low <= ry <= y_high:
        ax.scatter([rx], [ry], marker="D", s=90, color=REFERENCE_COLOUR, label="reference point")
    ax.set_xlim(x_low, x_high)
    ax.set_ylim(y_low, y_high)
    ax.set_xlabel(axis_label(x))
    ax.set_ylabel(axis_label(y))
    fig.legend(loc="outside lower center", ncols=4)
    others = [n for n in opt.variables if n not in (x, y)]
    held = (
        f" The other {one_or_many(len(others), 'variable', 'variables')} "
        f"({', '.join(pretty_name(o) for o in others)}) "
        f"{one_or_many(len(others), 'varies', 'vary')} too."
        if others
        else ""
    )
    caption = (
        f"Each of the {len(rows)} evaluations at its {lower_first(pretty_name(x))} and "
        f"{lower_first(pretty_name(y))}, the two variables that explain most of the "
        f"objective's variance; colour is {lower_first(pretty_name(opt.objective.metric))}." + held
    )
    return ReportFigure("optimize-points", "optimize", title, caption, page)


def _is_flag(value: object) -> bool:
    return type(value).__name__ in ("bool", "bool_")


def _shown(value: object) -> str:
    """A table cell; flags as true/false rather than 1/0."""
    return str(bool(value)).lower() if _is_flag(value) else cell_text(value)


def comparison_table(data: StudyData, opt: OptimizeSpec) -> Table:
    """The best feasible point beside the reference: variables, objective, constraints, metrics."""
    rows = evaluations(data, opt)
    best = best_row(rows, opt)
    reference = _reference_row(data, opt)
    names = [*opt.variables, opt.objective.metric]
    names += [c.metric for c in opt.constraints if c.metric not in names]
    names += [m for m in COMPARED if m in data.summary.columns and m not in names]
    table_rows = []
    for name in names:
        ref = reference[name] if reference is not None and name in reference.index else None
        got = best[name] if best is not None and name in best.index else None
        change = "–"
        if all(isinstance(v, int | float) and not _is_flag(v) for v in (ref, got)) and ref == ref:
            change = format_number(float(got) - float(ref))  # type: ignore[arg-type]
        role = "variable" if name in opt.variables else (
            "objective" if name == opt.objective.metric else "constraint" if any(
                c.metric == name for c in opt.constraints) else "")  # fmt: skip
        table_rows.append((axis_label(name), role, _shown(ref), _shown(got), change))
    ref_id = opt.reference.run_id
    best_id = "none" if best is None else str(best["run_id"])
    caption = (
        f"Reference point: run {ref_id} (the study's base with every variable at its model "
        f"default). Best feasible: run {best_id}. {ROUNDING_NOTE}"
    )
    return Table(
        "optimum-table",
        "Best feasible point and the reference point",
        caption,
        ("quantity", "role", "reference", "best", "change"),
        ("Quantity", "Role", "Reference point", "Best feasible", "Change"),
        tuple(table_rows),
    )


def top_table(data: StudyData, opt: OptimizeSpec) -> Table:
    """The best feasible evaluations, best first."""
    rows = evaluations(data, opt)
    feasible = rows[rows["feasible"]]
    feasible = feasible.sort_values(
        "objective", ascending=opt.objective.ascending, kind="stable"
    ).head(TOP_ROWS)
    keys = ["trial", "run_id", *opt.variables, opt.objective.metric]
    keys += [c.metric for c in opt.constraints if c.metric not in keys]
    header = ["Evaluation", "run_id", *(axis_label(k) for k in keys[2:])]
    body = tuple(
        tuple(str(int(r[k])) if k == "trial" else cell_text(r[k]) for k in keys)
        for _, r in feasible.iterrows()
    )
    caption = f"Up to {TOP_ROWS} feasible evaluations, best first. {ROUNDING_NOTE}"
    return Table("top-evaluations-table", "Best feasible evaluations", caption, tuple(keys),
                 tuple(header), body)  # fmt: skip


def optimize_pages(data: StudyData, opt: OptimizeSpec) -> tuple[list[Any], list[Any]]:
    """Figure sections (as ``(id, title, intro, makers)``) and table parts of the report."""
    rows = evaluations(data, opt)
    best = best_row(rows, opt)
    reference = _reference_row(data, opt)
    ranked = list(importance(rows, opt))
    makers: list[Maker] = []
    if len(rows):
        makers.append(partial(convergence_figure, data, opt, reference))
    if len(ranked) >= 2 and len(rows):
        makers.append(partial(points_figure, data, opt, ranked[0], ranked[1]))
    shares = importance(rows, opt)
    share_text = ", ".join(
        f"{pretty_name(k)} {format_number(v, 2)}" for k, v in shares.items() if v == v
    )
    if best is None:
        found = "No evaluation is feasible yet."
    else:
        point = ", ".join(f"{pretty_name(k)} = {format_number(best[k])}" for k in opt.variables)
        found = (
            f"Best feasible: {lower_first(pretty_name(opt.objective.metric))} = "
            f"{format_number(best['objective'])} at {point} (evaluation {int(best['trial'])})."
        )
    intro = (
        f"Sought over {counted(len(opt.variables), 'variable')}: {objective_words(opt.objective)}; "
        f"{len(rows)} of {opt.budget} evaluations, seed {opt.seed}. {found}"
        + (
            f" Share of the objective's variance explained by each variable alone: {share_text}."
            if share_text
            else ""
        )  # fmt: skip
    )
    history_makers: list[Maker] = []
    picks = []
    if best is not None:
        picks.append(Representative(str(best["run_id"]), ("best feasible point",)))
    if reference is not None:
        picks.append(Representative(opt.reference.run_id, ("reference point",)))
    histories = data.timeseries([p.run_id for p in picks])
    ids = histories["run_id"].astype(str) if len(histories) else pd.Series(dtype=str)
    for i, pick in enumerate(picks):
        if (ids == pick.run_id).any():
            own = histories[ids == pick.run_id]
            history_makers.append(partial(history_figure, data, pick, own, 100 + i))
    history_intro = (
        "Time histories of the best feasible point and of the reference point."
        if history_makers
        else "No stored time series for the best or the reference point."
    )
    figures = [
        ("optimize", "Optimization", intro, tuple(makers)),
        ("optimum-histories", "Best feasible point and reference: time histories",
         history_intro, tuple(history_makers)),
    ]  # fmt: skip
    tables = [
        ("optimum", "Optimum", "",
         [comparison_table(data, opt), top_table(data, opt)]),
    ]  # fmt: skip
    return figures, tables


def optimize_findings(data: StudyData, opt: OptimizeSpec) -> list[str]:
    """The optimum against the reference, feasibility counts, when the optimum was found."""
    rows = evaluations(data, opt)
    if rows.empty:
        return ["No evaluation is stored yet."]
    best = best_row(rows, opt)
    reference = _reference_row(data, opt)
    objective = opt.objective.metric
    metric = lower_first(pretty_name(objective))
    found: list[str] = []
    if best is None:
        conditions = conditions_words(opt.constraints)
        found.append(f"No evaluation of {len(rows)} is feasible (feasible: {conditions}).")
    else:
        point = point_label(list(opt.variables), [best[k] for k in opt.variables])
        text = (
            f"Best feasible {metric}: {with_unit(format_number(best['objective']), objective)} "
            f"at {point} "
            f"(evaluation {int(best['trial'])})"
        )
        ref_value = np.nan if reference is None else opt.value(_record(reference))
        if np.isfinite(ref_value) and ref_value != 0:
            change = 100 * (float(best["objective"]) - ref_value) / abs(ref_value)
            text += (
                f", against {with_unit(format_number(ref_value), objective)} "
                "at the reference point "
                f"({change:+.1f} %)"
            )
        found.append(text + "." + lift_off_margin(best))
        values = rows["objective"].where(rows["feasible"]).to_numpy(dtype=float)
        sign = 1.0 if opt.objective.sense == "maximize" else -1.0
        running = np.maximum.accumulate(np.where(np.isfinite(values), sign * values, -np.inf))
        final = sign * float(best["objective"])
        near = np.flatnonzero(running >= final - 0.01 * abs(final))
        if len(near):
            found.append(
                f"The best feasible value came within 1 % of its final value after "
                f"{int(near[0]) + 1} of {len(rows)} evaluations."
            )
    n_feasible = int(rows["feasible"].sum())
    invalid = int((rows["valid"] != True).sum()) if "valid" in rows.columns else 0  # noqa: E712
    failed = int((rows["status"] != "ok").sum())
    found.append(
        f"{n_feasible} of {len(rows)} evaluations are feasible; {invalid} are not valid "
        f"and {failed} failed."
    )
    return found
