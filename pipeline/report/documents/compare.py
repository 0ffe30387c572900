"""``pipeline compare A B``: how two studies that share axes differ, as maps and a table.

Runs of the two studies are matched on the axes they share (same values); every
other parameter may differ (that difference is what is being compared, e.g.
``rock.eps_rad_s`` between ``wob_rpm_map`` and ``stick_slip_map``). Differences are
B − A, drawn on a diverging scale centred on zero.
"""

from __future__ import annotations

import base64
import io
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import TwoSlopeNorm

from pipeline.errors import PipelineError
from pipeline.report.data.map_grid import MapAxis, cell_table
from pipeline.report.data.regimes import regime_codes, worst_regime
from pipeline.report.data.results import StudyData, load_study_data, reference_point
from pipeline.report.figures.scales import robust_range
from pipeline.report.figures.style import RC_PARAMS, new_figure
from pipeline.report.output.html import render_template
from pipeline.report.words.labels import axis_label, format_number, lower_first, pretty_name

#: Metrics compared, in order.
COMPARED = ("stick_slip_severity", "rop_mean_m_h", "rop_std_m_h")
#: Matched points listed at most in the table (largest severity change first).
MAX_ROWS = 40


@dataclass(frozen=True)
class Comparison:
    """Two studies matched on their shared axes."""

    a: StudyData
    b: StudyData
    shared: tuple[str, ...]  #: axes both vary with common values
    matched: pd.DataFrame  #: one row per shared point: axes, ``<metric>_a``, ``_b``, ``_diff``
    differing: dict[str, tuple[Any, Any]]  #: fixed parameters whose values differ (A, B)


def compare_studies(a: StudyData, b: StudyData) -> Comparison:
    """Match ``a`` and ``b`` on their shared axes.

    Raises
    ------
    PipelineError
        If the studies share no axis with common values.
    """
    shared = tuple(
        n for n in a.axes if n in b.axes and set(a.summary[n].dropna()) & set(b.summary[n].dropna())
    )
    if not shared:
        raise PipelineError(
            f"studies {a.name} and {b.name} share no axis with common values "
            f"({a.name}: {', '.join(a.axes) or 'none'}; {b.name}: {', '.join(b.axes) or 'none'})"
        )
    columns = [m for m in (*COMPARED, "regime") if m in a.summary and m in b.summary]

    def side(data: StudyData) -> pd.DataFrame:
        ok = data.ok[[*shared, *columns]]
        numeric = [c for c in columns if c != "regime"]
        agg: dict[str, Any] = {c: "mean" for c in numeric}
        if "regime" in columns:
            agg["regime"] = worst_regime
        return ok.groupby(list(shared), as_index=False).agg(agg)

    matched = side(a).merge(side(b), on=list(shared), suffixes=("_a", "_b"))
    for m in columns:
        if m != "regime":
            matched[f"{m}_diff"] = matched[f"{m}_b"] - matched[f"{m}_a"]

    # Whole state points: a parameter a study does not set stood at its default, as the
    # ``params`` view of ``pipeline query`` resolves it (so 120 kN set and unset agree);
    # one a study varies has no single value (None).
    def state(data: StudyData, name: str) -> Any:
        return None if name in data.axes else data.fixed.get(name, defaults.get(name))

    defaults = reference_point()
    differing = {
        p: (state(a, p), state(b, p))
        for p in sorted(set(a.fixed) | set(b.fixed))
        if p not in shared and state(a, p) != state(b, p)
    }
    return Comparison(a, b, shared, matched, differing)


def _png(figure: Any) -> tuple[str, int, int]:
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    width, height = canvas.get_width_height()
    return base64.b64encode(buffer.getvalue()).decode("ascii"), width, height


