"""The figure family: one style, one label table, one history drawing for every caller."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib.patches import Rectangle

from pipeline.report.figures import histories
from pipeline.report.figures.style import PNG_DPI, new_figure, save_png
from pipeline.report.words.labels import axis_label

REPORT = Path(__file__).resolve().parents[1] / "pipeline" / "report"


def _series(duration_s: float = 60.0) -> dict[str, np.ndarray]:
    t = np.linspace(0.0, duration_s, 601)
    return {
        "t_s": t,
        "top_rpm": 100.0 + 5.0 * np.sin(t),
        "bit_rpm": 100.0 + 80.0 * np.sin(0.3 * t),
        "torque_top_knm": 6.0 + np.sin(t),
        "tob_knm": 5.0 + np.cos(t),
        "wob_kn": 120.0 + 0.0 * t,
        "rop_m_h": 17.0 + np.sin(t),
    }


def _shaded_spans(ax: object) -> list[tuple[float, float]]:
    """(start, end) in data x of the vertical spans (axvspan: Rectangle in axes-y)."""
    spans = []
    for patch in ax.patches:  # type: ignore[attr-defined]
        assert isinstance(patch, Rectangle)
        spans.append((float(patch.get_x()), float(patch.get_x() + patch.get_width())))
    return spans


def test_history_shades_the_start_up_and_draws_the_target_speed() -> None:
    """Window start 20 s, target 100 RPM: one grey span [0, 20] on every panel, a line at 100."""
    fig, body = new_figure()
    axes = histories.draw_history(body, _series(), window_start_s=20.0, target_rpm=100.0)
    assert len(axes) == len(histories.HISTORY_PANELS)
    for ax in axes:
        assert _shaded_spans(ax) == [(0.0, 20.0)]
    flat = [
        line for line in axes[0].get_lines() if np.ptp(np.asarray(line.get_ydata(), float)) == 0
    ]
    assert [float(line.get_ydata()[0]) for line in flat] == [100.0]  # type: ignore[index]
    assert axes[-1].get_xlabel() == axis_label("t_s") == "Time [s]"
    assert axes[0].get_xlim() == (0.0, 60.0)


def test_no_window_no_shade() -> None:
    """Window start 0: nothing is left out, so nothing is shaded."""
    fig, body = new_figure()
    axes = histories.draw_history(body, _series(), window_start_s=0.0)
    assert all(_shaded_spans(ax) == [] for ax in axes)


def test_run_figure_is_the_report_history_drawing(tmp_path: Path) -> None:
    """``simulate --plot`` and the report's history pages have the same panels and labels."""
    fig = histories.run_figure(_series(), "title", window_start_s=10.0, target_rpm=100.0)
    labels = [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel()]
    assert labels == [label for label, _ in histories.HISTORY_PANELS]
    path = save_png(fig, tmp_path / "run.png")
    from PIL import Image

    with Image.open(path) as image:
        assert image.size[0] == pytest.approx(10.0 * PNG_DPI, abs=2)


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [
        node
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and (getattr(node.func, "attr", None) == name or getattr(node.func, "id", None) == name)
    ]


@pytest.mark.parametrize(
    "path", sorted(REPORT.rglob("*.py")), ids=lambda p: str(p.relative_to(REPORT))
)
def test_only_style_picks_backend_dpi_and_figure_size(path: Path) -> None:
    """``matplotlib.use``, ``dpi=`` and ``Figure(figsize=…)`` appear in style.py alone."""
    if path.name == "style.py":
        return
    tree = ast.parse(path.read_text(encoding="utf-8"))
    assert not _calls(tree, "use"), f"{path.name} selects a backend"
    keywords = {
        kw.arg for call in ast.walk(tree) if isinstance(call, ast.Call) for kw in call.keywords
    }
    assert "dpi" not in keywords, f"{path.name} sets its own DPI"
    assert not _calls(tree, "Figure"), f"{path.name} makes its own Figure"


@pytest.mark.slow
def test_every_report_rebuilds_the_study_index(tmp_path: Path) -> None:
    """`pipeline report` writes results/index.html: each study of studies/ with its state and
    counts, a link to every report that exists, and none to a study not yet reported."""
    from pipeline.cli import main as cli_main
    from tests.test_report import make_study

    results = tmp_path / "results"
    make_study(results, "fixture")
    make_study(results, "other")
    assert cli_main(["report", "fixture", "--results", str(results)]) == 0
    html = (results / "index.html").read_text(encoding="utf-8")
    assert 'href="fixture/report.html"' in html and 'href="fixture/report.pdf"' in html
    assert "other" in html and 'href="other/report.html"' not in html
    rows = re.findall(r"<tr><td>(\w+)</td><td>([^<]*)</td>", html)
    assert ("fixture", "complete") in rows and ("other", "complete") in rows


