"""Pages of ``analysis: stability`` studies: growth-rate maps of steady drilling, no simulation.

Each point of such a study is the linear analysis of its steady state (see
:mod:`pipeline.execution.linear_maps`): the leading eigenvalue's growth rate,
frequency and mode, the controller mode's growth rate and the critical WOBs.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from pipeline.report.data.results import StudyData
from pipeline.report.figures.style import LINE_COLOUR, ReportFigure, new_figure
from pipeline.report.words.labels import axis_label, format_number, point_label, pretty_name
from pipeline.report.words.tables import Table
from pipeline.study.types import StudySpec

#: Growth rates drawn, with their panel titles.
GROWTH_COLUMNS = {
    "controller_growth_rate_1_s": "Controller mode",
    "growth_rate_1_s": "Leading mode (any)",
}


def _pairs(spec: StudySpec) -> list[tuple[str, str]]:
    if spec.maps:
        return [(m.x, m.y) for m in spec.maps]
    numeric = [a for a, v in spec.axes.items() if not isinstance(v[0], str) and len(v) >= 3]
    return list(itertools.combinations(numeric, 2))


def growth_figure(data: StudyData, x: str, y: str, fixed: dict[str, Any], index: int
                  ) -> ReportFigure:  # fmt: skip
    """Growth-rate maps (controller mode, leading mode) over ``x`` × ``y`` at ``fixed``."""
    rows = data.ok
    for name, value in fixed.items():
        rows = rows[rows[name] == value]
    page, fig = new_figure()
    where = point_label(list(fixed), list(fixed.values())) if fixed else ""
    title = f"Linear growth rate over {pretty_name(x)} × {pretty_name(y)}" + (
        f" ({where})" if where else ""
    )
    fig.suptitle(title)
    axes = fig.subplots(1, 2, squeeze=False, sharey=True).flat
    xs = np.sort(rows[x].unique())
    ys = np.sort(rows[y].unique())
    for ax, (column, label) in zip(axes, GROWTH_COLUMNS.items(), strict=True):
        table = rows.pivot_table(index=y, columns=x, values=column, aggfunc="mean")
        grid = table.reindex(index=ys, columns=xs).to_numpy(dtype=float)
        bound = float(np.nanmax(np.abs(grid))) or 1.0
        mesh = ax.pcolormesh(xs, ys, grid, cmap="RdBu_r", vmin=-bound, vmax=bound,
                             shading="nearest")  # fmt: skip
        if np.nanmin(grid) < 0.0 < np.nanmax(grid):
            ax.contour(xs, ys, grid, levels=[0.0], colors=[LINE_COLOUR], linewidths=2)
        fig.colorbar(mesh, ax=ax, label="growth rate [1/s]")
        ax.set_title(label, fontsize="medium")
        ax.set_xlabel(axis_label(x))
    axes[0].set_ylabel(axis_label(y))
    caption = (
        f"Real part of the eigenvalue of the linearized torsional system at steady drilling "
        f"on {xs.size} × {ys.size} points: red grows (steady drilling is unstable, stick-slip "
        "sets in), blue decays; black: zero, the linear stability boundary. Left: the "
        "controller mode (the stick-slip mode); right: the leading mode of any kind (in the "
        "undamped model, slowly growing string modes cross first)."
    )
    return ReportFigure(f"growth-{index}", "growth", title, caption, page)


def stability_pages(data: StudyData, spec: StudySpec) -> tuple[list[tuple[Any, ...]], list[Any]]:
    """Figure sections and table parts of a stability study (as :mod:`study_pages` expects)."""
    makers: list[Any] = []
    for x, y in _pairs(spec):
        others = [a for a in spec.axes if a not in (x, y) and a in data.ok.columns]
        combos = data.ok[others].drop_duplicates().to_dict("records") if others else [{}]
        for combo in combos:
            fixed = {str(k): v for k, v in combo.items()}
            index = len(makers)
            makers.append(lambda x=x, y=y, f=fixed, i=index: growth_figure(data, x, y, f, i))
    intro = (
        "Growth rates of the linearized torsional system at the steady state of every point "
        "(no simulation). The controller mode is the stick-slip mode; its zero contour is the "
        "boundary a simulated map approaches cell by cell."
    )
    figures = [("growth", "Linear stability maps", intro, tuple(makers))]
    return figures, [("critical", "Critical WOB", "", [critical_table(data)])]


def critical_table(data: StudyData) -> Table:
    """Critical WOBs per target speed (and other non-WOB axes), where the points give them."""
    rows = data.ok
    keys = [a for a in data.axes if a != "rock.wob_kn" and a in rows.columns]
    out = []
    if "critical_wob_kn" in rows.columns and keys:
        grouped = rows.groupby(keys, sort=True)[["critical_wob_kn", "critical_wob_any_kn"]]
        for values, group in grouped.first().iterrows():
            values = values if isinstance(values, tuple) else (values,)
            out.append((point_label(keys, list(values)),
                        format_number(group["critical_wob_kn"]),
                        format_number(group["critical_wob_any_kn"])))  # fmt: skip
    return Table(
        "critical-table", "Critical WOB",
        "The WOB at which steady drilling turns unstable: in the controller mode (the "
        "stick-slip boundary) and in any mode; – where no WOB ≥ 0 crosses.",
        ("point", "controller", "any"),
        ("Point", "Controller mode [kN]", "Any mode [kN]"),
        tuple(out[:60]),
    )  # fmt: skip
