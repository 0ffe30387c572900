"""Report room: a report built from a small study in the real results layout.

The fixture study is written with the storage room's own writers (parts,
timeseries, summary with provenance, manifest, study.yaml) from a real study file,
with synthetic metrics so every number is known.
"""

from __future__ import annotations

import math
import re
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from pipeline import storage
from pipeline.cli import main as cli_main
from pipeline.errors import PipelineError
from pipeline.metrics import METRICS_VERSION
from pipeline.report import build_report, load_study_data
from pipeline.report.data.choices import MAX_PANELS, map_pairs, plan_panels, representative_runs
from pipeline.report.pages.plan import figure_sections
from pipeline.report.words.labels import axis_label, counted, format_number, one_or_many, unit_of
from pipeline.study import parse_study

FIXTURE_YAML = """\
name: {name}
description: Fixture study for the report tests, a frequency by WOB grid.
base:
  simulation.duration_s: 20
  top_drive.target_rpm: 100
grid:
  excitation.frequency_rad_s: {frequencies}
  rock.wob_kn: {wobs}
{extra}outputs:
  timeseries: {timeseries}
{report}"""
MAP_BLOCK = """report:
  maps:
    - {x: excitation.frequency_rad_s, y: rock.wob_kn}
"""
#: Runs (by position in the study's order) that the fixture marks failed.
FAILED_POSITIONS = (3, 14)


def _metrics(point: dict[str, Any]) -> dict[str, Any]:
    """Synthetic but plausible metrics of one run, a smooth function of its parameters."""
    f = float(point["excitation.frequency_rad_s"])
    w = float(point["rock.wob_kn"])
    kp = float(point.get("top_drive.kp", 200.0))
    severity = 1.6 * (w / 120.0) * math.exp(-f / 0.8) * (200.0 / kp) ** 0.3
    stick = max(0.0, (severity - 1.0) / 2.0)
    regime = "stick-slip" if stick > 0 else ("oscillating" if severity >= 0.2 else "smooth")
    rop = 17.3 * (w / 120.0) * (1.0 - 0.2 * min(severity, 1.0)) + 0.5 * f
    rop_std = 8.0 * severity
    return {
        "rop_mean_m_h": rop,
        "rop_std_m_h": rop_std,
        "rop_var_m2_h2": rop_std**2,
        "rop_cv": rop_std / rop,
        "penetration_m": rop * 20.0 / 3600.0,
        "bit_rpm_mean": 100.0,
        "bit_rpm_max": 100.0 * (1 + severity),
        "bit_rpm_min": max(0.0, 100.0 * (1 - severity)),
        "top_rpm_mean": 100.0,
        "top_rpm_max": 100.0 + 10 * severity,
        "top_rpm_min": 100.0 - 10 * severity,
        "stick_slip_severity": severity,
        "stick_time_fraction": stick,
        "oscillation_period_s": 6.0 + f,
        "tob_max_knm": 12.0 + severity,
        "tob_mean_knm": 9.0 + 0.01 * w,
        "torque_top_max_knm": 14.0 + severity,
        "torque_top_mean_knm": 9.5 + 0.01 * w,
        "wob_mean_kn": w,
        "wob_min_kn": w - 10 * f,
        "wob_max_kn": w + 10 * f,
        "wob_std_kn": 7.0 * f + 0.1 * w / 120.0,
        "mse_mpa": 40.0 + 30.0 * severity,
        "regime": regime,
    }


def _history(metrics: dict[str, Any], wob_kn: float) -> dict[str, np.ndarray]:
    t = np.arange(0.0, 20.0 + 1e-9, 0.1)
    s = metrics["stick_slip_severity"]
    phase = 2 * np.pi * t / metrics["oscillation_period_s"]
    bit = np.clip(100 + 100 * s * np.sin(phase), 0, None)
    rop = metrics["rop_mean_m_h"] * (1 + 0.3 * np.sin(phase))
    return {
        "t_s": t,
        "top_rpm": 100 + 10 * s * np.sin(phase + 1),
        "bit_rpm": bit,
        "torque_top_knm": 9.5 + np.sin(phase + 1),
        "tob_knm": 9.0 + np.sin(phase),
        "wob_kn": wob_kn + 5 * np.sin(3 * phase),
        "hook_kn": 1500 + 5 * np.sin(3 * phase),
        "rop_m_h": rop,
        "penetration_m": np.cumsum(rop) * 0.1 / 3600,
    }


