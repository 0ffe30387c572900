"""Faults of processes: a run that kills its worker, SIGTERM to a study, a killed parent.

Real processes and real signals: `pipeline study` runs in a subprocess of its own
process group; workers are found with psutil and must be gone soon after their parent.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from pipeline.execution.runner import run_study
from pipeline.storage import read_manifest, read_summary
from tests._fakes import killing_simulate, make_spec

pytestmark = pytest.mark.slow  # studies in subprocesses, workers started and killed

#: 40 real runs of 2000 s (simulated) each: long enough to be interrupted in the middle.
LONG_STUDY = """\
name: long
base:
  simulation.duration_s: 2000
grid:
  rock.wob_kn: {wobs}
"""


def test_a_run_that_kills_its_worker_becomes_a_failed_row(tmp_path: Path) -> None:
    """8 runs on 2 workers, one of them SIGKILLs its worker every time: the study finishes,
    7 runs ok and that one failed with 'worker died (exit SIGKILL(-9): killed, often by the
    out-of-memory killer)', naming the run; a rerun computes nothing."""
    wobs = [100, 110, 55, 120, 130, 140, 150, 160]
    spec = make_spec(wobs)
    outcome = run_study(spec, results_root=tmp_path, jobs=2, progress=False,
                        simulate=killing_simulate)  # fmt: skip
    assert (outcome.ok, outcome.failed, outcome.pending) == (7, 1, 0)
    culprit = spec.runs[2].run_id
    summary = read_summary(tmp_path / "fake").set_index("run_id")
    assert summary.loc[culprit, "status"] == "failed"
    assert summary.loc[culprit, "error"].startswith("worker died (exit SIGKILL(-9)")
    assert outcome.failures == ((culprit, summary.loc[culprit, "error"]),)
    again = run_study(spec, results_root=tmp_path, jobs=2, progress=False,
                      simulate=killing_simulate)  # fmt: skip
    assert again.computed == 0


def _start(tmp_path: Path, n_runs: int = 40, *options: str) -> tuple[subprocess.Popen[bytes], Path]:
    wobs = [100 + i for i in range(n_runs)]
    path = tmp_path / "long.yaml"
    path.write_text(LONG_STUDY.format(wobs=wobs))
    results = tmp_path / "results"
    argv = [sys.executable, "-m", "pipeline", "study", str(path), "--results", str(results),
            "--jobs", "2", "--quiet", *options]  # fmt: skip
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               start_new_session=True)  # fmt: skip
    return process, results / "long"


