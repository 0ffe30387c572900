"""Numbers the README and docs/ quote from the shipped studies are what those studies give.

Where a number comes from a study's definition (run counts, durations, run ids), it is
checked against ``studies/*.yaml``. Where it comes from results CI does not compute
(``freq_sweep`` takes minutes), the test computes just the runs the sentence is about,
which are the same runs, with the same ids, as in the whole study.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import re
from pathlib import Path

import pytest
import yaml

from pipeline.cli import main as cli_main
from pipeline.execution.point import simulate_params
from pipeline.execution.runner import run_study
from pipeline.study.spec import load_study
from pipeline.study.types import RunSpec

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _text(name: str) -> str:
    return (ROOT / name).read_text(encoding="utf-8")


def _fenced(text: str, opening: str) -> list[str]:
    """The bodies of the fenced blocks of ``text`` whose opening line is ``opening``."""
    return re.findall(rf"^{re.escape(opening)}\n(.*?)^```$", text, re.M | re.S)


def test_readmes_study_is_the_shipped_file() -> None:
    """The README's one study is studies/freq_sweep.yaml, verbatim, with the runs it says."""
    readme = _text("README.md")
    (block,) = _fenced(readme, "```yaml")
    assert block == (STUDIES / "freq_sweep.yaml").read_text(encoding="utf-8")
    runs = len(load_study(STUDIES / "freq_sweep.yaml").runs)
    assert f"runs the study's {runs} simulations" in " ".join(readme.split())


def test_no_page_quotes_a_test_count() -> None:
    """A count of tests changes with every commit that adds one: no page quotes one."""
    for path in DOCS:
        found = re.findall(r"\b\d[\d  ]*\s+tests\b", path.read_text(encoding="utf-8"))
        assert not found, (path.name, found)


def test_quoted_run_ids_are_runs_of_the_study_they_name() -> None:
    """Every 16-hex run id in the pages is a run of the shipped study named just before it,
    at the parameters quoted beside it (``freq_sweep``'s recommended run at 0.3 rad/s, 25 kN)."""
    quoted = 0
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        for match in re.finditer(r"\b[0-9a-f]{16}\b", text):
            names = re.findall(r"`([a-z_]+)`", text[max(0, match.start() - 300) : match.start()])
            studies = [n for n in names if (STUDIES / f"{n}.yaml").exists()]
            assert studies, (path.name, match.group(0), "names no shipped study before it")
            ids = {r.run_id: r for r in load_study(STUDIES / f"{studies[-1]}.yaml").runs}
            assert match.group(0) in ids, (path.name, match.group(0), studies[-1])
            quoted += 1
    assert quoted >= 1


def test_the_metrics_version_quoted_is_the_codes() -> None:
    """reliability.md names the metrics' version the results store."""
    from pipeline.metrics.names import METRICS_VERSION

    text = " ".join(_text("docs/reliability.md").split())
    assert f"(`METRICS_VERSION`, now {METRICS_VERSION})" in text


def _run_length_rows() -> list[list[str]]:
    text = _text("docs/studies.md")
    head = text.index("| study | runs | duration (before) |")
    table = text[head:].split("\n\n", 1)[0].splitlines()[2:]
    return [[cell.strip() for cell in row.strip("|").split("|")] for row in table]


def _expected_runs(name: str) -> int:
    """Runs of a shipped study from its definition (a sensitivity design: n (D + 2))."""
    data = yaml.safe_load((STUDIES / f"{name}.yaml").read_text(encoding="utf-8"))
    if "sensitivity" in data:
        section = data["sensitivity"]
        return int(section["n"]) * (len(section["ranges"]) + 2)
    return len(load_study(STUDIES / f"{name}.yaml").runs)


def test_shipped_study_list_gives_each_studys_run_count() -> None:
    """docs/studies.md's list of shipped studies: every study file is named, with the
    number of runs its definition gives (an optimization's evaluations aside)."""
    text = _text("docs/studies.md")
    section = text[text.index("## The shipped studies") : text.index("### What `bounce_map`")]
    section = " ".join(section.split())
    named = dict(re.findall(r"`([a-z_0-9]+)` \((\d[\d  ]*)", section))
    assert set(named) | {"optimize_excitation"} == {p.stem for p in STUDIES.glob("*.yaml")}
    for name, runs in named.items():
        assert int(runs.replace(" ", "").replace(" ", "")) == _expected_runs(name), name