def make_study(
    root: Path,
    name: str = "fixture",
    *,
    timeseries: bool = True,
    named_maps: bool = True,
    kp_values: tuple[float, ...] = (),
    frequencies: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0),
    wobs: tuple[float, ...] = (80, 100, 120, 140),
    metrics_version: int | None = None,
) -> Path:
    """Write ``root/name/`` in the real results layout and return the directory.

    The grid is frequencies × WOBs (× the ``kp_values`` when given); the runs at
    :data:`FAILED_POSITIONS` failed. Parts record ``metrics_version`` (default the
    current one).
    """
    extra = ""
    if kp_values:
        extra = "  top_drive.kp: [" + ", ".join(str(v) for v in kp_values) + "]\n"
    text = FIXTURE_YAML.format(
        name=name,
        extra=extra,
        frequencies=list(frequencies),
        wobs=list(wobs),
        timeseries="true" if timeseries else "false",
        report=MAP_BLOCK if named_maps else "",
    )
    spec = parse_study(text)
    directory = storage.study_dir(root, name)
    rows, histories = [], {}
    for position, run in enumerate(spec.runs):
        row: dict[str, Any] = {
            "run_id": run.run_id,
            "elapsed_s": 1.0 + 0.01 * position,
            "n_steps": 1000 + position,
            "n_rhs": 3000 + position,
        }
        row.update(run.overrides)
        if position in FAILED_POSITIONS:
            row.update(
                status="failed",
                error=f"SimulationError: bit speed beyond 5000 RPM at t = {position / 10:.1f} s",
            )
            row.update(
                {k: (None if k == "regime" else float("nan")) for k in _metrics(run.overrides)}
            )
        else:
            metrics = _metrics(run.overrides)
            row.update(status="ok", error="", **metrics)
            histories[run.run_id] = _history(metrics, float(run.overrides["rock.wob_kn"]))
        rows.append(row)
    # Two parts, as two workers would leave them.
    half = len(rows) // 2
    for chunk in (rows[:half], rows[half:]):
        ids = {r["run_id"] for r in chunk}
        storage.write_runs(
            directory,
            chunk,
            {k: v for k, v in histories.items() if k in ids} if timeseries else None,
            metrics_version=METRICS_VERSION if metrics_version is None else metrics_version,
        )
    storage.write_summary(
        directory, {"model_version": "1", "study": name}, order=[r.run_id for r in spec.runs]
    )
    n_failed = len(FAILED_POSITIONS)
    storage.write_manifest(
        directory,
        {
            "study": name,
            "package_version": "0.1.0",
            "git_commit": "0123abc",
            "git_dirty": False,
            "state": "finished",
            "python": "3.11.2",
            "numpy_version": np.__version__,
            "scipy_version": "1.x",
            "started_utc": "2024-05-01T10:00:00Z",
            "finished_utc": "2024-05-01T10:05:00Z",
            "counts": {"ok": len(rows) - n_failed, "failed": n_failed, "total": len(rows)},
            "backend": "loky",
            "jobs": 2,
        },
    )
    storage.write_study_file(directory, text)
    return directory


class _Page(HTMLParser):
    """Collects ids, headings, images and tables (cells as text) of the report page."""

    def __init__(self) -> None:
        super().__init__()
        self.ids: list[str] = []
        self.headings: list[str] = []
        self.images: list[dict[str, str]] = []
        self.tables: dict[str, dict[str, Any]] = {}
        self._table: dict[str, Any] | None = None
        self._cell: list[str] | None = None
        self._row: list[str] | None = None
        self._heading: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        if "id" in a:
            self.ids.append(a["id"])
        if tag == "img":
            self.images.append(a)
        elif tag in ("h1", "h2", "h3"):
            self._heading = []
        elif tag == "table":
            self._table = {"keys": [], "rows": []}
            self.tables[a.get("id", f"table-{len(self.tables)}")] = self._table
        elif tag == "tr" and self._table is not None:
            self._row = []
        elif tag in ("td", "th") and self._table is not None:
            self._cell = []
            if "data-col" in a:
                self._table["keys"].append(a["data-col"])

    def handle_endtag(self, tag: str) -> None:
        if tag in ("h1", "h2", "h3") and self._heading is not None:
            self.headings.append("".join(self._heading).strip())
            self._heading = None
        elif tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None and self._table is not None:
            self._table["rows"].append(self._row)
            self._row = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data: str) -> None:
        for buffer in (self._cell, self._heading):
            if buffer is not None:
                buffer.append(data)


