"""``pipeline paper``: the reference study's experiments → figures, metrics.md and metrics.json."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.errors import StudySpecError
from pipeline.execution.paper import EXPERIMENT_NAMES, experiment_of, run_paper
from pipeline.model.parameters import build_params
from pipeline.report.documents.paper_figures import PAPER_FIGURES
from pipeline.report.documents.paper_tables import TABLE_METRICS, format_cell

pytestmark = pytest.mark.slow  # six real runs of the paper study and its figures

STUDIES = Path(__file__).resolve().parents[1] / "studies"


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--out", str(out), "--studies", str(STUDIES)]) == 0
    return out


def _table_rows(markdown: str) -> list[list[str]]:
    rows = [line for line in markdown.splitlines() if line.startswith("|")]
    return [[cell.strip() for cell in row.strip("|").split("|")] for row in rows]


def test_every_file_is_written(paper_dir: Path) -> None:
    """The out dir holds the 8 figures of PAPER_FIGURES (PNG files of > 10 kB each), metrics.md,
    metrics.json and validation.html, and no temporary file."""
    expected = {*PAPER_FIGURES, "metrics.md", "metrics.json", "validation.html"}
    assert {p.name for p in paper_dir.iterdir()} == expected
    for name in PAPER_FIGURES:
        data = (paper_dir / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name


def test_metrics_md_has_six_rows_equal_to_the_json(paper_dir: Path) -> None:
    """metrics.md: a header, a rule and 6 rows (experiments 1–3 under linear, then regularized);
    every number equals metrics.json's to the table's 4 significant figures (relative 5e-4), and
    the labels (run name, law, regime) are the same."""
    document = json.loads((paper_dir / "metrics.json").read_text())
    header, rule, *rows = _table_rows((paper_dir / "metrics.md").read_text())
    assert header == ["Run", "rop_law", *TABLE_METRICS]
    assert set(rule) <= {"---", "---:"}
    assert len(rows) == 6 and len(document["runs"]) == 6
    for row, run in zip(rows, document["runs"], strict=True):
        assert row[:2] == [run["name"], run["rop_law"]]
        for name, cell in zip(TABLE_METRICS, row[2:], strict=True):
            value = run["metrics"][name]
            if isinstance(value, str) or value is None:
                assert cell == ("–" if value is None else value), name
            else:
                assert float(cell) == pytest.approx(value, rel=5e-4, abs=1e-12), name
                assert cell == format_cell(float(value)), name
    assert [(r["experiment"], r["rop_law"]) for r in document["runs"]] == [
        (k, law) for law in ("linear", "regularized") for k in (1, 2, 3)
    ]


def test_caption_states_the_excitation_frequency(paper_dir: Path) -> None:
    """The caption gives ω_ex = 0.286 rad/s and experiment 1's measured bit-speed period over
    its 60–200 s window, 21.97 s (2π/21.97 = 0.286); the JSON keeps the period at full
    precision."""
    markdown = (paper_dir / "metrics.md").read_text()
    document = json.loads((paper_dir / "metrics.json").read_text())
    assert "ω_ex = 0.286 rad/s" in markdown and "T₁ = 21.97 s" in markdown
    assert "60–200 s" in markdown
    assert document["excitation_rad_s"] == 0.286 and document["window_start_s"] == 60.0
    assert document["exp1_bit_period_s"] == pytest.approx(21.97, abs=0.005)
    assert 2 * math.pi / document["exp1_bit_period_s"] == pytest.approx(0.286, abs=5e-4)


def test_runs_come_from_the_study_file() -> None:
    """run_paper names the 6 runs of studies/paper.yaml by their overrides: each experiment once
    under each law; experiments 2 and 3 carry A_ex = 25 kN at ω_ex = 0.286 rad/s, 3 has
    k_d = 1e4 N s/m; the bit-torque curves are at 80, 120 and 160 kN."""
    results = run_paper(studies_dir=STUDIES)
    assert sorted((r.experiment, r.rop_law) for r in results.runs) == sorted(
        (k, law) for k in EXPERIMENT_NAMES for law in ("linear", "regularized")
    )
    exp3 = results.run(3, "linear")
    assert exp3.overrides["excitation.amplitude_kn"] == 25.0
    assert exp3.overrides["excitation.frequency_rad_s"] == 0.286
    assert exp3.overrides["top_drive.kd"] == 1.0e4
    assert [c.wob_kn for c in results.curves] == [80.0, 120.0, 160.0]
    assert results.curves[0].speed_rad_s[0] == -20.0 and results.curves[0].speed_rad_s[-1] == 20.0


def test_experiment_of_rejects_a_run_that_is_none_of_them() -> None:
    """A_ex = 0 with k_d > 0 matches no experiment: StudySpecError naming the three patterns."""
    assert experiment_of(build_params()) == 1
    assert experiment_of(build_params({"excitation.amplitude_kn": 25})) == 2
    assert experiment_of(build_params({"excitation.amplitude_kn": 25, "top_drive.kd": 1e4})) == 3
    with pytest.raises(StudySpecError, match="none of the experiments"):
        experiment_of(build_params({"top_drive.kd": 1e4}))


def test_a_study_without_both_laws_is_refused(tmp_path: Path) -> None:
    """A paper study with the linear law only: StudySpecError listing the missing regularized
    runs, before anything is simulated."""
    text = (STUDIES / "paper.yaml").read_text().replace("[linear, regularized]", "[linear]")
    (tmp_path / "paper.yaml").write_text(text)
    with pytest.raises(StudySpecError, match=r"missing 1 \(regularized\), 2 \(regularized\)"):
        run_paper(studies_dir=tmp_path)


def _hashes(directory: Path, names: set[str] | None = None) -> dict[str, str]:
    import hashlib

    return {
        str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.rglob("*"))
        if p.is_file() and (names is None or p.name in names)
    }


def test_make_paper_and_the_paper_study_leave_each_others_files_alone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`pipeline study paper`, then `pipeline paper` into the same results/paper/, then the
    study again with --force: neither changes a byte of the other's files, and `pipeline
    list` shows the study (complete, 6 runs) and the paper output (6 runs, 8 figures,
    the validation page) as two rows."""
    results = tmp_path / "results"
    out = results / "paper"
    study = ["study", str(STUDIES / "paper.yaml"), "--results", str(results), "--jobs", "1"]
    study.append("--quiet")
    assert main(study) == 0
    study_files = _hashes(out)
    assert "summary.parquet" in study_files and "manifest.json" in study_files
    assert main(["paper", "--out", str(out), "--studies", str(STUDIES)]) == 0
    index = (results / "index.html").read_text(encoding="utf-8")  # rebuilt by `paper`
    assert 'href="paper/validation.html"' in index and 'href="paper/metrics.md"' in index
    assert "<td>paper (make paper)</td>" in index and "<td>paper</td>" in index
    paper_names = {*PAPER_FIGURES, "metrics.md", "metrics.json", "validation.html"}
    paper_files = _hashes(out, paper_names)
    assert set(paper_files) == paper_names
    assert {k: v for k, v in _hashes(out).items() if k not in paper_names} == study_files
    assert main([*study, "--force"]) == 0
    assert _hashes(out, paper_names) == paper_files
    capsys.readouterr()
    assert main(["list", "--results", str(results), "--studies", str(STUDIES)]) == 0
    lines = capsys.readouterr().out.splitlines()
    row = next(line for line in lines if line.startswith("paper "))
    assert row.split()[1:3] == ["6", "complete"]
    made = next(line for line in lines if line.startswith("paper (make paper)"))
    assert "8 figures" in made and "validation.html" in made and " 6 " in made
