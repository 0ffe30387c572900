"""Checks on what the report's figures show a reader (issue 29), each on a study built to
look like the one whose report had the fault:

- a colour scale spans at least ``MIN_SPAN_SHARE`` of the mean (``freq_sweep``'s mean ROP
  map spanned 17.3–17.5 m/h: a 1 % difference read as a hot spot), and a metric with one
  value in every run gets no map;
- iso-severity lines are drawn only where the field is smooth (noise made them zigzag
  across rows and close a loop round one cell);
- axes fit the valid runs, the runs in doubt beyond them marked at the edge (bit-bouncing
  runs at 22.5 m/h stretched the trade-off's ROP axis);
- the axial mode just past the frequency axis' end is marked;
- ``controllers``: panels in the study file's order, every zip row on a map, titles that do
  not overlap (rendered, text boxes compared), sweeps split so each figure has one
  factor's lines, the linear boundary's legend beside its title, its grey region named;
- booleans in labels read true/false.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import QuadMesh
from matplotlib.contour import ContourSet
from matplotlib.lines import Line2D

from pipeline.report.data.choices import plan_panels, sweep_slices
from pipeline.report.data.results import StudyData
from pipeline.report.figures.maps import map_figure, map_metrics, smooth_cells
from pipeline.report.figures.scales import MIN_SPAN_SHARE
from pipeline.report.figures.sweeps import sweep_figure
from pipeline.report.figures.tradeoff import tradeoff_figure
from pipeline.report.words.labels import point_label

FREQ, AMP = "excitation.frequency_rad_s", "excitation.amplitude_kn"
WOB, RPM, EPS = "rock.wob_kn", "top_drive.target_rpm", "rock.eps_rad_s"
CONTROLLER = "top_drive.controller"


def _data(summary: pd.DataFrame, axes: dict[str, tuple[Any, ...]], **extra: Any) -> StudyData:
    return StudyData(
        name="t", directory=Path("."), description="", summary=summary, manifest={},
        provenance={}, axes=axes, fixed={}, maps=(), study_text="", has_timeseries=False,
        **extra,
    )  # fmt: skip


def _freq_sweep(noisy: bool = True) -> StudyData:
    """30 frequencies × 4 amplitudes as ``freq_sweep``: ROP 17.34–17.51 m/h where valid,
    22.5 m/h where the bit bounced (high frequency and amplitude, not valid); severity
    noisy along frequency (or a smooth ramp); the ROP spread equal in every run."""
    rng = np.random.default_rng(7)
    freqs = tuple(np.round(np.linspace(0.05, 1.5, 30), 4).tolist())
    amps = (0.0, 10.0, 25.0, 40.0)
    rows = []
    for (i, f), (j, a) in itertools.product(enumerate(freqs), enumerate(amps)):
        bounce = f > 1.1 and a >= 25
        severity = 0.9 + 0.01 * a + (0.12 * rng.standard_normal() if noisy and a else 0.0)
        if not noisy:
            severity = 0.8 + 0.02 * i + 0.05 * j
        rows.append({
            "run_id": f"r{i:02d}{j}", "status": "ok", FREQ: f, AMP: a,
            "rop_mean_m_h": 22.5 if bounce else 17.34 + 0.17 * (f > 1.0 and a > 0) * f / 1.5,
            "rop_std_m_h": 3.2, "stick_slip_severity": severity, "regime": "oscillating",
            "valid": not bounce, "bit_bounce": bounce, "stalled": False, "settled": True,
        })  # fmt: skip
    frame = pd.DataFrame(rows)
    return _data(frame, {FREQ: freqs, AMP: amps}, natural_frequencies={"axial": (1.71,)})


def _mesh(figure: Any) -> QuadMesh:
    meshes = [c for ax in figure.body.axes for c in ax.collections if isinstance(c, QuadMesh)]
    assert meshes
    return meshes[0]


def test_colour_scale_spans_a_stated_share_of_the_mean() -> None:
    """Valid ROPs 17.34–17.51 m/h (a 1 % spread): the colour scale spans at least
    MIN_SPAN_SHARE of the mean, and the caption says it was widened."""
    data = _freq_sweep()
    figure = map_figure(data, FREQ, AMP, 0, "rop_mean_m_h")
    norm = _mesh(figure).norm
    valid = data.summary[data.summary["valid"]]["rop_mean_m_h"]
    assert float(norm.vmax) - float(norm.vmin) >= MIN_SPAN_SHARE * valid.mean() - 1e-9
    assert "widened" in figure.caption


def test_a_metric_equal_in_every_run_gets_no_map() -> None:
    """The ROP spread is 3.2 m/h in every run: no map of it (one colour on a scale that
    pretends it varies)."""
    data = _freq_sweep()
    assert "rop_std_m_h" not in map_metrics(data)
    assert "stick_slip_severity" in map_metrics(data)


def _contour_paths(figure: Any) -> int:
    sets = [c for ax in figure.body.axes for c in ax.get_children() if isinstance(c, ContourSet)]
    return sum(len(p.vertices) for c in sets for p in c.get_paths() if len(p.vertices))


def test_iso_lines_only_where_the_field_is_smooth() -> None:
    """A severity noisy along frequency gets no iso-severity line (they zigzagged across
    rows and closed a loop round one cell); a smooth ramp over the same grid does."""
    noisy = map_figure(_freq_sweep(noisy=True), FREQ, AMP, 0, "stick_slip_severity")
    assert _contour_paths(noisy) == 0
    assert "No iso-severity lines" in noisy.caption
    smooth = map_figure(_freq_sweep(noisy=False), FREQ, AMP, 0, "stick_slip_severity")
    assert _contour_paths(smooth) > 0


def test_smooth_cells_drop_one_hot_cell_and_keep_a_ramp() -> None:
    """A 6 × 8 ramp is smooth everywhere; the same ramp with one cell raised by a contour
    step has that cell rough."""
    z = np.add.outer(np.arange(6.0), np.arange(8.0)) * 0.1
    assert smooth_cells(z, [0.2, 0.4, 0.6]).all()
    z[3, 4] += 0.2
    assert not smooth_cells(z, [0.2, 0.4, 0.6])[3, 4]


def _edge_markers(ax: Axes) -> list[Line2D]:
    return [line for line in ax.get_lines() if not line.get_clip_on()]


def test_trade_off_axes_fit_the_valid_runs() -> None:
    """Runs in doubt at 22.5 m/h: the ROP axis ends near the valid runs (17.3–17.5 m/h,
    widened to MIN_SPAN_SHARE of their mean), not at 22.5; the runs beyond are marked at
    the top edge."""
    figure = tradeoff_figure(_freq_sweep())
    (ax,) = [a for a in figure.body.axes if a.get_ylabel()]
    low, high = ax.get_ylim()
    assert high < 19.0
    assert high - low >= MIN_SPAN_SHARE * 17.4
    assert _edge_markers(ax)
    assert "marked by a triangle" in figure.caption


def test_sweep_axes_fit_the_valid_runs_and_mark_the_axial_mode() -> None:
    """The mean ROP panel ends below 19 m/h with markers at its top edge for the runs in
    doubt; every panel shows the axial mode at 1.71 rad/s, just past the last run."""
    figure = sweep_figure(_freq_sweep(), FREQ, 0)
    panels = {ax.get_ylabel(): ax for ax in figure.body.axes if ax.get_visible()}
    rop = panels["Mean ROP [m/h]"]
    assert rop.get_ylim()[1] < 19.0
    assert _edge_markers(rop)
    for ax in panels.values():
        marks = [ln for ln in ax.get_lines() if ln.get_label().startswith("axial mode 1")]
        assert marks and ax.get_xlim()[1] > 1.71


def test_maps_mark_the_axial_mode_past_the_axis_end() -> None:
    figure = map_figure(_freq_sweep(), FREQ, AMP, 0, "stick_slip_severity")
    (ax, *_) = [a for a in figure.body.axes if a.get_xlabel()]
    assert [ln for ln in ax.get_lines() if ln.get_label().startswith("axial mode 1")]
    assert ax.get_xlim()[1] > 1.71


def _controllers() -> StudyData:
    """ε (2, 0.5) × WOB (4) × speed (4), zipped with controller [pi, impedance, softspeed,
    pi] and amplitude [0, 0, 0, 25] as ``studies/controllers.yaml``."""
    eps, wobs, rpms = (2.0, 0.5), (60.0, 100.0, 140.0, 180.0), (40.0, 80.0, 120.0, 160.0)
    zipped = [("pi", 0.0), ("impedance", 0.0), ("softspeed", 0.0), ("pi", 25.0)]
    rows = []
    for n, (e, w, r, (c, a)) in enumerate(itertools.product(eps, wobs, rpms, zipped)):
        rows.append({
            "run_id": f"r{n:03d}", "status": "ok", EPS: e, WOB: w, RPM: r, CONTROLLER: c,
            AMP: a, "stick_slip_severity": 0.5 + w / 200 - r / 400 + 0.1 * len(c),
            "rop_mean_m_h": 10 + r / 20 + w / 50, "rop_std_m_h": w / 100 + r / 200,
            "regime": "stick-slip" if w > r else "smooth", "valid": True, "stalled": False,
        })  # fmt: skip
    # As the study file's axes are stored: each zipped axis' distinct values.
    axes = {EPS: eps, WOB: wobs, RPM: rpms, CONTROLLER: ("pi", "impedance", "softspeed"),
            AMP: (0.0, 25.0)}  # fmt: skip
    return _data(pd.DataFrame(rows), axes)


def test_map_panels_follow_the_study_file_and_hold_every_zip_row() -> None:
    """Panels: ε in the study's order (2 then 0.5), then the zip's rows in its order (the
    reference PI first, the PI with excitation last): 8 panels, two rows of four."""
    plan = plan_panels(_controllers(), RPM, WOB)
    assert plan.multiples == (EPS, CONTROLLER, AMP)
    assert plan.fixed == {}
    assert plan.combos[:4] == (
        (2.0, "pi", 0.0), (2.0, "impedance", 0.0), (2.0, "softspeed", 0.0), (2.0, "pi", 25.0)
    )  # fmt: skip
    assert len(plan.combos) == 8 and plan.columns == 4


def _overlaps(boxes: list[Any]) -> list[tuple[int, int]]:
    return [(i, j) for i, j in itertools.combinations(range(len(boxes)), 2)
            if boxes[i].overlaps(boxes[j])]  # fmt: skip


def test_panel_titles_do_not_overlap_when_rendered() -> None:
    """Every panel title and the figure's title, as drawn: no two text boxes overlap (the
    titles ran into each other: "…= impedaε=ce0.5…")."""
    figure = map_figure(_controllers(), RPM, WOB, 0, "stick_slip_severity")
    renderer = FigureCanvasAgg(figure.figure).get_renderer()
    figure.figure.draw(renderer)
    texts = [ax.title for ax in figure.body.axes if ax.get_visible() and ax.get_title()]
    assert len(texts) >= 6  # 8 here, 6 before the zip was one factor
    boxes = [t.get_window_extent(renderer) for t in [*texts, figure.body._suptitle]]
    assert _overlaps(boxes) == []


def test_sweeps_are_split_so_each_has_one_factors_lines() -> None:
    """Sweeps over speed: one figure per ε, WOB held nearest the reference, the lines the
    four controller variants (not eight lines mixing ε, WOB and controller)."""
    data = _controllers()
    slices = sweep_slices(data, RPM)
    assert [s[EPS] for s in slices] == [2.0, 0.5]
    assert all(set(s) == {EPS, WOB} for s in slices)
    figure = sweep_figure(data, RPM, 0, slices[0])
    labels = figure.body.axes[0].get_legend_handles_labels()[1]
    assert len(labels) == 4
    assert all("ε" not in label for label in labels)
    # In the study file's order, the reference PI first (they were alphabetical).
    assert [label.split("= ")[1].split(",")[0] for label in labels] == [
        "pi", "impedance", "softspeed", "pi"
    ]  # fmt: skip
    assert "ε = 2" in figure.title


def test_booleans_in_point_labels_read_true_or_false() -> None:
    label = point_label(["bit.contact_flag", "x"], [np.bool_(True), False])
    assert "1" not in label and "0" not in label
    assert "true" in label and "false" in label


@pytest.mark.parametrize("value", [True, np.bool_(False)])
def test_a_boolean_is_never_a_number(value: Any) -> None:
    assert point_label(["k"], [value]).split("= ")[1] in ("true", "false")


def test_linear_boundary_legend_names_the_grey_region_and_hides_no_title() -> None:
    """The linear-boundary figure: its legend names the grey unstable region, lies clear of
    the figure's title and of the panel (it hid the title), and the runs on the map's edges
    are whole markers (they were half clipped)."""
    from pipeline.report.figures.boundaries import boundary_figure

    data = _controllers()
    panel = data.summary[(data.summary[EPS] == 2.0) & (data.summary[AMP] == 0.0)]
    panel = panel[panel[CONTROLLER] == "pi"]
    xs, ys = np.linspace(40, 160, 25), np.linspace(60, 180, 25)
    growth = np.subtract.outer(ys, xs)  # unstable where WOB > speed
    cells = {str(r["run_id"]): float(r[WOB] - r[RPM]) for _, r in panel.iterrows()}
    data = _data(data.summary, data.axes, linear={"cells": cells})
    entry = {"x": RPM, "y": WOB, "fixed": {EPS: 2.0, CONTROLLER: "pi", AMP: 0.0},
             "x_values": xs.tolist(), "y_values": ys.tolist(),
             "growth": growth.tolist()}  # fmt: skip
    figure = boundary_figure(data, entry, 0)
    renderer = FigureCanvasAgg(figure.figure).get_renderer()
    figure.figure.draw(renderer)
    (legend,) = figure.body.legends
    texts = [t.get_text() for t in legend.get_texts()]
    assert any("unstable" in t and "growth" in t for t in texts)
    box = legend.get_window_extent(renderer)
    assert not box.overlaps(figure.body._suptitle.get_window_extent(renderer))
    (ax,) = figure.body.axes
    assert not box.overlaps(ax.get_window_extent(renderer))
    scatters = [c for c in ax.collections if c.get_label().startswith(("unstable", "stable"))]
    assert scatters and not any(c.get_clip_on() for c in scatters)


def test_interactive_map_data_hold_every_finished_run_once(tmp_path: Path) -> None:
    """The interactive map's JSON: each finished run of the panel in exactly one cell, at
    its own axis values, its hover text naming it; failed runs in none."""
    import json

    from pipeline.report.output.interactive import interactive_maps

    data = _controllers()
    data = StudyData(**{**data.__dict__, "maps": ((RPM, WOB),)})
    (block,) = interactive_maps(data, {"r000": "history-0"})
    payload = json.loads(block["json"].replace("<\\/", "</"))
    assert len(payload["panels"]) == 8
    seen = []
    wobs, rpms = sorted(data.summary[WOB].unique()), sorted(data.summary[RPM].unique())
    for panel in payload["panels"]:
        for iy, row in enumerate(panel["runs"]):
            for ix, index in enumerate(row):
                run = data.summary.iloc[index]
                assert (run[RPM], run[WOB]) == (rpms[ix], wobs[iy])
                assert payload["hover"][index].startswith(f"run {run['run_id']}")
                seen.append(index)
    assert sorted(seen) == list(range(len(data.summary)))
    assert payload["histories"] == {"r000": "history-0"}
