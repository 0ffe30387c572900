"""The headline: the study's answer in three to five sentences, first in the HTML (before
the contents), on the PDF's first page, in ``headline.json`` (which the index shows) and
at the end of ``pipeline study``; and the advice it is made of (which limits bound the
choice, the grid's edge, effects against the reference), each number recomputed here."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from pipeline import storage
from pipeline.report import build_report, load_study_data
from pipeline.report.data.choices import ranking_frame
from pipeline.report.words.advice import (
    binding_sentence,
    edge_sentence,
    effect_sentence,
    effects,
    given_axes,
    given_sentence,
    like_with_like_sentence,
    recommendation,
    same_point_reference,
)
from pipeline.report.words.headline import headline_sentences
from pipeline.report.words.labels import format_number
from pipeline.study.objective import rank
from tests.test_report import make_study

FREQ, WOB = "excitation.frequency_rad_s", "rock.wob_kn"


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("results")
    directory = make_study(root)
    output = build_report("fixture", results_root=root)
    return {"root": root, "dir": directory, "output": output}


@pytest.fixture
def data(tmp_path: Path) -> Any:
    return load_study_data(make_study(tmp_path))


def test_headline_opens_the_html_states_the_pdf_first_page_and_feeds_the_index(
    built: dict[str, Any],
) -> None:
    """3–5 sentences; in the HTML before the contents; every one on the PDF's first page;
    headline.json holds the same list, and results/index.html shows it."""
    from pypdf import PdfReader

    from pipeline.api import write_study_index

    output = built["output"]
    headline = list(output.headline)
    assert 3 <= len(headline) <= 5
    html = output.html.read_text(encoding="utf-8")
    assert html.index('id="answer"') < html.index('id="contents"')
    assert headline[0].split(" (run ")[0] in html
    first = " ".join(PdfReader(str(output.pdf)).pages[0].extract_text().split())
    assert "In short" in first
    for sentence in headline:
        assert " ".join(sentence.split())[:60] in first, sentence
    saved = json.loads(storage.headline_path(built["dir"]).read_text(encoding="utf-8"))
    assert saved == headline
    index = write_study_index(built["root"], built["root"] / "no-studies").read_text()
    assert headline[-1] in index


def test_the_answer_names_the_objectives_best_run_and_the_counts(data: Any) -> None:
    """The first sentence names the run :func:`rank` puts first, with its mean ROP; the last
    counts the valid, not valid and failed runs of the summary."""
    sentences = headline_sentences(data)
    best = rank(ranking_frame(data)[0], data.objective).iloc[0]
    assert sentences[0].startswith("Recommended: ")
    assert f"(run {best['run_id']})" in sentences[0]
    assert f"mean ROP {format_number(float(best['rop_mean_m_h']))} m/h" in sentences[0]
    ok = data.summary[data.summary["status"] == "ok"]
    failed = int((data.summary["status"] != "ok").sum())
    valid = int(ok["valid"].map(bool).sum()) if "valid" in ok.columns else len(ok)  # the
    # fixture predates the flags: every finished run counts as valid
    assert sentences[-1].startswith(f"{len(data.summary)} runs: {valid} valid")
    assert f", {failed} failed;" in sentences[-1]


def test_no_qualifying_run_is_said_so(data: Any) -> None:
    """Limits no run meets: no recommendation, and the sentence says why."""
    from pipeline.study.objective import parse_objective

    impossible = parse_objective(
        {"maximize": "rop_mean_m_h", "subject_to": {"rop_mean_m_h": {"min": 1e6}}}
    )
    sentences = headline_sentences(replace(data, objective=impossible))
    assert sentences[0].startswith("No run is recommended")
    assert "No valid run meets every limit" in " ".join(sentences)


def test_binding_limits_count_the_faster_runs_that_break_each(data: Any) -> None:
    """The faster valid runs that miss the limits: their number and, per limit, how many
    break it, recomputed from the columns."""
    summary = data.summary.copy()
    ok = summary["status"] == "ok"
    fastest = summary[ok]["rop_mean_m_h"].astype(float).idxmax()
    summary.loc[fastest, "rop_cv"] = 0.9  # the fastest run swings its ROP by 90 % of its mean
    data = replace(data, summary=summary)
    advice = recommendation(data)
    sentence = binding_sentence(data, advice)
    best_rop = float(advice.best["rop_mean_m_h"])
    pool = advice.believable
    faster = pool[pool["rop_mean_m_h"].astype(float) > best_rop]
    faster = faster[~faster["run_id"].isin(advice.ranked["run_id"])]
    assert summary.loc[fastest, "run_id"] in set(faster["run_id"])
    n = len(faster)
    assert sentence.startswith(f"The limits bound the choice: {n} valid run")
    spread = int((faster["rop_cv"].astype(float) > 0.25).sum())
    assert f"{spread} {'has' if spread == 1 else 'have'} a ROP spread / mean ROP above 0.25" in (
        sentence
    )


def test_a_best_run_on_the_grids_edge_says_which_way_to_extend(data: Any) -> None:
    """The best run at the highest frequency swept: the sentence names that edge and the
    direction; a best run inside the grid gets none."""
    best = recommendation(data).best
    assert best is not None
    values = sorted(data.summary[FREQ].unique())
    text = edge_sentence(data, best)
    at_edge = best[FREQ] in (values[0], values[-1]) or best[WOB] in (
        min(data.summary[WOB]),
        max(data.summary[WOB]),
    )
    assert bool(text) == at_edge
    inner = best.copy()
    inner[FREQ], inner[WOB] = values[1], sorted(data.summary[WOB].unique())[1]
    assert edge_sentence(data, inner) == ""
    high = best.copy()
    high[FREQ] = values[-1]
    sentence = edge_sentence(data, high)
    assert "on the edge of the grid" in sentence
    assert f"ω_ex above {format_number(float(values[-1]))} rad/s" in sentence


def test_effects_against_the_reference_are_the_extremes_of_the_valid_runs(data: Any) -> None:
    """ROP spread: its lowest among valid runs that keep the reference's mean ROP (within
    1 %), and its highest, each with the change in per cent against the reference run."""
    advice = recommendation(data)
    (spread,) = [e for e in effects(data, advice) if e.metric == "rop_std_m_h"]
    ref = advice.reference
    pool = advice.believable
    keeps = pool[pool["rop_mean_m_h"].astype(float) >= 0.99 * float(ref["rop_mean_m_h"])]
    assert spread.reference == pytest.approx(float(ref["rop_std_m_h"]))
    assert spread.high["run_id"] == pool.loc[pool["rop_std_m_h"].astype(float).idxmax(), "run_id"]
    if len(keeps):
        low = keeps.loc[keeps["rop_std_m_h"].astype(float).idxmin()]
        assert spread.low is not None and spread.low["run_id"] == low["run_id"]
        change = 100 * (float(low["rop_std_m_h"]) / float(ref["rop_std_m_h"]) - 1)
        assert spread.change(spread.low) == pytest.approx(change)
    sentence = effect_sentence(data, spread)
    assert sentence.startswith(
        f"ROP spread (std. dev.) against the reference run "
        f"({format_number(float(ref['rop_std_m_h']))} m/h)"
    )


def test_condition_axis_is_compared_at_the_same_operating_point(tmp_path: Path) -> None:
    """A controller axis: the sentence lists each controller at the recommended run's
    frequency and WOB, with that run's own numbers."""
    data = load_study_data(make_study(tmp_path))
    summary = data.summary.copy()
    summary["top_drive.controller"] = np.where(summary.index % 2 == 0, "pi", "softspeed")
    twin = summary.copy()
    twin["top_drive.controller"] = np.where(summary.index % 2 == 0, "softspeed", "pi")
    twin["run_id"] = twin["run_id"] + "x"
    twin["rop_mean_m_h"] = twin["rop_mean_m_h"].astype(float) * 0.9
    both = pd.concat([summary, twin], ignore_index=True)
    axes = {**data.axes, "top_drive.controller": ("pi", "softspeed")}
    data = replace(data, summary=both, axes=axes)
    advice = recommendation(data)
    sentence = like_with_like_sentence(data, advice)
    best = advice.best
    assert best is not None
    assert sentence.startswith(
        f"At the recommended operating point (ω_ex = {format_number(float(best[FREQ]))} rad/s"
    )
    same = both[(both[FREQ] == best[FREQ]) & (both[WOB] == best[WOB]) & (both["status"] == "ok")]
    ref = advice.reference
    twin = same_point_reference(data, advice)
    if best["top_drive.controller"] == ref["top_drive.controller"]:
        assert twin is None
    else:  # the answer compares with the reference's controller at the same point
        assert twin is not None
        assert twin["top_drive.controller"] == ref["top_drive.controller"]
        assert (twin[FREQ], twin[WOB]) == (best[FREQ], best[WOB])
        answer = headline_sentences(data)[0]
        assert f"against {ref['top_drive.controller']} at the same point" in answer
    for _, row in same.iterrows():
        assert (
            f"{row['top_drive.controller']}: {format_number(float(row['rop_mean_m_h']))} m/h"
            in (sentence)
        )


