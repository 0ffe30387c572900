"""The reference study's three experiments under both ROP laws (docs/model.md §8), run in-process.

The experiment definitions live in ``studies/paper.yaml`` only: this module loads
that study, names each run after its experiment from the run's overrides and runs it
with :func:`~pipeline.execution.point.simulate_params`. It formats and draws
nothing: the metrics table is :mod:`pipeline.report.documents.paper_tables`, the figures
:mod:`pipeline.report.documents.paper_figures`, and :func:`pipeline.api.write_paper` joins them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.errors import StudySpecError
from pipeline.execution.point import PointResult, simulate_params
from pipeline.model.bit_rock import bit_torque
from pipeline.model.parameters import ModelParams, RockParams
from pipeline.study import StudySpec, load_study

#: Experiment number → name used in tables and legends.
EXPERIMENT_NAMES = {
    1: "Exp 1 (constant WOB)",
    2: "Exp 2 (varying WOB)",
    3: "Exp 3 (varying WOB + feedback)",
}

#: ROP laws in the order they are reported; every one must be in the study.
ROP_LAWS = ("linear", "regularized")

#: Weights on bit of the bit-torque curve figure [kN].
CURVE_WOB_KN = (80.0, 120.0, 160.0)
#: Bit speeds of the bit-torque curve: ±this [rad/s].
CURVE_SPEED_RAD_S = 20.0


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
    """Which of docs/model.md §8's experiments ``params`` is: 1 (``A_ex = 0``, ``k_d = 0``), 2 or 3.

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
    """``T_bit(w)`` of docs/model.md §6 for ``w`` in ±``speed_rad_s`` at each weight on bit."""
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


def table_order(results: PaperResults) -> list[PaperRun]:
    """The runs as the metrics table lists them: experiments 1–3 under each law in turn."""
    return [run for law in ROP_LAWS for run in results.by_law(law)]


def histories(runs: Sequence[PaperRun]) -> list[tuple[str, Mapping[str, np.ndarray]]]:
    """``(name, timeseries)`` of ``runs``, the form the report's figures take."""
    return [(run.name, run.result.timeseries) for run in runs]
