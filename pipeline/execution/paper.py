"""The reference study's three experiments under both ROP laws (spec §8), run in-process.

The experiment definitions live in ``studies/paper.yaml`` only: this module loads
that study, names each run after its experiment from the run's overrides, runs it
with :func:`~pipeline.execution.point.simulate_params` and reduces the lot to a
metrics table (``metrics.md``, ``metrics.json``). It draws nothing: the figures
are the report room's (:mod:`pipeline.report.run_plots`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.errors import StudySpecError
from pipeline.execution.point import PointResult, simulate_params
from pipeline.model.bit_rock import bit_torque
from pipeline.model.parameters import ModelParams, RockParams
from pipeline.storage import atomic_write_text
from pipeline.study import StudySpec, load_study

#: Experiment number → name used in tables and legends.
EXPERIMENT_NAMES = {
    1: "Exp 1 (constant WOB)",
    2: "Exp 2 (varying WOB)",
    3: "Exp 3 (varying WOB + feedback)",
}

#: ROP laws in the order they are reported; every one must be in the study.
ROP_LAWS = ("linear", "regularized")

#: The metrics of ``metrics.md`` / ``metrics.json``, in column order.
TABLE_METRICS = (
    "rop_mean_m_h",
    "rop_std_m_h",
    "penetration_m",
    "bit_rpm_min",
    "bit_rpm_max",
    "bit_rpm_mean",
    "stick_slip_severity",
    "stick_time_fraction",
    "oscillation_period_s",
    "tob_max_knm",
    "torque_top_max_knm",
    "wob_min_kn",
    "wob_max_kn",
    "mse_mpa",
    "regime",
)

#: Weights on bit of the bit-torque curve figure [kN].
CURVE_WOB_KN = (80.0, 120.0, 160.0)
#: Bit speeds of the bit-torque curve: ±this [rad/s].
CURVE_SPEED_RAD_S = 20.0

#: Significant figures of the Markdown table (the JSON keeps full precision).
TABLE_DIGITS = 4


@dataclass(frozen=True)
class PaperRun:
    """One experiment under one ROP law, and its outcome."""

    experiment: int  #: 1, 2 or 3
    rop_law: str
    run_id: str
    overrides: dict[str, float | int | str]  #: what the study sets for this run
    result: PointResult

    @property
    def name(self) -> str:
        return EXPERIMENT_NAMES[self.experiment]


@dataclass(frozen=True)
class BitTorqueCurve:
    """The regularized torque-on-bit law at one weight on bit."""

    wob_kn: float
    speed_rad_s: np.ndarray  #: bit speeds w [rad/s]
    torque_knm: np.ndarray  #: T_bit(w) [kN m]


@dataclass(frozen=True)
class PaperResults:
    """Every run of the paper study, in study order, and the bit-torque curves."""

    study: StudySpec
    runs: tuple[PaperRun, ...]
    curves: tuple[BitTorqueCurve, ...]

    def run(self, experiment: int, rop_law: str) -> PaperRun:
        """The run of ``experiment`` under ``rop_law``."""
        for run in self.runs:
            if run.experiment == experiment and run.rop_law == rop_law:
                return run
        raise KeyError((experiment, rop_law))

    def by_law(self, rop_law: str) -> tuple[PaperRun, ...]:
        """The three experiments under ``rop_law``, in experiment order."""
        return tuple(self.run(k, rop_law) for k in EXPERIMENT_NAMES)

    @property
    def excitation_rad_s(self) -> float:
        """ω_ex of the varying-WOB experiments [rad/s]."""
        return self.run(2, ROP_LAWS[0]).result.params.excitation.frequency_rad_s

    @property
    def window_start_s(self) -> float:
        """Start of the metrics window [s]."""
        return self.run(1, ROP_LAWS[0]).result.params.metrics.window_start_s


def experiment_of(params: ModelParams, where: str = "paper study") -> int:
    """Which of spec §8's experiments ``params`` is: 1 (``A_ex = 0``, ``k_d = 0``), 2 or 3.

    Raises
    ------
    StudySpecError
        If the run matches none of them (``A_ex = 0`` with ``k_d > 0``).
    """
    amplitude_kn, kd = params.excitation.amplitude_kn, params.top_drive.kd
    if amplitude_kn == 0 and kd == 0:
        return 1
    if amplitude_kn != 0 and kd == 0:
        return 2
    if amplitude_kn != 0 and kd > 0:
        return 3
    raise StudySpecError(
        f"{where}: a run with excitation.amplitude_kn = 0 and top_drive.kd = {kd:g} is none of "
        "the experiments 1 (A_ex = 0, k_d = 0), 2 (A_ex != 0, k_d = 0), 3 (A_ex != 0, k_d > 0)"
    )


def bit_torque_curves(
    rock: RockParams,
    wob_kn: Sequence[float] = CURVE_WOB_KN,
    speed_rad_s: float = CURVE_SPEED_RAD_S,
    n_points: int = 801,
) -> tuple[BitTorqueCurve, ...]:
    """``T_bit(w)`` of spec §6 for ``w`` in ±``speed_rad_s`` at each weight on bit."""
    w = np.linspace(-speed_rad_s, speed_rad_s, n_points)
    return tuple(
        BitTorqueCurve(float(wob), w, bit_torque(w, wob * 1e3, rock) / 1e3) for wob in wob_kn
    )


def run_paper(study: str | Path = "paper", *, studies_dir: Path = Path("studies")) -> PaperResults:
    """Load the paper study, check it holds experiments 1–3 under both laws, and run them.

    Raises
    ------
    StudySpecError
        If the study is unreadable or does not hold each experiment under each ROP law once.
    """
    spec = load_study(study, studies_dir=studies_dir)
    where = str(spec.path or spec.name)
    keyed: dict[tuple[int, str], tuple[str, dict[str, float | int | str], ModelParams]] = {}
    for run in spec.runs:
        key = (experiment_of(run.params, where), run.params.rock.rop_law)
        if key in keyed:
            raise StudySpecError(f"{where}: experiment {key[0]} under rop_law {key[1]} twice")
        keyed[key] = (run.run_id, dict(run.overrides), run.params)
    wanted = [(k, law) for law in ROP_LAWS for k in EXPERIMENT_NAMES]
    missing = [f"{k} ({law})" for k, law in wanted if (k, law) not in keyed]
    if missing:
        raise StudySpecError(
            f"{where}: needs experiments 1, 2, 3 under rop_law linear and regularized; "
            f"missing {', '.join(missing)}"
        )
    runs = tuple(
        PaperRun(k, law, run_id, overrides, simulate_params(params))
        for (k, law), (run_id, overrides, params) in keyed.items()
    )
    rock = keyed[(1, ROP_LAWS[0])][2].rock
    return PaperResults(spec, runs, bit_torque_curves(rock))


def _json_value(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def metrics_document(results: PaperResults) -> dict[str, object]:
    """What ``metrics.json`` holds: the caption facts and, per run, status and metrics.

    NaN becomes ``None`` (JSON ``null``); numbers keep full precision.
    """
    period_s = results.run(1, ROP_LAWS[0]).result.metrics["oscillation_period_s"]
    return {
        "study": results.study.name,
        "excitation_rad_s": results.excitation_rad_s,
        "window_start_s": results.window_start_s,
        "exp1_bit_period_s": _json_value(period_s),
        "caption": caption(results),
        "metrics": list(TABLE_METRICS),
        "runs": [
            {
                "experiment": run.experiment,
                "name": run.name,
                "rop_law": run.rop_law,
                "run_id": run.run_id,
                "status": run.result.status,
                "message": run.result.message,
                "overrides": run.overrides,
                "metrics": {m: _json_value(run.result.metrics[m]) for m in TABLE_METRICS},
            }
            for run in _table_order(results)
        ],
    }


def _table_order(results: PaperResults) -> list[PaperRun]:
    return [run for law in ROP_LAWS for run in results.by_law(law)]


def caption(results: PaperResults) -> str:
    """How ω_ex was chosen, and the period this code measures for experiment 1 now."""
    omega = results.excitation_rad_s
    start = results.window_start_s
    exp1 = results.run(1, ROP_LAWS[0]).result
    period = exp1.metrics["oscillation_period_s"]
    end = exp1.params.simulation.duration_s
    if not (isinstance(period, float) and math.isfinite(period) and period > 0):
        measured = "this run measures no bit-speed period for experiment 1"
    else:
        measured = (
            f"this run measures T₁ = {period:.2f} s, so 2π/T₁ = {2 * math.pi / period:.3f} rad/s"
        )
    return (
        f"Metrics over t = {start:g}–{end:g} s of each run. Experiments 2 and 3 excite the hook "
        f"load at ω_ex = {omega:g} rad/s, chosen as 2π/T₁ with T₁ the period of experiment 1's "
        f"bit-speed oscillation (the limit cycle) over {start:g}–{end:g} s; {measured}."
    )


def format_cell(value: object, digits: int = TABLE_DIGITS) -> str:
    """A table cell: numbers to ``digits`` significant figures, NaN/None as ``–``."""
    if value is None:
        return "–"
    if isinstance(value, float):
        return "–" if not math.isfinite(value) else f"{value:.{digits}g}"
    return str(value)


def metrics_markdown(results: PaperResults) -> str:
    """``metrics.md``: a title, the caption and one table row per run."""
    header = ["Run", "rop_law", *TABLE_METRICS]
    lines = [
        f"# {results.study.name}: experiments 1–3 under both ROP laws",
        "",
        caption(results),
        "",
        "| " + " | ".join(header) + " |",
        "|" + "|".join(["---", "---"] + ["---:"] * len(TABLE_METRICS)) + "|",
    ]
    for run in _table_order(results):
        cells = [run.name, run.rop_law]
        cells += [format_cell(run.result.metrics[m]) for m in TABLE_METRICS]
        lines.append("| " + " | ".join(cells) + " |")
    failed = [run for run in results.runs if not run.result.ok]
    if failed:
        lines.append("")
        lines += [f"- {run.name}, {run.rop_law}: failed: {run.result.message}" for run in failed]
    lines += [
        "",
        "Column units follow the names: `_m_h` m/h, `_m` m, `_rpm` RPM, `_s` s, "
        "`_knm` kN·m, `_kn` kN, `_mpa` MPa; severity and fractions are dimensionless.",
        "",
    ]
    return "\n".join(lines)


def histories(runs: Sequence[PaperRun]) -> list[tuple[str, Mapping[str, np.ndarray]]]:
    """``(name, timeseries)`` of ``runs``, the form the report's figures take."""
    return [(run.name, run.result.timeseries) for run in runs]


def write_tables(results: PaperResults, out_dir: Path | str) -> list[Path]:
    """Write ``metrics.md`` and ``metrics.json`` into ``out_dir`` atomically; return their paths."""
    out = Path(out_dir)
    markdown, document = out / "metrics.md", out / "metrics.json"
    atomic_write_text(markdown, metrics_markdown(results))
    text = json.dumps(metrics_document(results), indent=2, ensure_ascii=False, allow_nan=False)
    atomic_write_text(document, text + "\n")
    return [markdown, document]