def test_run_length_table_matches_the_study_files() -> None:
    """docs/studies.md's run-length table: each study's run count and duration are its
    file's (an optimization's evaluations depend on its search and are not checked)."""
    rows = _run_length_rows()
    assert len(rows) >= 12
    for study, runs, duration, *_ in rows:
        name = study.strip("`")
        data = yaml.safe_load((STUDIES / f"{name}.yaml").read_text(encoding="utf-8"))
        seconds = float(re.match(r"(\d+)", duration).group(1))  # type: ignore[union-attr]
        if "sweep" in data:  # each step lasts the base duration
            assert "steps" in duration
        assert seconds == float(data["base"]["simulation.duration_s"]), name
        if "optimize" not in data:
            assert int(runs.replace(" ", "").replace(" ", "")) == _expected_runs(name), name


# ---------------------------------------------------------------- freq_sweep, computed


def _readme_query() -> tuple[str, list[str]]:
    """The README's SQL and the output lines printed under it."""
    block = next(b for b in _fenced(_text("README.md"), "```sh") if "make query" in b)
    sql = re.search(r"SQL='(.*?)'\n", block, re.S).group(1)  # type: ignore[union-attr]
    output = block[block.index("'\n", block.index("SQL='")) + 2 :].rstrip("\n").splitlines()
    return " ".join(sql.split()), output


def _freq_sweep_runs(pairs: set[tuple[float, float]]) -> list[RunSpec]:
    spec = load_study(STUDIES / "freq_sweep.yaml")
    return [
        run
        for run in spec.runs
        if (
            round(float(run.overrides["excitation.frequency_rad_s"]), 6),
            float(run.overrides["excitation.amplitude_kn"]),
        )
        in pairs
    ]


#: The runs the docs quote from freq_sweep: the README query's eight (0.25 and 0.3 rad/s
#: at every amplitude), the best run of results.md's findings (1.3 rad/s, 25 kN) and the
#: run in doubt it names (1.5 rad/s, 40 kN).
QUOTED = {(f, a) for f in (0.25, 0.3) for a in (0.0, 10.0, 25.0, 40.0)} | {(1.3, 25.0), (1.5, 40.0)}


@pytest.fixture(scope="module")
def freq_sweep_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    spec = load_study(STUDIES / "freq_sweep.yaml")
    runs = _freq_sweep_runs(QUOTED)
    assert len(runs) == len(QUOTED)
    root = tmp_path_factory.mktemp("results")
    outcome = run_study(
        dataclasses.replace(spec, runs=tuple(runs)), results_root=root, jobs=2, progress=False
    )
    assert outcome.ok == len(runs)
    return root


@pytest.mark.slow
def test_readmes_query_prints_what_the_readme_shows(freq_sweep_results: Path) -> None:
    """``pipeline query freq_sweep`` with the README's SQL, over the very runs it selects,
    prints the README's output line for line."""
    sql, expected = _readme_query()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = cli_main(["query", "freq_sweep", sql, "--results", str(freq_sweep_results)])
    assert status == 0
    assert out.getvalue().rstrip("\n").splitlines() == expected