def test_regime_colours_follow_the_metrics_order_light_to_dark() -> None:
    """Every regime the metrics name has a colour, and luminance falls along their order."""
    from matplotlib.colors import to_rgb

    from pipeline.metrics import REGIMES
    from pipeline.report.figures.style import REGIME_COLOURS

    assert set(REGIMES) <= set(REGIME_COLOURS)
    luminance = [np.dot(to_rgb(REGIME_COLOURS[r]), (0.2126, 0.7152, 0.0722)) for r in REGIMES]
    assert all(a > b for a, b in zip(luminance, luminance[1:], strict=False))


def test_doubtful_runs_are_hatched_with_a_legend(tmp_path: Path) -> None:
    """A run not settled and one stalled: their cells are hatched, the legend and the caption
    name both, and the best-runs table leaves them out."""
    from dataclasses import replace

    from pipeline.report import load_study_data
    from pipeline.report.data.map_grid import DOUBTS
    from pipeline.report.figures.maps import map_figure
    from pipeline.report.words.tables import best_runs_table
    from tests.test_report import make_study

    data = load_study_data(make_study(tmp_path))
    summary = data.summary.assign(valid=True, settled=True, stalled=False, bit_bounce=False)
    best = summary[summary["status"] == "ok"].sort_values("rop_mean_m_h").iloc[-1]["run_id"]
    at = summary.index[summary["run_id"] == best][0]
    summary.loc[at, ["settled", "valid"]] = False
    summary.loc[0, "stalled"] = True
    data = replace(data, summary=summary)
    figure = map_figure(data, "excitation.frequency_rad_s", "rock.wob_kn", 0, "rop_mean_m_h")
    hatched = [p for ax in figure.body.axes for p in ax.patches if p.get_hatch()]
    hatches = {p.get_hatch() for p in hatched}
    assert DOUBTS[1][2] in hatches and any(set(h) == {chr(92)} for h in hatches)
    labels = [t.get_text() for legend in figure.body.legends for t in legend.get_texts()]
    assert "not settled (not valid)" in labels and "stalled" in labels
    assert "not settled (not valid), stalled" in figure.caption
    table = best_runs_table(data)
    assert best not in [row[0] for row in table.rows]


def test_a_history_of_many_periods_gets_a_close_up_of_its_last_ones() -> None:
    """A 600-s run of a 20-s oscillation (30 periods): beside each whole-run panel, a
    close-up of the last 3 periods (540–600 s) on the same y scale. A 60-s run of it (3
    periods) has no close-up, nor has a run without a period."""
    fig, body = new_figure()
    whole = histories.draw_history(body, _series(600.0), target_rpm=100.0, period_s=20.0)
    assert len(whole) == len(histories.HISTORY_PANELS)
    close = [ax for ax in body.axes if ax not in whole]
    assert len(close) == len(whole)
    assert close[-1].get_xlim() == pytest.approx((540.0, 600.0))
    assert whole[-1].get_xlim() == (0.0, 600.0)
    for left, right in zip(whole, close, strict=True):
        assert right.get_ylim() == left.get_ylim()
        for line in right.get_lines():  # only the span's samples, one either side (1-s steps)
            x = np.asarray(line.get_xdata(), dtype=float)
            if x.size > 2:  # a series, not the target speed's axhline
                assert x[0] == 539.0 and x[-1] == 600.0
    assert histories.close_up_span(np.linspace(0, 60, 601), 20.0) is None
    assert histories.close_up_span(np.linspace(0, 600, 601), None) is None
    # 3 periods of 5 s at 1-s samples: 15 samples cannot draw the swing.
    assert histories.close_up_span(np.linspace(0, 600, 601), 5.0) is None
    assert histories.close_up_span(np.linspace(0, 600, 6001), 5.0) == (585.0, 600.0)
    fig, body = new_figure()
    histories.draw_history(body, _series(60.0), period_s=20.0)
    assert len(body.axes) == len(histories.HISTORY_PANELS)


def test_colours_are_spelled_in_style_alone() -> None:
    """No module of the report room but style.py writes a hex colour: the others name one
    of its colours, so a palette change is one edit."""
    hex_colour = re.compile(r"[\"']#[0-9a-fA-F]{6}[\"']")
    spelled = [
        str(path.relative_to(REPORT))
        for path in sorted(REPORT.rglob("*.py"))
        if path.name != "style.py" and hex_colour.search(path.read_text(encoding="utf-8"))
    ]
    assert not spelled, spelled