def test_a_rock_axis_is_a_condition_not_a_setting(tmp_path: Path) -> None:
    """A study that sweeps the rock's ε: the headline does not advise a rock. It says the
    recommendation holds at the recommended run's ε and names, for each other ε, the best
    run within the limits there (the objective's ranking restricted to that ε)."""
    data = load_study_data(make_study(tmp_path))
    summary = data.summary.copy()
    summary["rock.eps_rad_s"] = 2.0
    twin = summary.copy()
    twin["rock.eps_rad_s"] = 0.5
    twin["run_id"] = twin["run_id"] + "x"
    twin["rop_mean_m_h"] = twin["rop_mean_m_h"].astype(float) * 0.8
    both = pd.concat([summary, twin], ignore_index=True)
    data = replace(data, summary=both, axes={**data.axes, "rock.eps_rad_s": (0.5, 2.0)})
    assert given_axes(data) == ["rock.eps_rad_s"]
    advice = recommendation(data)
    best = advice.best
    assert best is not None and float(best["rock.eps_rad_s"]) == 2.0  # the faster rock
    sentence = given_sentence(data, advice)
    assert sentence.startswith("ε is a condition of the rock or the model, not a setting")
    assert "the recommendation holds at ε = 2 rad/s" in sentence
    at_other = advice.ranked[advice.ranked["rock.eps_rad_s"] == 0.5]
    if len(at_other):
        assert f"(run {at_other.iloc[0]['run_id']})" in sentence
    else:
        assert "no run under another value is within the limits" in sentence
    assert sentence in headline_sentences(data)
    plain = load_study_data(make_study(tmp_path / "plain"))
    assert given_axes(plain) == [] and given_sentence(plain, recommendation(plain)) == ""