def parse_page(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    for table in page.tables.values():
        if table["keys"]:
            table["rows"] = table["rows"][1:]  # the header row
    return page


def assert_cell_matches(cell: str, expected: Any, where: str) -> None:
    """A table cell shows ``expected`` to 4 significant figures (integers exact, '–' for NaN)."""
    if isinstance(expected, str):
        assert cell == expected, where
        return
    if expected is None or (isinstance(expected, float) and math.isnan(expected)):
        assert cell == "–", where
        return
    if float(expected).is_integer():
        assert cell == str(int(expected)), where
        return
    assert cell == f"{float(expected):.4g}", where
    assert float(cell) == pytest.approx(float(expected), rel=5e-4), where


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("results")
    directory = make_study(root)
    output = build_report("fixture", results_root=root)
    return {
        "dir": directory,
        "output": output,
        "page": parse_page(output.html),
        "summary": storage.read_summary(directory),
    }


def test_page_has_every_section_and_a_contents_entry_for_each(built: dict[str, Any]) -> None:
    """The page has the overview, contents, grid, maps, sweeps, histories, the three table
    sections and the provenance footer, each linked from the contents."""
    page, html = built["page"], built["output"].html.read_text(encoding="utf-8")
    sections = [
        "overview",
        "contents",
        "grid",
        "maps",
        "sweeps",
        "histories",
        "best-runs",
        "failed-runs",
        "axis-stats",
        "provenance",
    ]
    for section in sections:
        assert section in page.ids, section
    for section in sections[2:]:
        assert f'href="#{section}"' in html, section
    for heading in (
        "Study report: fixture",
        "Grid",
        "Stability maps",
        "Sweeps",
        "Time histories",
        "Best runs",
        "Failed runs",
        "Summary by axis value",
        "Provenance",
    ):
        assert heading in page.headings, heading
    assert "Fixture study for the report tests" in html
    # When and with which version it ran, from the manifest.
    assert (
        "from 2024-05-01T10:00:00Z to 2024-05-01T10:05:00Z with pipeline 0.1.0 (git 0123abc)"
        in html
    )


def test_figure_count_is_what_the_study_implies(built: dict[str, Any]) -> None:
    """One named map pair × 4 metrics + the two trade-offs (severity, ROP spread) + 2 sweeps
    + 3 distinct representative runs = 11 images,
    each an inline PNG, with an anchor in the contents."""
    page, output = built["page"], built["output"]
    data = load_study_data(built["dir"])
    picks = representative_runs(data)
    assert len(picks) == 3  # the baseline (0 rad/s, 120 kN) also has the highest severity
    assert len(page.images) == 4 + 2 + 2 + 3 == output.n_figures
    import base64

    for image in page.images:
        prefix = "data:image/png;base64,"
        assert image["src"].startswith(prefix)
        assert base64.b64decode(image["src"][len(prefix) :])[:8] == b"\x89PNG\r\n\x1a\n"
        assert image["alt"]
    figure_ids = [i for i in page.ids if re.fullmatch(r"(map|tradeoff|sweep|history)-[\w-]+", i)]
    assert len(figure_ids) == 11


def test_best_runs_table_matches_summary(built: dict[str, Any]) -> None:
    """The best-runs table lists the 10 ok, non-stick-slip runs within the default vibration
    limits of highest mean ROP, in order, every cell equal to the summary value rounded to 4
    significant figures. (Before the limits, every non-stick-slip run took part.)"""
    summary, table = built["summary"], built["page"].tables["best-runs-table"]
    eligible = summary[(summary["status"] == "ok") & (summary["regime"] != "stick-slip")]
    low, high, mean = (eligible[c] for c in ("wob_min_kn", "wob_max_kn", "wob_mean_kn"))
    eligible = eligible[
        (eligible["rop_cv"] <= 0.25)
        & (eligible["stick_slip_severity"] <= 1.2)
        & ((high - low) / mean <= 1.0)
        & (low / mean >= 0.25)
    ]
    expected = eligible.sort_values("rop_mean_m_h", ascending=False).head(10)
    assert [r[0] for r in table["rows"]] == expected["run_id"].tolist()
    assert "rop_mean_m_h" in table["keys"] and "rock.wob_kn" in table["keys"]
    by_id = summary.set_index("run_id")
    for row in table["rows"]:
        for key, cell in zip(table["keys"], row, strict=True):
            if key != "run_id":
                assert_cell_matches(cell, by_id.loc[row[0], key], f"{row[0]} {key}")


def test_failed_runs_table_lists_every_failure_with_its_error(built: dict[str, Any]) -> None:
    """Exactly the 2 failed runs appear, with their axis values and error text verbatim."""
    summary, table = built["summary"], built["page"].tables["failed-runs-table"]
    failed = summary[summary["status"] == "failed"].set_index("run_id")
    assert sorted(r[0] for r in table["rows"]) == sorted(failed.index)
    assert len(table["rows"]) == len(FAILED_POSITIONS)
    for row in table["rows"]:
        cells = dict(zip(table["keys"], row, strict=True))
        assert cells["error"] == failed.loc[row[0], "error"]
        assert_cell_matches(cells["rock.wob_kn"], failed.loc[row[0], "rock.wob_kn"], row[0])


def test_axis_statistics_match_grouped_means(built: dict[str, Any]) -> None:
    """Per axis value: run count, ok count, stick-slip share and the means of the key metrics
    over ok runs equal a pandas groupby of the summary (4 significant figures)."""
    summary, tables = built["summary"], built["page"].tables
    ok = summary[summary["status"] == "ok"]
    for index, axis in enumerate(["excitation.frequency_rad_s", "rock.wob_kn"]):
        table = tables[f"axis-stats-{index}"]
        assert table["keys"][0] == axis
        means = ok.groupby(axis)[
            ["rop_mean_m_h", "rop_std_m_h", "stick_slip_severity", "wob_std_kn", "mse_mpa"]
        ].mean()
        share = ok.groupby(axis)["regime"].apply(lambda r: (r == "stick-slip").mean())
        assert len(table["rows"]) == summary[axis].nunique()
        for row in table["rows"]:
            cells = dict(zip(table["keys"], row, strict=True))
            value = float(cells[axis])
            assert int(cells["runs"]) == int((summary[axis] == value).sum())
            assert int(cells["ok"]) == int((ok[axis] == value).sum())
            assert_cell_matches(cells["stick_slip_share"], share.loc[value], f"{axis}={value}")
            for metric in means.columns:
                assert_cell_matches(cells[metric], means.loc[value, metric], f"{axis} {metric}")


def test_grid_table_lists_axes_values_units_and_fixed_parameters(built: dict[str, Any]) -> None:
    """Grid: frequency (rad/s, 5 values), WOB (kN, 4 values), then the 2 fixed base values."""
    rows = {r[0]: r for r in built["page"].tables["grid-table"]["rows"]}
    assert rows["excitation.frequency_rad_s"][2:] == ["rad/s", "5", "0, 0.5, 1, 1.5, 2"]
    assert rows["rock.wob_kn"][2:] == ["kN", "4", "80, 100, 120, 140"]
    assert rows["top_drive.target_rpm"][2:] == ["RPM", "fixed", "100"]
    assert rows["simulation.duration_s"][2:] == ["s", "fixed", "20"]


def test_run_counts_and_map_captions(built: dict[str, Any]) -> None:
    """The overview counts 20 runs, 18 ok, 2 failed; the map captions mark the reference
    point (0 rad/s, 120 kN) inside the map and the stick-slip boundary."""
    html = built["output"].html.read_text(encoding="utf-8")
    counts = re.search(r'class="counts">(.*?)</p>', html, re.S)
    assert counts is not None
    text = re.sub(r"<[^>]+>", "", counts.group(1))
    assert "20 runs" in text and "18 finished" in text and "2 failed" in text
    assert "The star marks the reference operating point (0 rad/s, 120 kN)" in html
    assert re.search(r"separate runs of different regime \([^)]*oscillating \| stick-slip", html)


def test_pdf_pages_and_text(built: dict[str, Any]) -> None:
    """The PDF has 19 pages (title, 2 of contents, 2 of findings, grid, 10 figures two to a sheet
    within a section: 2 + 1 + 1 + 2, best, failed, 2 axis tables, 2 of glossary, provenance);
    the contents
    give each section's
    pages; a sheet of two figures is portrait with both captions; its text carries the
    headings, axis labels with units, the best run's id and the commit; no table title is
    doubled and no cell is cut short."""
    from pypdf import PdfReader

    output, summary = built["output"], built["summary"]
    reader = PdfReader(str(output.pdf))
    assert len(reader.pages) == output.n_pdf_pages == 19
    contents = reader.pages[1].extract_text() + reader.pages[2].extract_text()
    for entry in (
        "Findings — pages 4–5",
        "Grid — page 6",
        "Stability maps — pages 7–8",
        "Trade-off: ROP against vibration — page 9",
        "Sweeps — page 10",
        "Time histories — pages 11–12",
        "Best runs — page 13",
        "Failed runs — page 14",
        "Summary by axis value — pages 15–16",
        "Glossary — pages 17–18",
        "Provenance — page 19",
    ):
        assert entry in contents, entry
    assert "Findings" in reader.pages[3].extract_text()
    sheet = reader.pages[6]
    assert float(sheet.mediabox.height) > float(sheet.mediabox.width)  # portrait
    assert "Figure 1." in sheet.extract_text() and "Figure 2." in sheet.extract_text()
    assert "Sweep over" in reader.pages[9].extract_text()
    assert float(reader.pages[5].mediabox.width) > float(reader.pages[5].mediabox.height)
    assert "Glossary" in reader.pages[16].extract_text()
    assert "Provenance" in reader.pages[18].extract_text()
    best_page = reader.pages[12].extract_text()
    assert "Best runs: Best runs" not in best_page and "Best runs by" in best_page
    grid_page = " ".join(reader.pages[5].extract_text().split())
    assert "…" not in grid_page
    text = "\n".join(page.extract_text() for page in reader.pages)
    for expected in (
        "Study report: fixture",
        "Stability maps",
        "Sweeps",
        "Time histories",
        "Best runs by mean ROP",
        "Failed runs",
        "Provenance",
        "0123abc",
        "Target WOB [kN]",
        "Excitation frequency ω_ex [rad/s]",
        "Mean ROP [m/h]",
        "Figure 9.",
    ):
        assert expected in text, expected
    ok = summary[(summary["status"] == "ok") & (summary["regime"] != "stick-slip")]
    best = ok.sort_values("rop_mean_m_h", ascending=False)["run_id"].iloc[0]
    assert best in text
    assert reader.metadata is not None and reader.metadata.title == "Study report: fixture"


@pytest.mark.slow  # builds a whole report
def test_extra_axes_become_small_multiples_or_are_fixed(tmp_path: Path) -> None:
    """9 frequencies × 3 WOBs × 3 gains, no named maps: every pair of the 3 numeric axes is
    mapped (3 × 4 = 12 maps, 5 sweeps). Over (WOB, k_p) the 9 frequencies exceed
    MAX_PANELS, so frequency is fixed at 0 rad/s (nearest the reference); the other two
    pairs get one panel per value of the third axis."""
    assert MAX_PANELS < 9
    make_study(
        tmp_path,
        "three",
        named_maps=False,
        kp_values=(100, 200, 400),
        frequencies=(0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0),
        wobs=(100, 120, 140),
    )
    data = load_study_data(tmp_path / "three")
    assert map_pairs(data) == [
        ("excitation.frequency_rad_s", "rock.wob_kn"),
        ("excitation.frequency_rad_s", "top_drive.kp"),
        ("rock.wob_kn", "top_drive.kp"),
    ]
    # Figures are built but not drawn (drawing is what takes the time).
    sections = {section.id: section for section in figure_sections(data)}
    figures = [make() for make in sections["maps"].makers]
    assert len(figures) == 12
    assert [len(f.body.axes) for f in figures[::4]] == [3 + 1, 3 + 1, 1 + 1]  # + colour bar
    assert "One panel per value of Proportional gain k_p" in figures[0].caption
    assert "One panel per value of Target WOB" in figures[4].caption
    fixed = "fixed at Excitation frequency ω_ex = 0 rad/s (nearest the reference point)"
    assert fixed in figures[8].caption
    assert [p.fixed for p in (plan_panels(data, x, y) for x, y in map_pairs(data))] == [
        {},
        {},
        {"excitation.frequency_rad_s": 0.0},
    ]
    # 3 × 3 other-axis combinations exceed MAX_LINES for the frequency sweep: a figure per
    # k_p, WOB as lines (3); over WOB and k_p the 9 frequencies are held at the reference (1 + 1).
    sweeps = [make() for make in sections["sweeps"].makers]
    assert len(sweeps) == 5
    assert [f.title.split(" at ")[-1] for f in sweeps[:3]] == [
        f"k_p = {kp} N·m·s/rad" for kp in (100, 200, 400)
    ]


def test_axes_of_two_values_get_no_map_but_a_comparison(tmp_path: Path) -> None:
    """2 frequencies × 2 WOBs: no 2 × 2 "map", no sweep; one runs-compared figure, a bar per run."""
    make_study(tmp_path, "small", frequencies=(0.0, 1.0), wobs=(100, 120))
    data = load_study_data(tmp_path / "small")
    assert map_pairs(data) == []
    sections = {section.id: section for section in figure_sections(data)}
    assert sections["maps"].makers == ()
    (make,) = sections["sweeps"].makers
    figure = make()
    assert figure.title == "Runs compared"
    bars = [len(ax.patches) for ax in figure.body.axes]
    assert bars == [len(data.ok)] * len(bars)


def test_a_metric_equal_in_every_run_gets_no_sweep_panel_but_a_sentence(tmp_path: Path) -> None:
    """Without axial excitation the WOB's spread is 0 kN in every run: the sweep draws the
    three metrics that vary and its caption gives the fourth's value instead of a flat panel."""
    from dataclasses import replace

    from pipeline.report.figures.sweeps import sweep_figure

    make_study(tmp_path, "flat")
    data = load_study_data(tmp_path / "flat")
    summary = data.summary.copy()
    summary.loc[summary["status"] == "ok", "wob_std_kn"] = 0.0
    flat = replace(data, summary=summary)
    figure = sweep_figure(flat, "rock.wob_kn", 0)
    shown = [ax for ax in figure.body.axes if ax.get_visible()]
    assert [ax.get_ylabel() for ax in shown] == [
        axis_label(m) for m in ("rop_mean_m_h", "rop_std_m_h", "stick_slip_severity")
    ]
    assert "WOB std. dev. is 0 kN in every finished run: no panel." in figure.caption
    assert figure.caption.startswith("Mean ROP, ROP std. dev. and stick-slip severity of")
    # Where it varies, every metric has its panel.
    varied = sweep_figure(data, "rock.wob_kn", 0)
    assert len([ax for ax in varied.body.axes if ax.get_visible()]) == 4
    assert "no panel" not in varied.caption


def test_sweep_panels_leave_out_a_few_outliers_but_never_a_regime(tmp_path: Path) -> None:
    """One run of 38 far above the rest is left above the panel, and the caption says so;
    when a quarter of the runs lie that far (the stick-slip runs of a gain sweep) the
    panel spans them all and the caption clips nothing."""
    from dataclasses import replace

    from pipeline.report.figures.sweeps import sweep_figure

    frequencies = tuple(0.2 * i for i in range(10))
    make_study(tmp_path, "outliers", frequencies=frequencies)
    data = load_study_data(tmp_path / "outliers")
    ok = data.summary.index[data.summary["status"] == "ok"]
    assert len(ok) == 38

    def severity_panel(n_far: int) -> tuple[float, str]:
        summary = data.summary.copy()
        summary.loc[ok[:n_far], "stick_slip_severity"] = 50.0
        figure = sweep_figure(replace(data, summary=summary), "rock.wob_kn", 0)
        (panel,) = [a for a in figure.body.axes if a.get_ylabel().startswith("Stick-slip")]
        return panel.get_ylim()[1], figure.caption

    top, caption = severity_panel(1)
    assert top < 50.0
    assert "Stick-slip severity: 1 run far above the rest lies beyond the top" in caption
    top, caption = severity_panel(10)
    assert top >= 50.0
    assert "Stick-slip severity:" not in caption


def test_sweep_points_in_doubt_are_hollow_and_counted(tmp_path: Path) -> None:
    """Runs flagged bit bounce at the highest frequency: their points are drawn hollow (no
    filled marker on the line there), the legend names the hollow marker, and the caption
    counts them with their reason; without a doubtful run nothing is hollow or said."""
    from dataclasses import replace

    from pipeline.report.figures.sweeps import sweep_figure

    make_study(tmp_path, "doubts")
    data = load_study_data(tmp_path / "doubts")
    summary = data.summary.copy()
    ok = summary["status"] == "ok"
    bounce = ok & (summary["excitation.frequency_rad_s"] == 2.0)
    summary.loc[ok, ["valid", "bit_bounce"]] = [True, False]
    summary.loc[bounce, ["valid", "bit_bounce"]] = [False, True]
    n_bounce = int(bounce.sum())
    assert n_bounce == 4
    figure = sweep_figure(replace(data, summary=summary), "excitation.frequency_rad_s", 0)
    assert (
        f"Hollow markers: {n_bounce} runs whose numbers are in doubt ({n_bounce} with bit "
        "bounce, the WOB reaching 0), drawn but never ranked best." in figure.caption
    )
    (panel,) = [a for a in figure.body.axes if a.get_ylabel() == axis_label("rop_mean_m_h")]
    from matplotlib.colors import same_color

    def is_hollow(line: Any) -> bool:
        return line.get_marker() not in ("None", "") and same_color(
            line.get_markerfacecolor(), "white"
        )

    # Points drawn where they lie (the edge markers of points beyond the axis are not clipped).
    hollow = [line for line in panel.lines if is_hollow(line) and line.get_clip_on()]
    expected = summary[bounce].sort_values("rock.wob_kn")
    hollow_points = sorted((float(x), float(y)) for line in hollow for x, y in line.get_xydata())
    assert hollow_points == sorted(
        zip(expected["excitation.frequency_rad_s"], expected["rop_mean_m_h"], strict=True)
    )
    series = [line for line in panel.lines if isinstance(line.get_markevery(), list)]
    assert len(series) == 4  # one per WOB, each with a point at 2 rad/s
    for line in series:
        x = np.asarray(line.get_xdata(), dtype=float)
        filled_x = x[np.asarray(line.get_markevery(), dtype=bool)]
        assert 2.0 not in filled_x and len(filled_x) == len(x) - 1
    legend_texts = [t.get_text() for legend in figure.body.legends for t in legend.get_texts()]
    assert "numbers in doubt" in legend_texts

    clean = sweep_figure(data, "excitation.frequency_rad_s", 0)
    assert "in doubt" not in clean.caption
    assert not any(is_hollow(line) for ax in clean.body.axes for line in ax.lines)


def test_zero_plus_log_spaced_values_get_a_symmetric_log_axis() -> None:
    """0 then 10^3..10^5 (feedback_sweep's k_d): symlog with the linear part up to 10^3."""
    from pipeline.report.figures.scales import AxisScale

    values = [0.0, *np.logspace(3, 5, 9)]
    scale = AxisScale.of(values)
    assert (scale.kind, scale.linthresh) == ("symlog", 1000.0)
    edges = scale.edges(values)
    assert np.all(np.diff(edges) > 0) and edges[0] < 0.0 < edges[1] < 1000.0
    # Evenly spaced where the axis is drawn: the 9 log-spaced values are one step apart.
    steps = np.diff(scale.forward(values[1:]))
    assert np.allclose(steps, steps[0])
    assert AxisScale.of(np.logspace(0, 3, 13)).kind == "log"
    assert AxisScale.of(np.linspace(0, 1.5, 30)).kind == "linear"


def test_robust_colour_range_ignores_a_few_outliers() -> None:
    """97 values in [0.9, 1.1] and 3 at 6.7: the scale ends near 1.1 and says it clips the top."""
    from pipeline.report.figures.scales import robust_range

    values = np.concatenate([np.linspace(0.9, 1.1, 97), [6.7, 6.7, 6.7]])
    lo, hi, clipped = robust_range(values)
    assert lo == pytest.approx(0.9) and hi < 1.2 and clipped == "max"
    assert robust_range(np.linspace(0.0, 1.0, 50))[:2] == (0.0, 1.0)


def test_robust_colour_range_spans_a_regime_and_fits_to_the_runs_asked() -> None:
    """20 of 100 values far out are a regime, not outliers: the scale spans them. Fitted
    to a subset (a map's valid runs), the scale is the subset's, and says which ends of
    all the values lie beyond it."""
    from pipeline.report.figures.scales import MAX_CLIPPED_SHARE, robust_range

    values = np.concatenate([np.linspace(0.9, 1.1, 80), np.linspace(4.0, 5.0, 20)])
    assert 20 / 100 > MAX_CLIPPED_SHARE
    assert robust_range(values) == (pytest.approx(0.9), pytest.approx(5.0), "neither")
    lo, hi, clipped = robust_range(values, within=values[:80])
    assert (lo, hi, clipped) == (pytest.approx(0.9), pytest.approx(1.1), "max")
    # Fewer than four values to fit to: fitted to all of them.
    assert robust_range(values, within=values[:3])[2] == "neither"


def test_map_colours_are_fitted_to_the_valid_runs(tmp_path: Path) -> None:
    """Three bouncing (not valid) runs far above the rest would stretch the severity scale
    (3 of 38 runs is more than a few); fitted to the valid runs, the scale keeps their
    contrast and the caption counts the three beyond it."""
    from dataclasses import replace

    make_study(tmp_path, "doubt", frequencies=tuple(0.2 * i for i in range(10)))
    data = load_study_data(tmp_path / "doubt")
    summary = data.summary.copy()
    ok = summary.index[summary["status"] == "ok"]
    summary.loc[ok, "valid"] = True
    summary.loc[ok[:3], "valid"] = False
    summary.loc[ok[:3], "stick_slip_severity"] = 50.0
    doubted = replace(data, summary=summary)
    sections = {section.id: section for section in figure_sections(doubted)}
    severity = sections["maps"].makers[0]()
    assert "Stick-slip severity over" in severity.title
    assert "fitted to the valid runs); the 3 runs beyond it" in severity.caption
    top = float(summary.loc[ok[3:], "stick_slip_severity"].max())
    assert f"–{format_number(top, 3)} (fitted" in severity.caption


@pytest.mark.slow  # builds a whole report
def test_cli_on_a_study_without_timeseries_and_on_a_missing_study(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`pipeline report NAME --results DIR` exits 0 and names both files; with time series
    off there is no history figure (4 maps + 2 trade-offs + 2 sweeps = 8 images) and the
    section says the study stored none. An unknown study exits 2 with one `Error:` line
    naming the study and the ones that exist."""
    make_study(tmp_path, "nots", timeseries=False)
    assert cli_main(["report", "nots", "--results", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "report.html" in out and "report.pdf" in out
    html_path = tmp_path / "nots" / "report.html"
    assert (tmp_path / "nots" / "report.pdf").stat().st_size > 0
    page = parse_page(html_path)
    assert len(page.images) == 8
    assert "stored no time series" in html_path.read_text(encoding="utf-8")
    assert cli_main(["report", "nosuch", "--results", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("Error:")
    assert "nosuch" in err[0] and "nots" in err[0]
    with pytest.raises(PipelineError):
        build_report("nosuch", results_root=tmp_path)


@pytest.mark.parametrize(
    ("name", "label"),
    [
        ("excitation.frequency_rad_s", "Excitation frequency ω_ex [rad/s]"),
        ("excitation.amplitude_kn", "Excitation amplitude A_ex [kN]"),
        ("rock.wob_kn", "Target WOB [kN]"),
        ("top_drive.target_rpm", "Target speed Ω_r [RPM]"),
        ("top_drive.kp", "Proportional gain k_p [N·m·s/rad]"),
        ("top_drive.ki", "Integral gain k_i [N·m/rad]"),
        ("top_drive.kd", "Axial feedback gain k_d [N·s/m]"),
        ("string.n_elements", "Number of elements [–]"),
        ("rop_mean_m_h", "Mean ROP [m/h]"),
        ("rop_var_m2_h2", "ROP variance [m²/h²]"),
        ("tob_max_knm", "Max torque on bit [kN·m]"),
        ("bit_rpm_max", "Max bit speed [RPM]"),
        ("string.length_m", "String length [m]"),
        ("rock.rop_law", "ROP law"),
    ],
)
def test_axis_labels_carry_units(name: str, label: str) -> None:
    """Units come from the name's suffix or the table of unsuffixed names (exact labels)."""
    assert axis_label(name) == label


def test_units_and_number_format() -> None:
    """Suffix rules: `_s` → s, unknown → ''; numbers to 4 significant figures, ints whole."""
    assert unit_of("oscillation_period_s") == "s"
    assert unit_of("regime") == ""
    assert format_number(17.34567) == "17.35"
    assert format_number(120.0) == "120"
    assert format_number(np.int64(7)) == "7"
    assert format_number(float("nan")) == "–"
    assert format_number(0.000123456) == "0.0001235"


def test_counts_take_the_number_of_their_noun() -> None:
    """``1 run``, ``2 runs``, ``0 runs``, irregular plurals, and the words that agree."""
    assert counted(1, "run") == "1 run"
    assert counted(2, "failed run") == "2 failed runs"
    assert counted(0, "run") == "0 runs"
    assert counted(1, "varied axis", "varied axes") == "1 varied axis"
    assert counted(3, "varied axis", "varied axes") == "3 varied axes"
    assert [one_or_many(n, "lies", "lie") for n in (0, 1, 2)] == ["lie", "lies", "lie"]


def test_the_report_writes_no_parenthesised_plural(built: dict[str, Any]) -> None:
    """Counts in the report's text take their noun's number ("2 failed runs are left out"),
    never "run(s)"; the fixture's grid has 2 axes and 2 failed runs."""
    html = built["output"].html.read_text(encoding="utf-8")
    assert "(s)" not in html and "axis/axes" not in html
    assert "2 varied axes and 2 fixed parameters." in html
    assert "2 failed runs." in html


def test_log_spacing_detection() -> None:
    """logspace(1, 4, 13) is logarithmic; linspace and a grid with 0 are not."""
    from pipeline.report.figures.scales import is_log_spaced

    assert is_log_spaced(np.logspace(1, 4, 13))
    assert not is_log_spaced(np.linspace(10, 200, 15))
    assert not is_log_spaced([0.0, 1.0, 10.0, 100.0])
    assert not is_log_spaced([1.0, 10.0])


@pytest.mark.slow  # builds a whole report
def test_report_of_frame_with_only_failed_runs(tmp_path: Path) -> None:
    """A study whose every run failed still reports: no figure, the failed table lists all 20."""
    directory = make_study(tmp_path, "allfail", timeseries=False)
    summary = pd.read_parquet(directory / "summary.parquet")
    assert len(summary) == 20
    data = load_study_data(directory)
    failed_all = data.summary.assign(status="failed", regime=None, error="boom")
    from dataclasses import replace

    from pipeline.report.build import _build

    output = _build(replace(data, summary=failed_all))
    page = parse_page(output.html)
    assert len(page.images) == 0
    assert len(page.tables["failed-runs-table"]["rows"]) == 20


TINY_STUDY = """\
name: tiny
description: Two by two, five simulated seconds each.
base:
  simulation.duration_s: 5
  metrics.window_start_s: 1
grid:
  rock.wob_kn: [100, 120]
  excitation.frequency_rad_s: [0.0, 0.5]
"""


@pytest.mark.slow
def test_report_of_a_real_study_run(tmp_path: Path) -> None:
    """End to end: `pipeline study` runs a real 2 × 2 study (5 s each), then `pipeline report`.
    Two values per axis make no map and no sweep but one runs-compared figure, the
    trade-off, and one
    history per distinct representative run; the best-runs table matches the summary and
    the failed-runs section says no run failed."""
    study_file = tmp_path / "tiny.yaml"
    study_file.write_text(TINY_STUDY, encoding="utf-8")
    results = tmp_path / "results"
    assert cli_main(
        ["study", str(study_file), "--results", str(results), "--jobs", "1", "--quiet"]
    ) in (0, 1)
    assert cli_main(["report", "tiny", "--results", str(results)]) == 0
    directory = results / "tiny"
    summary = storage.read_summary(directory)
    assert len(summary) == 4
    data = load_study_data(directory)
    n_histories = len(representative_runs(data)) if len(data.ok) else 0
    page = parse_page(directory / "report.html")
    assert len(page.images) == 1 + 2 + n_histories  # runs compared, 2 trade-offs, histories
    table = page.tables["best-runs-table"]
    by_id = summary.set_index("run_id")
    for row in table["rows"]:
        for key, cell in zip(table["keys"], row, strict=True):
            if key != "run_id":
                assert_cell_matches(cell, by_id.loc[row[0], key], f"{row[0]} {key}")
    html = (directory / "report.html").read_text(encoding="utf-8")
    if (summary["status"] == "ok").all():
        assert "No run failed." in html
    assert str(data.manifest["git_commit"])[:12] in html


#: The reference study's operating point (docs/model.md §8), written out independently of the code.
OPERATING_POINT = {
    "rock.wob_kn": 120.0,
    "top_drive.target_rpm": 100.0,
    "top_drive.kp": 200.0,
    "top_drive.ki": 100.0,
    "top_drive.kd": 0.0,
    "excitation.amplitude_kn": 0.0,
    "excitation.frequency_rad_s": 0.0,
    "string.n_elements": 7,
    "string.length_m": 3000.0,
    "rock.eps_rad_s": 2.0,
    "rock.rop_law": "linear",
}


def test_reference_point_is_the_operating_point() -> None:
    """The report's reference point holds every parameter once and, at the operating point
    of the reference study, the literal values: 120 kN, 100 RPM, k_p 200, k_i 100, k_d 0,
    no excitation, 7 elements of a 3000 m string, ε = 2 rad/s, the linear ROP law."""
    from pipeline.report import reference_point

    ref = reference_point()
    assert {name: ref[name] for name in OPERATING_POINT} == OPERATING_POINT
    assert all("." in name for name in ref) and len(ref) >= len(OPERATING_POINT)


def test_resumed_study_shows_each_session_in_the_provenance() -> None:
    """Two sessions in the manifest: one provenance row each (times, runs computed, state),
    and the 'Ran' line says the study ran in 2 sessions from the first start to the last end."""
    from types import SimpleNamespace

    from pipeline.report.build import _overview
    from pipeline.report.words.tables import provenance_rows

    sessions = [
        {"started_utc": "T0", "finished_utc": "T1", "computed": 5, "state": "interrupted",
         "force": False},
        {"started_utc": "T2", "finished_utc": "T3", "computed": 7, "state": "finished",
         "force": False},
    ]  # fmt: skip
    manifest = {"started_utc": "T0", "finished_utc": "T3", "state": "finished",
                "sessions": sessions}  # fmt: skip
    data = SimpleNamespace(manifest=manifest, provenance={}, name="s", description="",
                           summary=pd.DataFrame({"status": ["ok"] * 12}))  # fmt: skip
    rows = dict(provenance_rows(data))  # type: ignore[arg-type]
    assert rows["sessions.1"] == "T0 to T1, 5 runs computed, interrupted"
    assert rows["sessions.2"] == "T2 to T3, 7 runs computed, finished"
    ran = _overview(data)["ran"]  # type: ignore[arg-type]
    assert ran.startswith("from T0 to T3 ") and "in 2 sessions" in ran


def test_results_of_an_older_metrics_version_are_noted(tmp_path: Path) -> None:
    """Parts computed under metrics version 1 give the report a note naming both versions
    and the command that recomputes them; current parts give none."""
    old = load_study_data(make_study(tmp_path, "old", metrics_version=1))
    (note,) = [n for n in old.notes if "older definition of the metrics" in n]
    assert f"(version 1; now {METRICS_VERSION})" in note and "pipeline study old" in note
    current = load_study_data(make_study(tmp_path, "current"))
    assert not any("older definition" in n for n in current.notes)