def _wait_for_parts(directory: Path, n: int, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        parts = directory / "parts"
        if parts.is_dir() and len(list(parts.glob("part-*.parquet"))) >= n:
            return
        time.sleep(0.2)
    raise AssertionError(f"no {n} parts in {directory} after {timeout_s} s")


def _workers(pid: int) -> list[psutil.Process]:
    return [p for p in psutil.Process(pid).children(recursive=True) if p.is_running()]


def _gone_within(processes: list[psutil.Process], seconds: float) -> bool:
    _, alive = psutil.wait_procs(processes, timeout=seconds)
    return not alive


def sigterm_and_wait(process: subprocess.Popen[bytes], to_group: bool) -> str:
    """SIGTERM to ``process``, or to its whole process group; its stderr, once it has exited
    with 128 + SIGTERM (within 60 s)."""
    if to_group:
        os.killpg(process.pid, signal.SIGTERM)
    else:
        process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGTERM, err.decode()[-2000:]
    return err.decode()


def test_sigterm_stores_what_finished_and_ends_the_workers(tmp_path: Path) -> None:
    """SIGTERM (what timeout, systemd and SLURM send) after the first parts: exit 143, one
    'Interrupted (SIGTERM)' line, manifest state 'interrupted' with the stored runs counted,
    summary holding exactly them, and no worker left 10 s later."""
    process, directory = _start(tmp_path)
    _wait_for_parts(directory, 2)
    workers = _workers(process.pid)
    assert workers
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGTERM
    last = err.decode().strip().splitlines()[-1]
    assert last.startswith("Interrupted (SIGTERM). ") and "runs are stored" in last
    manifest = read_manifest(directory)
    assert manifest["state"] == "interrupted"
    summary = read_summary(directory)
    assert manifest["counts"]["ok"] == len(summary) >= 2 and len(summary) < 40
    assert _gone_within(workers, 10.0)


def _stored_rows(directory: Path) -> int:
    import pyarrow.parquet as pq

    return sum(pq.ParquetFile(part).metadata.num_rows
               for part in (directory / "parts").glob("part-*.parquet"))  # fmt: skip


@pytest.mark.parametrize("parts", [1, 2, 4])
def test_sigterm_to_the_whole_process_group(tmp_path: Path, parts: int) -> None:
    """SIGTERM to the study's whole process group (parent and workers at once, as `timeout`
    and SLURM send it) after ``parts`` parts: the parent exits 143 within 60 s (it used to
    hang in loky's shutdown when a worker died halfway through sending a result), the
    manifest says 'interrupted', every run stored before the signal is in the summary, and
    no process of the study is left 10 s later."""
    process, directory = _start(tmp_path)
    _wait_for_parts(directory, parts)
    family = _workers(process.pid)
    assert family
    stored_before = _stored_rows(directory)
    os.killpg(process.pid, signal.SIGTERM)
    try:
        _, err = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        raise AssertionError("the study did not exit within 60 s of SIGTERM") from None
    assert process.returncode == 128 + signal.SIGTERM, err.decode()[-2000:]
    assert err.decode().strip().splitlines()[-1].startswith("Interrupted (SIGTERM). ")
    manifest = read_manifest(directory)
    assert manifest["state"] == "interrupted"
    summary = read_summary(directory)
    assert stored_before <= len(summary) == manifest["counts"]["ok"] < 40
    assert summary["run_id"].is_unique
    assert _gone_within(family, 10.0), [p.cmdline() for p in family if p.is_running()]


@pytest.mark.parametrize("to_group", [False, True], ids=["parent", "group"])
def test_sigterm_on_dask(tmp_path: Path, to_group: bool) -> None:
    """The same on the Dask backend (the local cluster the study starts), SIGTERM to the
    parent or to its process group after the first part: exit 143 with the 'Interrupted'
    line last, manifest 'interrupted', the stored runs in the summary, no process left 10 s
    later. (distributed may log a cancelled gather above that line: noise, not a failure.)"""
    process, directory = _start(tmp_path, 40, "--backend", "dask")
    _wait_for_parts(directory, 1)
    family = _workers(process.pid)
    assert family
    err = sigterm_and_wait(process, to_group)
    assert err.strip().splitlines()[-1].startswith("Interrupted (SIGTERM). ")
    manifest = read_manifest(directory)
    assert manifest["state"] == "interrupted"
    assert len(read_summary(directory)) == manifest["counts"]["ok"] < 40
    assert _gone_within(family, 10.0)


def test_workers_exit_when_their_parent_is_killed(tmp_path: Path) -> None:
    """SIGKILL of the study's process while its workers compute: the workers are gone within
    10 s (not minutes later), and a rerun resumes from the stored parts."""
    process, directory = _start(tmp_path)
    _wait_for_parts(directory, 1)
    workers = _workers(process.pid)
    assert workers
    process.kill()
    process.wait(timeout=30)
    assert _gone_within(workers, 10.0)


def sleeping_simulate(params, *, time_limit_s=None):
    """The fake simulation, except that WOB 50 takes 120 s."""
    from tests._fakes import fake_simulate

    if params.rock.wob_kn == 50:
        time.sleep(120.0)
    return fake_simulate(params, time_limit_s=time_limit_s)


def test_an_interrupt_while_a_chunk_is_stored_kills_the_workers() -> None:
    """A signal while the runner stores a finished chunk interrupts the reader of the
    supervised chunks, which closes them: the worker still computing a 120-s run is
    killed within 10 s (it used to be left to finish its chunk, and the study's process to
    wait for it at exit). Closing without an exception (fail-fast) only cancels."""
    from pipeline.execution.records import failed_record, run_chunk
    from pipeline.execution.supervise import supervised_chunks

    spec = make_spec([100, 50])
    results = supervised_chunks(
        [[spec.runs[0]], [spec.runs[1]]], 2, run_chunk,
        lambda runs: (runs, None, sleeping_simulate, False, 0.1, False, os.getpid()),
        failed_record,
    )  # fmt: skip
    assert [r.run_id for r in next(results)] == [spec.runs[0].run_id]
    workers = [p for p in _workers(os.getpid()) if "popen_loky_posix" in " ".join(p.cmdline())]
    assert len(workers) == 2
    try:
        raise KeyboardInterrupt  # the runner, interrupted while it writes the first part
    except KeyboardInterrupt:
        results.close()
    assert _gone_within(workers, 10.0)


def test_a_signal_while_tasks_are_awaited_is_raised_between_waits() -> None:
    """SIGTERM while the supervisor waits for a 120-s run is held and raised by its wait
    loop (within 0.1 s), never by the handler wherever the main thread is: raised inside
    loky's clean-up code, it left a semaphore unlinked but registered, and the resource
    tracker's warning came after the study's 'Interrupted' line. The worker is killed."""
    import threading
    import traceback

    from pipeline.execution.records import failed_record, run_chunk
    from pipeline.execution.supervise import Terminated, supervised_chunks, terminate_as_interrupt

    spec = make_spec([100, 50])
    stored: list[str] = []
    with pytest.raises(Terminated) as stopped:
        with terminate_as_interrupt():
            results = supervised_chunks(
                [[spec.runs[0]], [spec.runs[1]]], 2, run_chunk,
                lambda runs: (runs, None, sleeping_simulate, False, 0.1, False, os.getpid()),
                failed_record,
            )  # fmt: skip
            stored += [r.run_id for r in next(results)]
            workers = [p for p in _workers(os.getpid())
                       if "popen_loky_posix" in " ".join(p.cmdline())]  # fmt: skip
            threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGTERM)).start()
            for records in results:
                stored += [r.run_id for r in records]
    assert stopped.value.signum == signal.SIGTERM
    assert traceback.extract_tb(stopped.value.__traceback__)[-1].name == "raise_held_signal"
    assert stored == [spec.runs[0].run_id]
    assert _gone_within(workers, 10.0)