def _difference_map(c: Comparison, metric: str) -> dict[str, Any]:
    named = [(x, y) for x, y in (*c.a.maps, *c.b.maps) if x in c.shared and y in c.shared]
    x_name, y_name = named[0] if named else (c.shared[0], c.shared[1])
    frame = c.matched
    x = MapAxis(x_name, sorted(frame[x_name].unique().tolist()))
    y = MapAxis(y_name, sorted(frame[y_name].unique().tolist()))
    if metric == "regime":
        values = (regime_codes(frame["regime_b"]) - regime_codes(frame["regime_a"])).astype(float)
        label = "Regime change (steps along the regime order, B − A)"
    else:
        values = frame[f"{metric}_diff"].astype(float)
        label = f"{pretty_name(metric)}: B − A [{axis_label(metric).rsplit('[', 1)[-1]}"
    z = cell_table(frame, values, x, y, "mean")
    fig, body = new_figure()
    title = f"{pretty_name(metric)}: {c.b.name} − {c.a.name}"
    body.suptitle(title)
    ax = body.subplots()
    finite = z[np.isfinite(z)]
    lo, hi, clipped = robust_range(finite) if finite.size else (-1.0, 1.0, "neither")
    bound = max(abs(lo), abs(hi)) or 1.0
    norm = TwoSlopeNorm(0.0, -(bound or 1.0), bound or 1.0)
    ax.pcolormesh(x.edges(), y.edges(), np.ma.masked_invalid(z), cmap="RdBu_r", norm=norm)
    x.style(ax, "x", 12)
    y.style(ax, "y", 12)
    xe, ye = x.edges(), y.edges()
    ax.set_xlim(float(xe[0]), float(xe[-1]))
    ax.set_ylim(float(ye[0]), float(ye[-1]))
    body.colorbar(ScalarMappable(norm, "RdBu_r"), ax=ax, label=label, extend=clipped)
    fig.set_layout_engine("constrained")
    png, width, height = _png(fig)
    caption = (
        f"Cells: the {len(frame)} points both studies ran; red where {c.b.name} is higher. "
        f"Largest change {format_number(float(finite.max()), 3)}, smallest "
        f"{format_number(float(finite.min()), 3)}, mean {format_number(float(finite.mean()), 3)}"
        + (
            "; the colour scale ignores the few cells far outside the rest."
            if clipped != "neither"
            else "."
        )
        if finite.size
        else "No matched point has both values."
    )
    return {"title": title, "png": png, "width": width, "height": height, "caption": caption}


def _summary_rows(c: Comparison) -> list[list[str]]:
    rows = []
    for m in COMPARED:
        if f"{m}_diff" not in c.matched:
            continue
        d = c.matched[f"{m}_diff"].astype(float)
        rows.append(
            [pretty_name(m), format_number(float(c.matched[f"{m}_a"].mean())),
             format_number(float(c.matched[f"{m}_b"].mean())), format_number(float(d.mean())),
             format_number(float(d.min())), format_number(float(d.max()))]
        )  # fmt: skip
    if "regime_a" in c.matched:
        changed = int((c.matched["regime_a"] != c.matched["regime_b"]).sum())
        rows.append(["Regime changed", "–", "–", f"{changed} of {len(c.matched)} points", "", ""])
    return rows


def write_comparison(a_dir: Path, b_dir: Path, out: Path) -> Path:
    """Write the comparison page of the studies in ``a_dir`` and ``b_dir`` to ``out``."""
    with matplotlib.rc_context(RC_PARAMS):  # type: ignore[arg-type]
        c = compare_studies(load_study_data(a_dir), load_study_data(b_dir))
        metrics = [m for m in (*COMPARED, "regime") if f"{m}_a" in c.matched]
        figures = [_difference_map(c, m) for m in metrics] if len(c.shared) >= 2 else []
    key = "stick_slip_severity_diff" if "stick_slip_severity_diff" in c.matched else None
    matched = c.matched.reindex(
        c.matched[key].abs().sort_values(ascending=False).index if key else c.matched.index
    ).head(MAX_ROWS)
    point_columns = [*c.shared, *(col for col in matched.columns if col not in c.shared)]
    rows = [
        [v if isinstance(v, str) else format_number(v) for v in matched.loc[i, point_columns]]
        for i in matched.index
    ]
    render_template(
        "compare.html.j2",
        out,
        a=c.a.name,
        b=c.b.name,
        shared=", ".join(pretty_name(s) for s in c.shared),
        differing=[
            (k, format_number(va), format_number(vb)) for k, (va, vb) in c.differing.items()
        ],
        summary=_summary_rows(c),
        figures=figures,
        header=[axis_label(col) if "." in col else col for col in point_columns],
        rows=rows,
        n_matched=len(c.matched),
        no_maps="" if figures else (
            f"They share one axis ({lower_first(pretty_name(c.shared[0]))}), so there is no map."
        ),
        built=datetime.now().astimezone().isoformat(timespec="seconds"),
    )  # fmt: skip
    return out