@pytest.mark.slow
def test_findings_quoted_from_freq_sweep(freq_sweep_results: Path) -> None:
    """results.md quotes freq_sweep's recommended run (0.3 rad/s, 25 kN: mean ROP 17.34 m/h,
    ROP spread 1.566 m/h against the reference's 3.274 m/h), within every default limit,
    and the fastest valid run (+1.02 % mean ROP at 1.3 rad/s, 25 kN, ROP spread 11.17 m/h,
    its WOB falling to 2.7 kN, 2.2 % of its mean), which breaks three of them."""
    import pandas as pd

    from pipeline.study.objective import VIBRATION_LIMITS, Constraint

    runs = pd.read_parquet(freq_sweep_results / "freq_sweep" / "summary.parquet")
    at = {
        (round(float(f), 6), float(a)): row
        for f, a, row in zip(
            runs["excitation.frequency_rad_s"],
            runs["excitation.amplitude_kn"],
            runs.to_dict("records"),
            strict=True,
        )
    }
    reference, fastest, chosen = at[(0.25, 0.0)], at[(1.3, 25.0)], at[(0.3, 25.0)]
    text = " ".join(_text("docs/results.md").split())
    gain = 100 * (chosen["rop_mean_m_h"] / reference["rop_mean_m_h"] - 1)
    assert "Recommended: ω_ex = 0.3 rad/s, A_ex = 25 kN" in text
    assert f"mean ROP {chosen['rop_mean_m_h']:.2f} m/h (+{gain:.3f} % against the reference" in (
        text
    )
    assert f"ROP spread {chosen['rop_std_m_h']:.3f} m/h (reference " in text
    assert f"(reference {reference['rop_std_m_h']:.3f} m/h)" in text

    def breaks(row: dict[str, object]) -> list[Constraint]:
        frame = pd.DataFrame([row])
        return [c for c in VIBRATION_LIMITS if not bool(c.holds(frame).iloc[0])]

    assert breaks(chosen) == [] and chosen["valid"]
    gain = 100 * (fastest["rop_mean_m_h"] / reference["rop_mean_m_h"] - 1)
    assert f"+{gain:.2f} % at 1.3 rad/s and 25 kN" in text
    assert f"largest ROP spread of the valid runs, {fastest['rop_std_m_h']:.2f} m/h" in text
    share = 100 * fastest["wob_min_kn"] / fastest["wob_mean_kn"]
    assert f"WOB falls to {fastest['wob_min_kn']:.1f} kN, {share:.1f} % of its mean" in text
    assert len(breaks(fastest)) == 3 and "it breaks three limits" in text
    assert fastest["valid"]


# ------------------------------------------------------- the paper table, computed

#: docs/validation.md's paper table: column → metric (WOB min–max and the yes/no flags apart).
PAPER_COLUMNS = {
    "ROP mean [m/h]": "rop_mean_m_h",
    "window mean [m/h]": "rop_window_mean_m_h",
    "ROP std [m/h]": "rop_std_m_h",
    "bit RPM min": "bit_rpm_min",
    "bit RPM max": "bit_rpm_max",
    "severity": "stick_slip_severity",
    "period [s]": "oscillation_period_s",
    "locking": "excitation_locking",
    "TOB max [kN·m]": "tob_max_knm",
    "MSE [MPa]": "mse_mpa",
    "cycles": "cycles_in_window",
    "settled": "settled",
    "valid": "valid",
    "regime": "regime",
}


