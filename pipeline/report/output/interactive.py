"""Interactive maps in the HTML: hover a cell for its run, click it for the run's history.

Each map pair of a grid report gets, under its static figures, a folded block that draws
the same cells with Plotly (plotly.js, a maintained library, instead of hand-written
canvas code): hovering a cell shows its run id, the run's parameters and its key metrics;
clicking it opens the run's time history when the report shows one, else the run's row
under the map. A selector switches the metric.

The page stays usable offline from the results folder: ``plotly.min.js`` (from the
``plotly`` package) is copied next to the report once, and loaded only when a block is
first opened, so a reader who never opens one pays nothing. The data are plain JSON
built here (no Plotly figure objects, which would cost the build seconds): per panel, a
run index per cell, the metric values per cell, and one hover text per run. The PDF keeps
the static figures.
"""

from __future__ import annotations

import json
import shutil
from importlib.util import find_spec
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.report.data.choices import axis_values, map_pairs, plan_panels
from pipeline.report.data.map_grid import MapAxis, cell_table, is_grid, metric_values, tick_label
from pipeline.report.data.regimes import regime_order
from pipeline.report.data.results import StudyData
from pipeline.report.figures.maps import colour_range, map_metrics, wrap_title
from pipeline.report.figures.scales import tick_values
from pipeline.report.figures.style import METRIC_CMAPS, REGIME_COLOURS, UNKNOWN_REGIME_COLOUR
from pipeline.report.words.labels import (
    axis_label,
    format_number,
    point_label,
    pretty_name,
    with_unit,
)

#: The script the blocks load, next to the report.
PLOTLY_JS = "plotly.min.js"
#: Metrics named in every cell's hover text and the clicked run's row (those it has).
HOVER_METRICS = ("stick_slip_severity", "rop_mean_m_h", "rop_std_m_h", "wob_std_kn")
#: Plotly's names for the maps' matplotlib colour maps (the rest take viridis).
_PLOTLY_SCALES = {"viridis": "Viridis", "cividis": "Cividis", "magma": "Magma",
                  "plasma": "Plasma", "inferno": "Inferno"}  # fmt: skip


def plotly_script() -> Path | None:
    """``plotly.min.js`` of the installed ``plotly`` package (None when it is not installed)."""
    spec = find_spec("plotly")
    for folder in (spec.submodule_search_locations or []) if spec else []:
        path = Path(folder) / "package_data" / PLOTLY_JS
        if path.is_file():
            return path
    return None


def copy_plotly(folder: Path) -> bool:
    """Put ``plotly.min.js`` in ``folder`` unless the same file is there; False without it."""
    source = plotly_script()
    if source is None:
        return False
    target = folder / PLOTLY_JS
    if target.is_file() and target.stat().st_size == source.stat().st_size:
        return True
    partial = target.with_name(f".{PLOTLY_JS}.partial")
    shutil.copyfile(source, partial)
    partial.replace(target)  # a reader never sees half a script
    return True


def interactive_maps(data: StudyData, histories: dict[str, str]) -> list[dict[str, Any]]:
    """One block per map pair drawn as cells: its id, title and the JSON its script reads.

    ``histories``: run id → the anchor of that run's time-history figure in the report.
    """
    blocks = []
    for index, (x_name, y_name) in enumerate(map_pairs(data)):
        x = MapAxis(x_name, axis_values(data, x_name))
        y = MapAxis(y_name, axis_values(data, y_name))
        if data.ok.empty or not is_grid(data.summary, x, y):
            continue
        payload = _payload(data, x, y, histories)
        title = f"{pretty_name(x_name)} × {pretty_name(y_name)}"
        text = json.dumps(payload, separators=(",", ":"), allow_nan=False)
        blocks.append({"id": f"imap-{index}", "title": title,
                       "json": text.replace("</", "<\\/")})  # fmt: skip
    return blocks


