"""The linear stability boundary over the simulated cells, and how many cells agree with it.

The caller (:func:`pipeline.api.build_report`) computes the controller mode's
growth rate on a fine grid over each map and at every finished run (see
:mod:`pipeline.execution.linear_maps`); this module only draws and counts. A
finished run is *oscillating* when its regime is not ``smooth``. Each run falls
in one class:

- ``unstable, oscillates`` and ``stable, smooth``: the run agrees with the
  linear analysis;
- ``stable, oscillates``: *bistable* — steady drilling is linearly stable there,
  but the run (started far from it) landed on a coexisting stick-slip cycle;
- ``unstable, smooth``: disagrees (typically a slowly growing mode next to the
  boundary, not grown within the run);
- ``unsettled``: the run's window had not settled (the ``settled`` column), so
  its regime is not counted.

A run started at steady drilling (``simulation.start = steady``: the steady state
the linearization is taken at, plus a kick of ``simulation.start_kick`` of the
target speed) with a ``utr`` is judged in the classes of Aarsnes & van de Wouw's
maps, on its settled window: *oscillates* (stick-slip) when UTR ≥ 0.95 or its bit's
lowest speed falls inside the RGD law's stick band (below
``bit.rgd_angular_speed_rad_s``, where the regularized torques hold the bit at a
creep that their set-valued law would have stopped), *smooth* when UTR < 0.1, and
``neither`` in between (not counted: a weak cycle or the delayed axial mode's
vibration driving the torsion, which the torsional linearization does not
describe, docs/validation.md).
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from pipeline.report.data.results import StudyData
from pipeline.report.figures.style import (
    BLUE,
    FAILED_COLOUR,
    LINE_COLOUR,
    REDDISH_PURPLE,
    SHADE_COLOUR,
    VERMILION,
    ReportFigure,
    new_figure,
)
from pipeline.report.words.boundary_shift import boundary_shift_sentences
from pipeline.report.words.labels import axis_label, point_label, pretty_name

#: Cell classes, in the order the report lists them.
CLASSES = ("unstable, oscillates", "stable, smooth", "stable, oscillates", "unstable, smooth",
           "neither", "unsettled")  # fmt: skip
_STYLE: dict[str, dict[str, Any]] = {
    "unstable, oscillates": {"marker": "o", "color": VERMILION},
    "stable, smooth": {"marker": "o", "color": BLUE},
    "stable, oscillates": {"marker": "D", "color": REDDISH_PURPLE},
    "unstable, smooth": {"marker": "X", "color": "black"},
    "neither": {"marker": "s", "color": "white"},
    "unsettled": {"marker": "s", "color": FAILED_COLOUR},
}


#: Their maps' classes: stick-slip at UTR ≥ this, stable below :data:`STABLE_UTR`.
STICK_SLIP_UTR, STABLE_UTR = 0.95, 0.1


def _started_steady(data: StudyData, ok: pd.DataFrame) -> list[bool]:
    """Per run: started at steady drilling (``simulation.start``: its column, or the study's)."""
    if "simulation.start" in ok.columns:
        return [value == "steady" for value in ok["simulation.start"]]
    return [data.fixed.get("simulation.start") == "steady"] * len(ok)


def _column(data: StudyData, ok: pd.DataFrame, name: str, default: float) -> list[float]:
    if name in ok.columns:
        values = [float(v) if v is not None else math.nan for v in ok[name]]
        return [v if math.isfinite(v) else default for v in values]
    return [float(data.fixed.get(name, default))] * len(ok)


def utr_class(utr: float, target_rad_s: float, stick_band_rad_s: float) -> str:
    """``oscillates`` (stick-slip), ``smooth`` (stable) or ``neither`` by the UTR (see above)."""
    if utr >= STICK_SLIP_UTR or target_rad_s * (1.0 - utr) < stick_band_rad_s:
        return "oscillates"
    return "smooth" if utr < STABLE_UTR else "neither"


def classify(data: StudyData, cells: dict[str, float]) -> pd.Series:
    """The class of every finished run with a linear growth rate, indexed by run id."""
    ok = data.ok
    ok = ok[ok["run_id"].astype(str).isin(cells)]
    settled = ok["settled"] if "settled" in ok.columns else pd.Series(True, index=ok.index)
    regimes = ok["regime"].tolist() if "regime" in ok.columns else [None] * len(ok)
    utrs = ok["utr"].tolist() if "utr" in ok.columns else [math.nan] * len(ok)
    steady = _started_steady(data, ok)
    targets = [rpm * math.pi / 30.0 for rpm in _column(data, ok, "top_drive.target_rpm", 0.0)]
    bands = _column(data, ok, "bit.rgd_angular_speed_rad_s", 0.1)
    labels = {}
    rows = zip(ok["run_id"].astype(str), settled, regimes, utrs, steady, targets, bands,
               strict=True)  # fmt: skip
    for run_id, is_settled, regime, utr, kicked, target, band in rows:
        if is_settled is False or (isinstance(is_settled, np.bool_) and not is_settled):
            labels[run_id] = "unsettled"
            continue
        unstable = cells[run_id] > 0.0
        if kicked and utr is not None and math.isfinite(utr):
            judged = utr_class(float(utr), target, band)
            if judged == "neither":
                labels[run_id] = "neither"
                continue
            oscillates = judged == "oscillates"
        else:
            oscillates = regime not in ("smooth", None)
        side = "unstable" if unstable else "stable"
        labels[run_id] = f"{side}, {'oscillates' if oscillates else 'smooth'}"
    return pd.Series(labels, dtype=object)


def agreement_counts(data: StudyData, cells: dict[str, float]) -> dict[str, int]:
    """How many finished runs fall in each of :data:`CLASSES`."""
    counted = Counter(classify(data, cells).tolist())
    return {name: int(counted.get(name, 0)) for name in CLASSES}


def agreement_text(counts: dict[str, int], *, kicked: bool = False) -> str:
    """One sentence with the counts (``kicked``: the runs started at steady drilling, and
    the sentence states the rule that classifies them)."""
    judged = sum(v for k, v in counts.items() if k not in ("unsettled", "neither"))
    agree = counts["unstable, oscillates"] + counts["stable, smooth"]
    share = f" ({100.0 * agree / judged:.0f} %)" if judged else ""
    rule = (
        "The runs start at steady drilling with a small kick and are judged in Aarsnes & van "
        f"de Wouw's classes on their settled windows: stick-slip (UTR ≥ {STICK_SLIP_UTR:g}, "
        "or the bit's lowest speed inside the RGD law's stick band) oscillates, stable "
        f"(UTR < {STABLE_UTR:g}) is smooth, and the {counts['neither']} runs in between "
        "(neither) are not counted. "
        if kicked
        else ""
    )
    return rule + (
        f"Of {judged} settled finished runs without excitation, {agree}{share} agree with the "
        f"linear analysis ({counts['unstable, oscillates']} on the unstable side oscillate, "
        f"{counts['stable, smooth']} on the stable side are smooth); "
        f"{counts['stable, oscillates']} are bistable (stable steady state, yet the run "
        f"oscillates: it landed on a coexisting stick-slip cycle); "
        f"{counts['unstable, smooth']} are smooth on the unstable side; "
        f"{counts['unsettled']} more had not settled and are not counted."
    )


def boundary_figure(data: StudyData, entry: dict[str, Any], index: int) -> ReportFigure:
    """Cells of one map panel by class, over the linear boundary (zero growth contour)."""
    linear = data.linear or {}
    x, y, fixed = entry["x"], entry["y"], entry["fixed"]
    xs, ys = np.asarray(entry["x_values"]), np.asarray(entry["y_values"])
    growth = np.asarray(entry["growth"])
    page, fig = new_figure()
    where = point_label(list(fixed), list(fixed.values())) if fixed else ""
    title = f"Linear boundary over {pretty_name(x)} × {pretty_name(y)}" + (
        f" ({where})" if where else ""
    )
    fig.suptitle(title)
    ax = fig.subplots()
    ax.contourf(xs, ys, (growth > 0).astype(float), levels=[0.5, 1.5], colors=[SHADE_COLOUR])
    if np.nanmin(growth) < 0.0 < np.nanmax(growth):
        ax.contour(xs, ys, growth, levels=[0.0], colors=[LINE_COLOUR], linewidths=2)
    reference = np.asarray(entry.get("reference_growth", []))
    drew_reference = bool(reference.size and np.nanmin(reference) < 0.0 < np.nanmax(reference))
    if drew_reference:
        ax.contour(xs, ys, reference, levels=[0.0], colors=[LINE_COLOUR], linewidths=1.5,
                   linestyles="dashed")  # fmt: skip
        ax.plot([], [], color=LINE_COLOUR, linestyle="dashed", label="uniform reference string")
    rows = data.ok
    for name, value in fixed.items():
        rows = rows[rows[name] == value]
    labels = classify(data, linear.get("cells", {}))
    rows = rows[rows["run_id"].astype(str).isin(labels.index)]
    panel = labels.loc[rows["run_id"].astype(str)]
    for name in CLASSES:
        chosen = rows[(panel == name).to_numpy()]
        if len(chosen):
            # Not clipped: the runs on the map's edges are whole markers, not halves.
            ax.scatter(chosen[x], chosen[y], s=36, edgecolors="black", linewidths=0.5,
                       label=f"{name} ({len(chosen)})", clip_on=False, zorder=4,
                       **_STYLE[name])  # fmt: skip
    ax.set_xlabel(axis_label(x))
    ax.set_ylabel(axis_label(y))
    ax.set_xscale(entry.get("x_scale", "linear"))
    ax.set_yscale(entry.get("y_scale", "linear"))
    ax.set_xlim(xs[0], xs[-1])
    ax.set_ylim(ys[0], ys[-1])
    handles, names = ax.get_legend_handles_labels()
    handles.insert(0, Patch(facecolor=SHADE_COLOUR, label="linearly unstable (growth > 0)"))
    names.insert(0, "linearly unstable (growth > 0)")
    if np.nanmin(growth) < 0.0 < np.nanmax(growth):
        handles.insert(1, Line2D([], [], color=LINE_COLOUR, linewidth=2))
        names.insert(1, "linear boundary")
    # Below the panel, where it hides neither the title nor the runs.
    fig.legend(handles, names, loc="outside lower center", ncols=min(len(names), 4),
               title="shading, lines and simulated cells")  # fmt: skip
    counts = Counter(panel.tolist())
    caption = (
        "Grey: where steady drilling is linearly unstable in the controller mode (growth rate "
        f"> 0 on a {xs.size} × {ys.size} grid, geometric along log axes); black line: the "
        "boundary. Markers: the "
        "simulated runs of this panel by class: "
        + ", ".join(f"{k} {counts.get(k, 0)}" for k in CLASSES)
        + ". Bistable cells lie on the stable side yet oscillate."
        + (" Dashed: the same boundary for the reference study's uniform string in air "
           "(3 000 m of 5\" pipe, its BHA as the bit's mass)." if drew_reference else "")
    )  # fmt: skip
    return ReportFigure(f"linear-{index}", "linear", title, caption, page)


def linear_section_parts(data: StudyData) -> tuple[str, list[dict[str, Any]]]:
    """The section's opening paragraph and its boundary entries (empty when there are none)."""
    linear = data.linear
    if not linear or not linear.get("boundaries"):
        return "", []
    counts = agreement_counts(data, linear.get("cells", {}))
    kicked = any(_started_steady(data, data.ok))
    intro = (
        "The controller mode's linear stability boundary (the torsional eigenproblem at steady "
        "drilling, computed without simulating) drawn over the simulated runs. "
        + agreement_text(counts, kicked=kicked)
    )
    shifts = boundary_shift_sentences(data)
    if shifts:
        intro += " " + " ".join(shifts)
    if linear.get("left_out"):
        intro += (
            " Panels with axial excitation have no steady state and are left out: "
            + "; ".join(linear["left_out"])
            + "."
        )
    return intro, list(linear["boundaries"])