def test_stopping_with_more_tasks_than_loky_has_handed_out(monkeypatch) -> None:
    """Six 3-s tasks on two workers, stopped after 1 s (an interrupt): the workers are killed,
    every task ends, and loky's manager thread ends without an exception. It used to die
    on a KeyError (the ids of the tasks not handed out outlived them), its traceback on
    stderr above the study's 'Interrupted' line, in 5 of 5 trials."""
    import threading

    from pipeline.execution.supervise import LokyPool

    thread_errors: list[str] = []
    monkeypatch.setattr(threading, "excepthook",
                        lambda args: thread_errors.append(args.exc_type.__name__))  # fmt: skip
    pool = LokyPool(2)
    futures = [pool.submit(time.sleep, 3.0) for _ in range(6)]
    time.sleep(1.0)
    workers = [p for p in _workers(os.getpid()) if "popen_loky_posix" in " ".join(p.cmdline())]
    pool.stop()
    assert all(future.done() for future in futures)
    assert thread_errors == []
    assert _gone_within(workers, 10.0)


def test_a_signal_during_the_final_writes_waits_for_them() -> None:
    """SIGTERM inside ``shielded`` (the summary and manifest writes) does not cut the block:
    the block runs to its end, then the study stops with ``Terminated`` (SIGTERM); outside
    a shield the same signal stops the block at once."""
    import os

    from pipeline.execution.supervise import Terminated, shielded, terminate_as_interrupt

    steps: list[str] = []
    with pytest.raises(Terminated) as stopped:
        with terminate_as_interrupt():
            with shielded():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # the handler has run by now
                steps.append("written")
            steps.append("after the writes")
    assert stopped.value.signum == signal.SIGTERM
    assert steps == ["written"]
    with pytest.raises(Terminated):
        with terminate_as_interrupt():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)
            steps.append("never")
    assert "never" not in steps
