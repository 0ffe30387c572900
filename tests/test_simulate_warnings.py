"""`pipeline simulate` says, as a study does, when its run's numbers cannot be believed:
why, and what to change; the change it names is checked to work."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

from pipeline.execution.settling import run_warnings
from pipeline.model.parameters import build_params

ROOT = Path(__file__).resolve().parents[1]


def _simulate(*sets: str) -> subprocess.CompletedProcess[str]:
    args = [a for s in sets for a in ("--set", s)]
    return subprocess.run(
        [sys.executable, "-m", "pipeline", "simulate", *args, "--json"],
        capture_output=True, text=True, cwd=ROOT, check=True,
    )  # fmt: skip


def test_a_short_run_is_warned_and_the_named_duration_settles() -> None:
    """80 s at the reference point: about 2.6 cycles of its 22-s oscillation in the window
    (from 24 s, 30 % of the run), so settled and valid are false and stderr says so, with
    the window's cycles; the duration it names gives a settled, valid run, which warns
    of nothing."""
    short = _simulate("simulation.duration_s=80")
    metrics = json.loads(short.stdout)
    assert metrics["settled"] is False and metrics["valid"] is False
    (line,) = [x for x in short.stderr.splitlines() if x.startswith("Warning: not settled")]
    assert f"holds {metrics['cycles_in_window']:.1f} cycles" in line
    assert f"of the {metrics['oscillation_period_s']:.1f}-s oscillation" in line
    (duration,) = re.findall(r"simulation\.duration_s=(\d+)", line)
    longer = _simulate(f"simulation.duration_s={duration}")
    assert json.loads(longer.stdout)["settled"] is True
    assert json.loads(longer.stdout)["valid"] is True
    assert "Warning" not in longer.stderr


def test_each_reason_names_its_parameter() -> None:
    """Drift beyond the tolerance, bit bounce on a locked bit and a stall each get their
    sentence with the threshold's parameter; a valid run gets none."""
    params = build_params({})
    base = {"analysis_start_s": 30.0, "cycles_in_window": 5.0, "oscillation_period_s": 20.0}
    assert run_warnings(params, {**base, "settled": True, "valid": True}) == []
    (drift,) = run_warnings(params, {**base, "settled": False, "valid": False,
                                     "settle_drift": 0.12})  # fmt: skip
    assert "drift by 12.0 %" in drift and "metrics.settle_tolerance = 5 %" in drift
    (bounce,) = run_warnings(params, {**base, "settled": True, "valid": False,
                                      "bit_bounce": True, "wob_min_kn": -3.0})  # fmt: skip
    assert "falls to -3 kN" in bounce and "bit.contact=unilateral" in bounce
    (stall,) = run_warnings(params, {**base, "settled": True, "valid": True, "stalled": True,
                                     "bit_speed_ratio": 0.3})  # fmt: skip
    assert "30 % of the target" in stall and "metrics.stall_ratio = 0.5" in stall