def test_axis_effects_are_the_medians_of_the_valid_runs_at_each_value(data: Any) -> None:
    """Along the frequency axis: the median ROP spread of the valid runs at each frequency,
    its lowest and highest against the reference run's, in per cent, at the value named."""
    from pipeline.report.data.choices import valid_mask
    from pipeline.report.words.advice import axis_effect_sentence, percent_words

    advice = recommendation(data)
    ref = advice.reference
    sentence = axis_effect_sentence(data, FREQ, ref)
    ok = data.ok[valid_mask(data.ok)]
    medians = ok.groupby(FREQ)["rop_std_m_h"].median()
    change = 100 * (medians / float(ref["rop_std_m_h"]) - 1)
    high = medians.idxmax()
    assert sentence.startswith("Along excitation frequency ω_ex (medians of the valid runs")
    if abs(change[high]) >= 1:
        assert (
            f"highest {format_number(float(medians[high]))} m/h ({percent_words(change[high])}) "
            f"at {format_number(float(high))} rad/s"
        ) in sentence
    share = data.ok.groupby(FREQ)["regime"].agg(lambda r: (r == "stick-slip").mean())
    if share.max() == share.min():
        assert "in stick-slip throughout" in sentence
    else:
        assert f"to {format_number(100 * float(share.max()), 2)} %" in sentence


def test_the_front_sentence_matches_the_pareto_front(data: Any) -> None:
    """On the front when :func:`pareto_front` lists the recommended run; else the count of
    valid runs at least as fast with no more severity."""
    from pipeline.report.words.advice import front_sentence
    from pipeline.study.objective import pareto_front

    advice = recommendation(data)
    best = advice.best
    front = pareto_front(ranking_frame(data)[0])
    sentence = front_sentence(data, advice)
    if best["run_id"] in set(front["run_id"]):
        assert sentence.startswith("The recommended run is on the Pareto front")
    else:
        pool = advice.believable
        n = int(
            (
                (pool["rop_mean_m_h"].astype(float) >= float(best["rop_mean_m_h"]))
                & (pool["stick_slip_severity"].astype(float) <= float(best["stick_slip_severity"]))
                & (pool["run_id"] != best["run_id"])
            ).sum()
        )
        assert f": {n} valid run" in sentence


def test_pipeline_study_ends_with_the_headline(
    built: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    """`pipeline study` prints 'In short:' and the same sentences the report opens with."""
    from pipeline.cli.study import print_headline

    print_headline(built["dir"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "In short:"
    assert [line.removeprefix("  • ") for line in lines[1:]] == list(built["output"].headline)


def test_a_reference_outside_the_limits_is_said_so(data: Any) -> None:
    """The answer adds that the reference itself is outside the limits exactly when the
    objective does not rank it (the fixture's reference is in stick-slip); with its ROP
    spread raised to 90 % of its mean as well, still so."""
    advice = recommendation(data)
    ref = advice.reference
    outside = not advice.ranked["run_id"].eq(ref["run_id"]).any()
    answer = headline_sentences(data)[0]
    assert ("is outside the limits." in answer) == outside
    if outside and isinstance(ref.get("regime"), str):
        assert f"The reference run itself, {ref['regime']}, is outside the limits." in answer
    summary = data.summary.copy()
    summary.loc[summary["run_id"] == ref["run_id"], "rop_cv"] = 0.9
    answer = headline_sentences(replace(data, summary=summary))[0]
    assert answer.endswith("is outside the limits.")
