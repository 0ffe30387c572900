"""The ETA of a study whose runs differ in cost, and progress lines where a bar cannot show.

The study is ``studies/controllers.yaml`` as shipped (2 040 runs). Its runs are given
made-up costs, and a clock-driven stand-in for the runner's pool (its own order, chunk
sizes and tapering, two workers each taking the next chunk when free) finishes them, so
the true remainder at every moment is known exactly.
"""

from __future__ import annotations

import io
import math
import os
import pty
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from pipeline.execution.backends import chunk_size
from pipeline.execution.chunks import tapered_chunks
from pipeline.execution.eta import CostModel, spread_order
from pipeline.execution.progress import Progress, terminal_columns
from pipeline.study.spec import load_study
from pipeline.study.types import RunSpec

ROOT = Path(__file__).resolve().parents[1]
WORKERS = 2


@dataclass(frozen=True)
class _Record:
    run_id: str
    elapsed_s: float


@pytest.fixture(scope="module")
def controllers() -> list[RunSpec]:
    return list(load_study(ROOT / "studies" / "controllers.yaml").runs)


def _eps_half_dearer(run: RunSpec) -> float:
    """ε = 0.5 rad/s runs five times the ε = 2 rad/s ones (as measured), ±20 % run to run."""
    base = 5.0 if run.params.rock.eps_rad_s == 0.5 else 1.0
    return base * (1.0 + 0.2 * math.sin(int(run.run_id[:8], 16)))


def _one_variant_dearer(run: RunSpec) -> float:
    """The impedance-matched variant five times the others, ±20 % run to run."""
    base = 5.0 if run.params.top_drive.controller == "impedance" else 1.0
    return base * (1.0 + 0.2 * math.sin(int(run.run_id[:8], 16)))


def _at_a_quarter(
    runs: list[RunSpec], cost: Callable[[RunSpec], float], *, spread: bool, learn: bool
) -> tuple[float, float, float]:
    """(ETA, true remainder, naive runs/s ETA) when a quarter of the runs has finished."""
    order = spread_order(runs) if spread else runs
    parts = tapered_chunks(order, chunk_size(len(order), WORKERS), WORKERS)
    free = [0.0] * WORKERS
    ends = []
    for part in parts:  # each worker takes the next chunk when it is free
        worker = min(range(WORKERS), key=free.__getitem__)
        free[worker] += sum(cost(run) for run in part)
        ends.append((free[worker], part))
    ends.sort(key=lambda end: end[0])
    finish = ends[-1][0]
    now = [0.0]
    bar = Progress("controllers", len(runs), enabled=False, runs=runs if learn else (),
                   clock=lambda: now[0])  # fmt: skip
    bar.workers = WORKERS if learn else None
    for end, part in ends:
        now[0] = end
        bar.update(len(part), 0, [_Record(run.run_id, cost(run)) for run in part])
        if bar.done >= len(runs) / 4:
            naive = end * (len(runs) - bar.done) / bar.done
            return bar.eta_s(), finish - end, naive
    raise AssertionError("never reached a quarter")


@pytest.mark.parametrize("cost", [_eps_half_dearer, _one_variant_dearer])
def test_eta_after_a_quarter_is_within_30_percent(
    controllers: list[RunSpec], cost: Callable[[RunSpec], float]
) -> None:
    """After 25 % of controllers' runs, the ETA is within 30 % of the true remainder."""
    eta, remainder, _ = _at_a_quarter(controllers, cost, spread=True, learn=True)
    assert abs(eta - remainder) <= 0.3 * remainder, (eta, remainder)


def test_the_study_order_alone_misleads_a_rate_of_runs_per_second(
    controllers: list[RunSpec],
) -> None:
    """What the runner did before: the grid's own order (every ε = 2 rad/s run first) and
    runs per second. After a quarter it promises well under half of what remains."""
    _, remainder, naive = _at_a_quarter(controllers, _eps_half_dearer, spread=False, learn=False)
    assert naive < 0.5 * remainder, (naive, remainder)


def test_spread_order_is_a_permutation_spread_over_every_block() -> None:
    """A permutation whose first quarter of 2 040 holds 24–26 % of each of 8 equal blocks
    (an outer axis) and of each residue modulo 4 (an inner axis of four values)."""
    assert spread_order(list(range(5))) == [0, 2, 4, 1, 3]
    assert spread_order([]) == [] and spread_order(["a"]) == ["a"]
    order = spread_order(list(range(2040)))
    assert sorted(order) == list(range(2040))
    first = order[:510]
    for block in range(8):
        share = sum(block * 255 <= i < (block + 1) * 255 for i in first) / 255
        assert 0.24 <= share <= 0.26, (block, share)
    for residue in range(4):
        share = sum(i % 4 == residue for i in first) / 510
        assert 0.24 <= share <= 0.26, (residue, share)


def test_cost_model_learns_a_rate_per_configuration(controllers: list[RunSpec]) -> None:
    """Closed form: two configurations at 1 and 5 s per 900 simulated s, one run of each
    finished, 2 workers: the ETA is (pending runs of each x its cost) / 2. A configuration
    not seen yet takes the rate of all finished runs."""
    pi = [r for r in controllers if r.params.top_drive.controller == "pi"][:4]
    imp = [r for r in controllers if r.params.top_drive.controller == "impedance"][:4]
    soft = [r for r in controllers if r.params.top_drive.controller == "softspeed"][:2]
    model = CostModel([*pi, *imp, *soft])
    assert math.isnan(model.remaining_cost_s())
    model.finish([_Record(pi[0].run_id, 1.0), _Record(imp[0].run_id, 5.0)])
    assert model.remaining_cost_s() == pytest.approx(3 * 1.0 + 3 * 5.0 + 2 * 3.0)
    assert model.eta_s(10.0, workers=2) == pytest.approx((3 + 15 + 6) / 2)
    assert model.eta_s(3.0) == pytest.approx(24 / (6.0 / 3.0))  # parallelism seen: 2


def test_plain_lines_show_the_learned_eta() -> None:
    """Off a terminal, the lines carry the cost-based ETA: one run of 10 s finished out of
    two of equal configuration, one worker → ``ETA 10 s``."""
    load = load_study(ROOT / "studies" / "smoke.yaml")
    runs = list(load.runs)[:2]
    now = [0.0]
    stream = io.StringIO()
    bar = Progress("smoke", 2, stream=stream, runs=runs, clock=lambda: now[0])
    bar.workers = 1
    now[0] = 10.0
    bar.update(1, 0, [_Record(runs[0].run_id, 10.0)])
    assert stream.getvalue().splitlines()[-1] == "[smoke] 1/2 runs, 0 failed, 0.1 runs/s, ETA 10 s"


def test_a_terminal_of_unknown_width_gets_plain_lines(monkeypatch: pytest.MonkeyPatch) -> None:
    """A pseudo-terminal sized 0 x 0 has no width: progress prints plain lines there (a
    tqdm bar would print nothing); one of known width gets the bar."""
    import fcntl
    import struct
    import termios

    monkeypatch.delenv("COLUMNS", raising=False)
    leader, follower = pty.openpty()
    try:
        with open(follower, "w", closefd=False) as stream:
            fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 0, 0, 0, 0))
            assert terminal_columns(stream) == 0
            bar = Progress("unknown", 2, stream=stream)
            bar.update(2, 0)
            bar.close()
            stream.flush()
            assert b"[unknown] 2/2 runs, 0 failed" in os.read(leader, 4096)
            fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
            assert terminal_columns(stream) == 100
    finally:
        os.close(leader)
        os.close(follower)
    assert terminal_columns(io.StringIO()) == 0