def _payload(data: StudyData, x: MapAxis, y: MapAxis, histories: dict[str, str]) -> dict[str, Any]:
    plan = plan_panels(data, x.name, y.name)
    metrics = map_metrics(data)
    ok = data.ok.reset_index(drop=True)
    axes = list(data.axes)
    runs = [_hover(row, axes) for _, row in ok.iterrows()]
    ids = ok["run_id"].astype(str).tolist()
    panels = []
    columns = plan.columns or min(3 if len(plan.combos) <= 6 else 4, len(plan.combos))
    for combo in plan.combos:
        sub = plan.subset(ok, combo)
        position = pd.Series(sub.index.to_numpy(dtype=float), index=sub.index)
        cells = cell_table(sub, position, x, y, "first")
        panels.append({
            "title": wrap_title(plan.panel_title(combo), columns).replace("\n", "<br>")
            if plan.multiples
            else "",
            "runs": _grid(cells, integer=True),
            "z": {m: _grid(cell_table(sub, metric_values(sub, m), x, y,
                                      "max" if m == "regime" else "mean")) for m in metrics},
        })  # fmt: skip
    return {
        "x": _axis(x, 12 if columns == 1 else 5),
        "y": _axis(y, 12 if len(panels) <= columns else 8),
        "metrics": [_metric(m, colour_range(data, plan, m)) for m in metrics],
        "panels": panels,
        "columns": columns,
        "ids": ids,
        "hover": runs,
        "histories": {i: histories[i] for i in ids if i in histories},
    }


def _grid(table: np.ndarray, integer: bool = False) -> list[list[Any]]:
    """A cell table as nested lists, None where a cell is empty (JSON has no NaN)."""
    return [[None if not np.isfinite(v) else (int(v) if integer else float(v)) for v in row]
            for row in table]  # fmt: skip


def _axis(axis: MapAxis, max_ticks: int) -> dict[str, Any]:
    """An axis' label, every cell's value (hover), and the cells that get a tick label."""
    picked = tick_values(axis.values, max_ticks)
    return {"label": axis_label(axis.name), "n": len(axis.values), "tickvals": picked,
            "ticktext": [tick_label(axis.values[i]) for i in picked]}  # fmt: skip


def _metric(metric: str, limits: tuple[float, float] | None = None) -> dict[str, Any]:
    if metric == "regime":
        regimes = regime_order()
        n = len(regimes)
        colours = [REGIME_COLOURS.get(r, UNKNOWN_REGIME_COLOUR) for r in regimes]
        # A stepped scale: code k takes colour k over [k/n, (k+1)/n].
        steps = [[edge / n, c] for k, c in enumerate(colours) for edge in (k, k + 1)]
        return {"name": metric, "label": "Regime", "scale": steps, "zmin": -0.5,
                "zmax": n - 0.5, "ticks": regimes}  # fmt: skip
    cmap = METRIC_CMAPS.get(metric, "viridis")
    scale = _PLOTLY_SCALES.get(str(cmap).removesuffix("_r"), "Viridis")
    shown = {"name": metric, "label": axis_label(metric), "scale": scale,
             "reverse": str(cmap).endswith("_r")}  # fmt: skip
    if limits is not None:  # the static map's scale (fitted to the valid runs, widened)
        shown["zmin"], shown["zmax"] = limits
    return shown


def _hover(row: pd.Series, axes: list[str]) -> str:
    """``run abc…<br>WOB = 100 kN, …<br>stick-slip severity 1.2, …``: a run in one text."""
    where = point_label(axes, [row[a] for a in axes])
    numbers = [
        f"{pretty_name(m)}: {with_unit(format_number(row[m], 4), m)}"
        for m in HOVER_METRICS
        if m in row.index and row[m] is not None and not pd.isna(row[m])
    ]
    flags = []
    if "regime" in row.index and isinstance(row["regime"], str):
        flags.append(f"regime {row['regime']}")
    if "valid" in row.index and row["valid"] is not None and not pd.isna(row["valid"]):
        flags.append("valid" if bool(row["valid"]) else "not valid")
    lines = [f"run {row['run_id']}", where, ", ".join(numbers), ", ".join(flags)]
    return "<br>".join(line for line in lines if line)