def _cell(value: object, like: str) -> str:
    """``value`` written as the table writes ``like`` (as many decimals; yes/no for flags)."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value
    decimals = len(like.split(".")[1]) if "." in like else 0
    return f"{float(value):.{decimals}f}"


@pytest.mark.slow
def test_validation_pages_paper_table_is_what_the_paper_study_gives() -> None:
    """Each cell of the reference experiments' table in docs/validation.md equals the
    metric of that run of studies/paper.yaml, to the decimals the cell shows."""
    text = _text("docs/validation.md")
    head = text.index("| Run | ROP law |")
    header, _, *rows = text[head:].split("\n\n", 1)[0].splitlines()
    columns = [c.strip() for c in header.strip("|").split("|")]
    spec = load_study(STUDIES / "paper.yaml")
    experiment = {(0.0, 0.0): "Exp 1", (25.0, 0.0): "Exp 2", (25.0, 1.0e4): "Exp 3"}
    runs = {
        (
            experiment[(r.params.excitation.amplitude_kn, r.params.top_drive.kd)],
            r.params.rock.rop_law,
        ): r
        for r in spec.runs
    }
    assert len(rows) == len(runs) == 6
    for row in rows:
        cells = dict(zip(columns, (c.strip() for c in row.strip("|").split("|")), strict=True))
        run = runs[(cells["Run"][:5], cells["ROP law"])]
        metrics = simulate_params(run.params).metrics
        for column, metric in PAPER_COLUMNS.items():
            assert _cell(metrics[metric], cells[column]) == cells[column], (cells["Run"], column)
        low, high = cells["WOB min–max [kN]"].split("–")
        assert _cell(metrics["wob_min_kn"], low) == low
        assert _cell(metrics["wob_max_kn"], high) == high


# ---------------------------------------------------------- mesh convergence, computed


@pytest.mark.slow
def test_mesh_convergence_sentence() -> None:
    """docs/validation.md's mesh-convergence sentence, recomputed on the three experiments
    of studies/mesh_convergence.yaml at 5, 7, 20, 28 and 200 elements: six metrics within
    1 % of 200 elements at 5, 7, 20 and 28, at most the quoted share at 7; the bit's lowest
    speed off by the quoted share at 7, more than 1 % at 20, within 1 % at 28."""
    text = _text("docs/validation.md")
    sentence = " ".join(
        text[text.index("<!-- mesh-convergence") : text.index("<!-- end mesh-convergence")].split()
    )
    spec = load_study(STUDIES / "mesh_convergence.yaml")
    counts = (5, 7, 20, 28, 200)
    assert set(counts) <= set(spec.axes["string.n_elements"])
    metrics: dict[tuple[int, tuple[float, float]], dict] = {}
    for run in spec.runs:
        n = int(run.overrides["string.n_elements"])
        experiment = (run.params.excitation.amplitude_kn, run.params.top_drive.kd)
        if n in counts:
            metrics[(n, experiment)] = simulate_params(run.params).metrics
    experiments = {key for _, key in metrics}
    assert len(experiments) == 3

    def off(metric: str, n: int) -> float:
        """Worst relative deviation from 200 elements over the experiments [%]."""
        worst = 0.0
        for key in experiments:
            finest = float(metrics[(200, key)][metric])
            if finest == 0.0:  # the unexcited WOB does not vary: nothing to compare
                continue
            worst = max(worst, abs(float(metrics[(n, key)][metric]) / finest - 1) * 100)
        return worst

    six = ("rop_mean_m_h", "stick_slip_severity", "oscillation_period_s", "bit_rpm_max",
           "wob_std_kn", "rop_std_m_h")  # fmt: skip
    for n in (5, 7, 20, 28):
        assert all(off(m, n) <= 1.0 for m in six), n
    worst_at_7 = max(six, key=lambda m: off(m, 7))
    assert worst_at_7 == "stick_slip_severity"
    assert f"at the default 7 elements at most {off(worst_at_7, 7):.2f} % off" in sentence
    assert f"it is {off('bit_rpm_min', 7):.2f} % off at 7 elements" in sentence
    assert off("bit_rpm_min", 20) > 1.0
    assert f"still {off('bit_rpm_min', 20):.2f} % at 20" in sentence
    assert off("bit_rpm_min", 28) <= 1.0 and "within 1 % only from 28" in sentence
    assert not math.isnan(off("bit_rpm_min", 7))


# ------------------------------------------------------ command examples, rerun

#: Commands whose printed examples are rerun: one simulation or the linear model, cheap.
RERUN = ("simulate", "modes", "stability")


def _examples() -> list[tuple[str, list[str], list[str]]]:
    """``(page, argv, shown output lines)`` of every ``$ .venv/bin/pipeline`` example of
    RERUN in the pages (``...`` lines and lines with ``...`` in them are elisions)."""
    import shlex

    found = []
    for path in DOCS:
        for block in _fenced(path.read_text(encoding="utf-8"), "```sh"):
            lines = block.splitlines()
            i = 0
            while i < len(lines):
                line = lines[i]
                i += 1
                if not line.startswith("$ .venv/bin/pipeline "):
                    continue
                command = line[2:]
                while command.endswith("\\"):
                    command = command[:-1] + " " + lines[i].strip()
                    i += 1
                shown = []
                while i < len(lines) and not lines[i].startswith("$ "):
                    shown.append(lines[i])
                    i += 1
                if command.split()[1] in RERUN:
                    argv = shlex.split(command)[1:]
                    for option in ("--out", "--plot"):  # files to write: not what is checked
                        if option in argv:
                            at = argv.index(option)
                            del argv[at : at + 2]
                    kept = [s for s in shown if "..." not in s and s.strip()]
                    found.append((path.name, argv, kept))
    return found


def test_command_examples_print_what_the_pages_show() -> None:
    """Each ``pipeline simulate`` / ``modes`` / ``stability`` example, run again, prints
    every output line the page shows, in that order (elided lines aside)."""
    examples = _examples()
    assert {argv[0] for _, argv, _ in examples} == set(RERUN)
    for page, argv, shown in examples:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert cli_main(argv) == 0, (page, argv)
        printed = [line.rstrip() for line in out.getvalue().splitlines()]
        position = 0
        for line in shown:
            assert line.rstrip() in printed[position:], (page, argv, line)
            position = printed.index(line.rstrip(), position) + 1
