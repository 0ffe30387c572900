"""The findings section: every number in it, recomputed here from the summary."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.metrics import REGIMES
from pipeline.report import load_study_data
from pipeline.report.data.choices import axis_values
from pipeline.report.words import regions as regions_module
from pipeline.report.words.findings import study_findings
from pipeline.report.words.labels import format_number, short_value
from pipeline.report.words.objective import constraint_words, objective_words
from pipeline.report.words.regions import RegimeRegion
from pipeline.study.objective import DEFAULT_OBJECTIVE, Constraint, parse_objective
from tests.test_report import make_study

WOB = "rock.wob_kn"
FREQ = "excitation.frequency_rad_s"


@pytest.fixture
def data(tmp_path: Path) -> object:
    """The report fixture (5 frequencies × 4 WOBs, 2 failed runs) with validity flags:
    runs 5 and 6 not settled, run 7 stalled, run 8 with bit bounce (so not valid)."""
    data = load_study_data(make_study(tmp_path))
    summary = data.summary.copy()
    ok = summary["status"] == "ok"
    summary["valid"] = ok.map(lambda v: True if v else None).astype(object)
    summary["settled"] = summary["valid"].copy()
    summary["stalled"] = ok.map(lambda v: False if v else None).astype(object)
    summary["bit_bounce"] = summary["stalled"].copy()
    summary.loc[[5, 6], ["settled", "valid"]] = False
    summary.loc[7, "stalled"] = True
    summary.loc[8, ["bit_bounce", "valid"]] = [True, False]
    summary.loc[8, "regime"] = "bit-bounce"
    summary.loc[7, "regime"] = "stalled"
    return replace(data, summary=summary)


def _within_limits(ok: pd.DataFrame) -> pd.Series:
    """The default vibration limits, from the stored columns: ROP spread at most 25 % of
    the mean ROP, severity at most 1.2, WOB swing at most its mean, lowest WOB at least a
    quarter of its mean."""
    low, high, mean = (ok[c].astype(float) for c in ("wob_min_kn", "wob_max_kn", "wob_mean_kn"))
    return (
        (ok["rop_cv"].astype(float) <= 0.25)
        & (ok["stick_slip_severity"].astype(float) <= 1.2)
        & ((high - low) / mean <= 1.0)
        & (low / mean >= 0.25)
    )


def _believable_pool(summary: pd.DataFrame, limits: bool = True) -> pd.DataFrame:
    ok = summary[summary["status"] == "ok"]
    pool = ok[
        (ok["valid"] == True)  # noqa: E712  (object column of flags)
        & (ok["stalled"] == False)  # noqa: E712
        & (ok["regime"] != "stick-slip")
        & np.isfinite(ok["rop_mean_m_h"].astype(float))
    ]
    return pool[_within_limits(pool)] if limits else pool


def _expected_best(summary: pd.DataFrame, limits: bool = True) -> pd.Series:
    """The fastest believable run; among runs within 0.1 % of it (no real gain), the one
    of the smallest ROP spread (the default objective's tie-break)."""
    pool = _believable_pool(summary, limits)
    rop = pool["rop_mean_m_h"].astype(float)
    close = pool[(rop.max() - rop) <= 0.001 * abs(rop.max())]
    return close.loc[close["rop_std_m_h"].astype(float).idxmin()]


def test_counts_and_reasons_match_the_summary(data: object) -> None:
    """20 runs, 18 finished, 2 failed; 3 not valid (2 unsettled, 1 bounce), 1 stalled."""
    summary = data.summary  # type: ignore[attr-defined]
    found = study_findings(data)  # type: ignore[arg-type]
    ok = summary[summary["status"] == "ok"]
    assert (found.n_runs, found.n_ok, found.n_failed) == (
        len(summary),
        len(ok),
        int((summary["status"] != "ok").sum()),
    )
    assert found.n_invalid == int((ok["valid"] == False).sum()) == 3  # noqa: E712
    assert found.n_unsettled == 2 and found.n_bit_bounce == 1 and found.n_stalled == 1
    counts = ok["regime"].value_counts()
    assert dict(found.regime_counts) == {r: int(n) for r, n in counts.items()}
    assert [r for r, _ in found.regime_counts] == [r for r in REGIMES if r in counts.index]
    text = " ".join(found.sentences())
    assert f"{len(summary)} runs: {len(ok)} finished, {len(summary) - len(ok)} failed." in text
    for regime, n in counts.items():
        assert f"{n} {regime}" in text
    assert "3 finished runs are not valid (1 with bit bounce" in text
    assert "2 not settled" in text and "1 stalled" in text
    errors = summary.loc[summary["status"] != "ok", "error"].astype(str).str.split("\n").str[0]
    for message, n in errors.value_counts().items():
        assert f"{n} × “{message}”" in text


def test_reference_best_and_improvement_match_the_summary(data: object) -> None:
    """The reference (0 rad/s, 120 kN) is a run of the grid; the best run is the valid,
    not stalled, not stick-slip run within the vibration limits of highest mean ROP; the
    gain is their difference. (Behaviour changed with the limits: before, every valid,
    not stalled, not stick-slip run took part.)"""
    summary = data.summary  # type: ignore[attr-defined]
    found = study_findings(data)  # type: ignore[arg-type]
    ref = summary[(summary[FREQ] == 0.0) & (summary[WOB] == 120)].iloc[0]
    assert found.reference is not None and found.reference.exact
    assert found.reference.run_id == ref["run_id"]
    assert found.reference.metric == pytest.approx(ref["rop_mean_m_h"])
    best = _expected_best(summary)
    assert found.best is not None and found.best.run_id == best["run_id"]
    assert found.best.metric == pytest.approx(best["rop_mean_m_h"])
    assert found.n_feasible == len(_believable_pool(summary))
    assert len(_believable_pool(summary)) < len(_believable_pool(summary, limits=False))
    gain = best["rop_mean_m_h"] - ref["rop_mean_m_h"]
    assert found.improvement == pytest.approx(gain)
    assert found.improvement_percent == pytest.approx(100 * gain / abs(ref["rop_mean_m_h"]))
    text = " ".join(found.sentences())
    assert f"is run {ref['run_id']}" in text
    assert f"run {best['run_id']}" in text
    assert short_value("rop_mean_m_h", float(best["rop_mean_m_h"])) in text
    assert f"+{short_value('rop_mean_m_h', abs(gain))}" in text
    assert f"{format_number(abs(100 * gain / ref['rop_mean_m_h']), 3)} %" in text
    pool = _believable_pool(summary)
    assert f"among the {len(pool)} finished runs that are valid" in text


def test_a_run_in_doubt_that_would_rank_first_is_called_no_result(data: object) -> None:
    """Run 8 (bit bounce) given the highest mean ROP: the findings name it, with its value
    and its lead over the best run, as no result; in stick-slip (the objective excludes it
    anyway) or below the best run it is not named. The report's "not valid" time history
    shows the same run."""
    from pipeline.report.data.choices import representative_runs

    summary = data.summary.copy()  # type: ignore[attr-defined]
    best = _expected_best(summary)
    summary.loc[8, ["rop_mean_m_h", "regime"]] = [float(best["rop_mean_m_h"]) + 5.0, "oscillating"]
    lifted = replace(data, summary=summary)
    found = study_findings(lifted)  # type: ignore[arg-type]
    run = summary.loc[8]
    assert found.doubtful_lead is not None and found.doubtful_lead.run_id == run["run_id"]
    lead = float(run["rop_mean_m_h"])
    percent = 100.0 * (lead - float(best["rop_mean_m_h"])) / abs(float(best["rop_mean_m_h"]))
    sentence = next(s for s in found.sentences() if s.startswith("Not a result"))
    assert f"run {run['run_id']} (" in sentence
    assert f"would rank first with mean ROP {short_value('rop_mean_m_h', lead)}" in sentence
    assert f"(+{format_number(percent, 3)} % against the best run above)" in sentence
    assert sentence.endswith("in doubt (with bit bounce, the WOB reaching 0).")
    roles = {r.run_id: r.roles for r in representative_runs(lifted)}  # type: ignore[arg-type]
    assert roles[run["run_id"]] == ("not valid: bit bounce (WOB reaches 0) — not ranked",)

    summary.loc[8, "regime"] = "stick-slip"
    excluded = study_findings(replace(data, summary=summary))  # type: ignore[arg-type]
    assert excluded.doubtful_lead is None
    assert not any(s.startswith("Not a result") for s in excluded.sentences())
    plain = study_findings(data)  # type: ignore[arg-type]  # run 8 drills slower than the best
    assert plain.doubtful_lead is None


def test_a_sweeps_hysteresis_is_summed_up(data: object) -> None:
    """Three chains of a sequential sweep over WOB, two bistable: the sentence counts them,
    gives the widest band and its safe value, and counts the band edges set by steps in
    doubt; no chain bistable is said plainly; a grid study has no such sentence."""
    from pipeline.report.figures.bifurcation import Band

    found = study_findings(data)  # type: ignore[arg-type]
    assert found.bands == () and not any(s.startswith("Hysteresis") for s in found.sentences())
    bands = (
        ("Ω_r = 60 RPM", Band(95.0, 95.0)),
        ("Ω_r = 100 RPM", Band(105.0, 100.0, "not settled", "not settled")),
        ("Ω_r = 140 RPM", Band(130.0, 85.0, "not settled", "")),
    )
    swept = replace(found, swept=WOB, bands=bands)
    (sentence,) = [s for s in swept.sentences() if s.startswith("Hysteresis")]
    assert sentence == (
        "Hysteresis along target WOB (3 chains swept up and back down): bistable in 2; the "
        "widest band is 85–130 kN at Ω_r = 140 RPM, oscillation-free below 85 kN. 3 of the 6 "
        "band edges come from steps whose numbers are in doubt (marked in the hysteresis table)."
    )
    calm = replace(found, swept=WOB, bands=(("Ω_r = 60 RPM", Band(95.0, 95.0)),))
    (sentence,) = [s for s in calm.sentences() if s.startswith("Hysteresis")]
    assert (
        sentence
        == "Hysteresis along target WOB (1 chain swept up and back down): no chain is bistable."
    )


def test_bifurcation_steps_in_doubt_are_crossed_and_counted(data: object) -> None:
    """The fixture's runs as sequential sweeps over frequency, one chain per WOB, each swept
    up and back down; one step had not settled: a grey cross marks its extremes, the legend
    names the crosses and the caption counts the step and why."""
    from pipeline.report.figures.bifurcation import bifurcation_figure

    ok = data.summary[data.summary["status"] == "ok"]  # type: ignore[attr-defined]
    ok = ok[ok["stalled"] == False].copy()  # noqa: E712  (a stalled step is another doubt)
    ok["valid"], ok["settled"], ok["bit_bounce"] = True, True, False
    up = ok.assign(sweep_branch="up").sort_values([WOB, FREQ])
    down = ok.assign(sweep_branch="down").sort_values([WOB, FREQ], ascending=[True, False])
    steps = pd.concat([up, down], ignore_index=True)
    steps["sweep_chain"] = steps[WOB].rank(method="dense").astype(int)
    steps["sweep_step"] = steps.groupby("sweep_chain").cumcount()
    doubtful = steps.index[(steps["sweep_branch"] == "down") & (steps[FREQ] == 1.0)][0]
    steps.loc[doubtful, ["valid", "settled"]] = False
    figure = bifurcation_figure(replace(data, summary=steps), 0)  # type: ignore[arg-type]
    crosses = [
        (float(x), float(y))
        for ax in figure.body.axes
        for line in ax.lines
        if line.get_marker() == "x"
        for x, y in line.get_xydata()
    ]
    row = steps.loc[doubtful]
    assert sorted(crosses) == sorted(
        [(row[FREQ], row["bit_rpm_max"]), (row[FREQ], row["bit_rpm_min"])]
    )
    legend = [t.get_text() for lg in figure.body.legends for t in lg.get_texts()]
    assert "numbers in doubt" in legend
    assert "Grey crosses: 1 run whose numbers are in doubt (1 not settled)" in figure.caption


def test_regime_boundaries_along_each_axis_through_the_reference(data: object) -> None:
    """Along WOB at 0 rad/s and along frequency at 120 kN: the regimes of the finished runs
    in that slice, in axis order, and a boundary between each pair of neighbours."""
    summary = data.summary  # type: ignore[attr-defined]
    found = study_findings(data)  # type: ignore[arg-type]
    by_axis = {a.axis: a for a in found.along}
    assert set(by_axis) == {WOB, FREQ}
    for axis, other, at in ((WOB, FREQ, 0.0), (FREQ, WOB, 120)):
        line = summary[(summary["status"] == "ok") & (summary[other] == at)].sort_values(axis)
        expected = []
        for value, regime in zip(line[axis], line["regime"], strict=True):
            if expected and expected[-1][0] == regime:
                expected[-1][2] = value
            else:
                expected.append([regime, value, value])
        got = [[s.regime, s.low, s.high] for s in by_axis[axis].segments]
        assert got == expected
        assert by_axis[axis].held == {other: at}
        text = " ".join(found.sentences())
        for (a, _, high), (b, low, _) in zip(expected[:-1], expected[1:], strict=True):
            assert f"{a} | {b} between {format_number(high)} and" in text
            assert short_value(axis, low) in text


def test_no_feasible_run_is_said_plainly(data: object) -> None:
    """Every run invalid: no best run, and the findings say so."""
    summary = data.summary.assign(valid=False)  # type: ignore[attr-defined]
    found = study_findings(replace(data, summary=summary))  # type: ignore[type-var]
    assert found.best is None and found.n_feasible == 0
    assert any(s.startswith("No run qualifies for the objective, the highest mean ROP")
               for s in found.sentences())  # fmt: skip


def test_a_slice_off_the_reference_says_why_it_sits_there(tmp_path: Path) -> None:
    """Without 0 rad/s in the grid, the WOB slice runs at 0.5 rad/s, the frequency nearest
    the reference's 0 rad/s, and says so; the frequency slice at 120 kN (the reference's
    own WOB) needs no such note."""
    data = load_study_data(make_study(tmp_path, frequencies=(0.5, 1.0, 1.5, 2.0)))
    words = study_findings(data).sentences()
    wob = next(w for w in words if w.startswith("Along target WOB"))
    assert f"(ω_ex = {short_value(FREQ, 0.5)}, the swept value nearest the reference's " in wob
    assert short_value(FREQ, 0.0) in wob
    freq = next(w for w in words if w.startswith("Along excitation frequency"))
    assert "nearest the reference" not in freq


def _claimed(region: RegimeRegion, data: object) -> set[tuple[float, float]]:
    """The (frequency, WOB) cells a region's rows say hold its regime, rebuilt from the
    rows' first and last values over the axis values of the summary."""
    assert region.span_axis is not None and region.row_axis is not None
    spans_of = axis_values(data, region.span_axis)  # type: ignore[arg-type]
    rows_of = axis_values(data, region.row_axis)  # type: ignore[arg-type]
    cells = set()
    for row in region.rows:
        for y in rows_of[rows_of.index(row.low) : rows_of.index(row.high) + 1]:
            for lo, hi in row.spans:
                for x in spans_of[spans_of.index(lo) : spans_of.index(hi) + 1]:
                    point = {region.span_axis: x, region.row_axis: y}
                    cells.add((float(point[FREQ]), float(point[WOB])))
    return cells


def _cells(summary: pd.DataFrame, regime: str) -> set[tuple[float, float]]:
    runs = summary[(summary["status"] == "ok") & (summary["regime"] == regime)]
    return {(float(f), float(w)) for f, w in zip(runs[FREQ], runs[WOB], strict=True)}


def _with_corner(data: object) -> object:
    """The fixture with bit bounce at 1.5–2 rad/s and 140 kN: a corner that neither slice
    through the reference (0 rad/s, 120 kN) crosses."""
    summary = data.summary.copy()  # type: ignore[attr-defined]
    corner = (summary["status"] == "ok") & (summary[FREQ] >= 1.5) & (summary[WOB] == 140)
    summary.loc[corner, "regime"] = "bit-bounce"
    return replace(data, summary=summary)  # type: ignore[type-var]


def test_every_regime_is_placed_over_the_whole_map(data: object) -> None:
    """Each regime but the commonest: the cells its rows name are exactly the finished runs
    of that regime in the summary; the commonest holds in every other finished run; the
    sentences give each row's values and the run counts."""
    data = _with_corner(data)
    summary = data.summary  # type: ignore[attr-defined]
    found = study_findings(data)  # type: ignore[arg-type]
    ok = summary[summary["status"] == "ok"]
    counts = ok["regime"].value_counts()
    assert [r.regime for r in found.regions][-1] == counts.idxmax()
    assert {r.regime for r in found.regions} == set(counts.index)
    text = " ".join(found.sentences())
    for region in found.regions:
        assert region.n_runs == counts[region.regime]
        if region.rest:
            others = sum(r.n_runs for r in found.regions if not r.rest)
            assert region.n_runs == len(ok) - others
            assert f"{region.regime.capitalize()} ({region.n_runs} runs) in every other" in text
            continue
        assert _claimed(region, data) == _cells(summary, region.regime)
        sentence = region.sentence()
        assert sentence in text and sentence.startswith(
            f"{region.regime.capitalize()} ({region.n_runs} run"
        )
        for row in region.rows:
            assert short_value(region.row_axis, row.high) in sentence  # type: ignore[arg-type]
            for lo, hi in row.spans:
                assert short_value(region.span_axis, hi) in sentence  # type: ignore[arg-type]
                assert format_number(lo) in sentence


def test_a_regime_away_from_the_reference_slices_is_still_said(data: object) -> None:
    """The bit-bounce corner (1.5–2 rad/s at 140 kN) and the fixture's bouncing run (1 rad/s,
    80 kN) lie on neither slice through the reference (0 rad/s, 120 kN), so no sentence
    along an axis names them; the regions say where they are."""
    found = study_findings(_with_corner(data))  # type: ignore[arg-type]
    along = [s for s in found.sentences() if s.startswith("Along")]
    assert along and not any("bit-bounce" in s for s in along)
    bounce = next(r for r in found.regions if r.regime == "bit-bounce")
    assert bounce.sentence() == (
        "Bit-bounce (3 runs): ω_ex = 1 rad/s at WOB = 80 kN; 1.5–2 rad/s at WOB = 140 kN."
    )


def test_a_region_too_ragged_for_rows_gets_its_extent(data: object, monkeypatch) -> None:
    """With no rows allowed (MAX_ROWS = 0), and for a design with two runs in one cell,
    each regime is given as the lowest and highest value of each axis where it occurs."""
    monkeypatch.setattr(regions_module, "MAX_ROWS", 0)
    summary = data.summary  # type: ignore[attr-defined]
    found = study_findings(data)  # type: ignore[arg-type]
    doubled = pd.concat([summary, summary.iloc[[0]].assign(run_id="copy")], ignore_index=True)
    monkeypatch.setattr(regions_module, "MAX_ROWS", 6)
    twice = study_findings(replace(data, summary=doubled))  # type: ignore[type-var]
    for regions, frame in ((found.regions, summary), (twice.regions, doubled)):
        ok = frame[frame["status"] == "ok"]
        for region in (r for r in regions if not r.rest):
            assert region.span_axis is None and not region.rows
            runs = ok[ok["regime"] == region.regime]
            for axis in (FREQ, WOB):
                low, high = runs[axis].min(), runs[axis].max()
                assert region.extent[axis] == (low, high)
            assert " only within " in region.sentence()
            assert short_value(WOB, runs[WOB].max()) in region.sentence()


def test_one_regime_or_one_axis_needs_no_regions(tmp_path: Path) -> None:
    """Every run oscillating: no region sentence (the counts say it); a study of one swept
    axis is said in full by its sentence along that axis."""
    data = load_study_data(make_study(tmp_path / "a"))
    same = replace(data, summary=data.summary.assign(regime="oscillating"))
    assert study_findings(same).regions == ()
    single = load_study_data(make_study(tmp_path / "b", wobs=(120,)))
    assert study_findings(single).regions == ()


def test_the_objective_is_worded_for_an_engineer(data: object) -> None:
    """No column name or `is true` in the findings: the default objective reads as the
    highest mean ROP among the runs that are valid, do not stall and are not stick-slip;
    bounds carry their units."""
    text = " ".join(study_findings(data).sentences())  # type: ignore[arg-type]
    for raw in ("rop_mean_m_h", "is true", "is false", "not in {", "maximize"):
        assert raw not in text
    assert objective_words(DEFAULT_OBJECTIVE) == (
        "the highest mean ROP (of those within 0.1 % of it, the smallest ROP std. dev.) "
        "among the finished runs that are valid (settled, and the WOB "
        "never zero on a locked bit), do not stall, are not in the stick-slip regime, have "
        "a ROP spread / mean ROP of at most 0.25, have a stick-slip severity of at most "
        "1.2, have a WOB swing / mean WOB of at most 1 and have a lift-off margin (min / "
        "mean WOB) of at least 0.25"
    )
    assert constraint_words(Constraint("stick_slip_severity", max=0.8)) == (
        "have a stick-slip severity of at most 0.8"
    )
    assert constraint_words(Constraint("rop_mean_m_h", min=15, max=20)) == (
        "have a mean ROP of 15–20 m/h"
    )
    assert constraint_words(Constraint("oscillation_period_s", min=5)).endswith("at least 5 s")
    assert constraint_words(Constraint("regime", one_of=("smooth", "oscillating"))) == (
        "are in the smooth or oscillating regime"
    )
    minimize = parse_objective({"minimize": "stick_slip_severity", "subject_to": {}})
    assert objective_words(minimize, 7) == (
        "the lowest stick-slip severity among the 7 finished runs that are valid (settled, "
        "and the WOB never zero on a locked bit) and do not stall"
    )


def test_the_count_of_doubtful_runs_has_its_own_grammar() -> None:
    from pipeline.report.words.findings import _finished_runs

    assert _finished_runs(1) == "1 finished run is"
    assert _finished_runs(13) == "13 finished runs are"


def test_a_gain_below_the_digits_shown_is_said_so() -> None:
    """Best 17.34009 against reference 17.34 m/h: both print as 17.34, so the gain reads
    "within 0.01 m/h of the reference", not "+8.7e-05 m/h"; a gain that shows keeps its
    value and percentage."""
    from pipeline.report.words.findings import Findings, RunPoint

    def findings(best: float) -> str:
        ref = RunPoint("r", {"rock.wob_kn": 100.0}, "smooth", 17.34)
        top = RunPoint("b", {"rock.wob_kn": 120.0}, "smooth", best)
        done = Findings(
            n_runs=2, n_ok=2, n_failed=0, n_invalid=0, n_stalled=0, n_unsettled=0,
            n_bit_bounce=0, failure_reasons=(), regime_counts=(("smooth", 2),), along=(),
            regions=(), reference=ref, best=top, n_feasible=2, objective_text="x",
            best_text="the highest mean ROP", metric="rop_mean_m_h", sense="max",
        )  # fmt: skip
        return done._best_sentence()

    tiny = findings(17.34 + 8.713e-5)
    assert "within 0.01 m/h of the reference, +0.0005 %" in tiny, tiny
    assert "e-05" not in tiny and "no real gain" in tiny
    shown = findings(17.74)
    assert "+0.4 m/h, +2.31 % against the reference" in shown, shown


def test_regimes_under_each_condition_match_the_summary(tmp_path: Path) -> None:
    """Frequency × WOB maps under three k_p: one sentence per k_p whose shares are the
    summary's regime counts; with nine k_p only the least and most stick-slip are named;
    a study whose axes are all on the map has no such lines."""
    from pipeline.report.words.conditions import condition_regimes, condition_sentences
    from pipeline.report.words.labels import point_label

    data = load_study_data(make_study(tmp_path, "kp", kp_values=(100.0, 200.0, 400.0)))
    ok = data.ok
    (x, y), conditions = condition_regimes(data)
    assert (x, y) == (FREQ, WOB)
    assert [c.values["top_drive.kp"] for c in conditions] == [100.0, 200.0, 400.0]
    for condition in conditions:
        runs = ok[ok["top_drive.kp"] == condition.values["top_drive.kp"]]
        assert condition.n_runs == len(runs)
        expected = runs["regime"].value_counts(normalize=True).to_dict()
        assert dict(condition.shares) == pytest.approx(expected)
    lines = condition_sentences(data)
    assert lines[0] == (
        "Regimes over the excitation frequency ω_ex × target WOB map under each of its 3 "
        "conditions:"
    )
    first = conditions[0]
    where = point_label(["top_drive.kp"], [100.0])
    shares = ", ".join(f"{format_number(100 * s, 2)} % {r}" for r, s in first.shares)
    assert lines[1] == f"With {where} ({first.n_runs} runs): {shares}."
    assert [r for r, _ in first.shares] == [
        r for r in ("bit-bounce", "stalled", "stick-slip", "oscillating", "smooth") if r in
        dict(first.shares)
    ]  # fmt: skip
    assert lines[1] in study_findings(data).sentences()

    many = load_study_data(
        make_study(tmp_path, "many", kp_values=tuple(50.0 * k for k in range(1, 10)))
    )
    (_, _), conditions = condition_regimes(many)
    assert len(conditions) == 9
    lead, least, most = condition_sentences(many)
    low = min(conditions, key=lambda c: c.share("stick-slip"))
    high = max(conditions, key=lambda c: c.share("stick-slip"))
    assert (least, most) == (low.sentence(), high.sentence())
    assert f"stick-slip ranges from {format_number(100 * low.share('stick-slip'), 2)} %" in lead

    plain = load_study_data(make_study(tmp_path, "plain"))
    assert condition_sentences(plain) == []


def test_mesh_convergence_is_read_off_the_summary(data: object) -> None:
    """Element counts 3..20 with mean ROP = r (1 + 0.05 / n): within 1 % of the 20-element
    value from 5 elements on (3 is 1.4 % off); a metric that never changes converges from
    the coarsest; the reference 7 elements deviate by 0.05 (1/7 − 1/20) / (1 + 0.05/20)."""
    from pipeline.report.words.convergence import convergence_sentence, mesh_convergence

    counts = {0.0: 3, 0.5: 5, 1.0: 7, 1.5: 10, 2.0: 20}
    summary = data.summary.copy()  # type: ignore[attr-defined]
    summary["status"] = "ok"  # every count of every WOB (a failed coarse run would hide it)
    summary["string.n_elements"] = summary[FREQ].map(counts)
    n = summary["string.n_elements"].astype(float)
    summary["rop_mean_m_h"] = summary[WOB] / 10.0 * (1.0 + 0.05 / n)
    for name in ("stick_slip_severity", "oscillation_period_s", "bit_rpm_max", "wob_std_kn"):
        summary[name] = summary[WOB] / 100.0
    axes = {"string.n_elements": tuple(counts.values()), WOB: data.axes[WOB]}  # type: ignore[attr-defined]
    meshes = replace(data, summary=summary, axes=axes)
    finest, reference, found = mesh_convergence(meshes)  # type: ignore[arg-type]
    assert (finest, reference) == (20, 7)
    by_metric = {c.metric: c for c in found}
    assert by_metric["rop_mean_m_h"].from_elements == 5
    assert by_metric["stick_slip_severity"].from_elements == 3
    expected = 0.05 * (1 / 7 - 1 / 20) / (1 + 0.05 / 20)
    assert by_metric["rop_mean_m_h"].reference_error == pytest.approx(expected)
    sentence = convergence_sentence(meshes)  # type: ignore[arg-type]
    assert "at every element count from 5 for mean ROP, 3 for stick-slip severity" in sentence
    assert f"largest deviation is {format_number(100 * expected, 2)} % (mean ROP)" in sentence
    assert sentence in study_findings(meshes).sentences()  # type: ignore[arg-type]
    assert convergence_sentence(data) == ""  # type: ignore[arg-type]


def test_a_best_run_near_lift_off_is_said_so(data: object) -> None:
    """The best run's lowest WOB at 1.7 kN of a 120-kN mean: the default limits keep it from
    being best (lift-off margin 1.4 % < 25 %); under an objective without them the best
    sentence adds how close to lift-off it is; a bit off bottom at times is at the edge
    of bit bounce; a WOB that stays above a tenth of its mean adds nothing."""
    from pipeline.report.data.choices import lift_off_margin

    summary = data.summary.copy()  # type: ignore[attr-defined]
    no_limits = parse_objective(
        {"maximize": "rop_mean_m_h", "subject_to": {"regime": {"not_in": ["stick-slip"]}}}
    )
    best = _expected_best(summary, limits=False)
    position = summary.index[summary["run_id"] == best["run_id"]][0]
    summary.loc[position, ["wob_min_kn", "wob_mean_kn"]] = [1.7, 120.0]
    limited = study_findings(replace(data, summary=summary))  # type: ignore[arg-type]
    assert limited.best is not None and limited.best.run_id != best["run_id"]
    found = study_findings(replace(data, summary=summary, objective=no_limits))  # type: ignore[arg-type]
    margin = (
        " Its WOB falls to 1.7 kN, 1.4 % of its mean (120 kN): close to the bit leaving the rock."
    )
    assert found.best_margin == margin
    (sentence,) = [s for s in found.sentences() if s.startswith("The highest mean ROP")]
    assert sentence.endswith("." + margin)
    row = pd.Series({"wob_min_kn": 0.0, "wob_mean_kn": 120.0, "off_bottom_fraction": 0.00083})
    assert lift_off_margin(row) == (
        " Its bit is off bottom for 0.083 % of the window: at the edge of bit bounce."
    )
    assert lift_off_margin(pd.Series({"wob_min_kn": 13.0, "wob_mean_kn": 120.0})) == ""
    assert lift_off_margin(pd.Series({"regime": "smooth"})) == ""
    assert study_findings(data).best_margin == ""  # type: ignore[arg-type]


def test_regime_rank_puts_an_unknown_regime_after_the_worst() -> None:
    """The metrics' regimes rank 0 … 4 mildest first; a regime they do not name ranks 5, so
    the worst of a cell's runs is that one (it is not hidden behind a milder known regime),
    lists put it last, and a map has no colour code for it."""
    from pipeline.report.data.regimes import by_rank, regime_codes, regime_rank, worst_regime

    assert [regime_rank(r) for r in REGIMES] == list(range(len(REGIMES)))
    assert regime_rank("whirl") == regime_rank(None) == len(REGIMES)
    assert worst_regime(["smooth", "whirl", "stick-slip"]) == "whirl"
    assert worst_regime(["stick-slip", "smooth", "oscillating"]) == "stick-slip"
    assert by_rank(["whirl", "stick-slip", "smooth"]) == ["smooth", "stick-slip", "whirl"]
    codes = regime_codes(pd.Series(["smooth", "bit-bounce", "whirl"]))
    assert codes.iloc[:2].tolist() == [0.0, 4.0] and np.isnan(codes.iloc[2])


def test_value_with_unit_and_word_lists() -> None:
    """``with_unit`` adds a unit only where there is one and a number to carry it; lists join
    with the conjunction asked."""
    from pipeline.report.words.labels import and_list, with_unit

    assert with_unit("120", "rock.wob_kn") == "120 kN"
    assert with_unit("0.9", "stick_slip_severity") == "0.9"  # dimensionless
    assert with_unit("–", "rock.wob_kn") == "–"  # missing
    assert with_unit("smooth", "regime") == "smooth"  # no unit
    assert and_list(["a"]) == "a"
    assert and_list(["a", "b", "c"]) == "a, b and c"
    assert and_list(["a", "b"], "or") == "a or b"
