"""The ahead-of-time module of the compiled kernels (pipeline.model.fast.aot).

It must give exactly what numba's dispatchers give (same source, signatures and CPU),
keep a study's worker free of numba, and never be used where it does not belong: built
for another CPU or numpy, missing, lacking a kernel, or with ``PIPELINE_KERNELS=jit``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from pipeline.model.fast import aot, cache, driver
from pipeline.model.methods import INTEGRATORS
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate

#: A C compiler and Python's headers are what numba.pycc needs; without them ``make venv``
#: builds no module (and says so), and the runs take numba's dispatchers.
HAS_COMPILER = (
    any(shutil.which(name) for name in (sysconfig.get_config_var("CC") or "cc", "cc", "gcc"))
    and (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file()
)

needs_module = pytest.mark.skipif(not HAS_COMPILER, reason="no C compiler: no module is built")

#: Runs that take every branch the driver reaches: both kernels of ``fast``, the third
#: compiled method, excitation with axial feedback, lift-off and impacts, a stalled start.
CASES = {
    "7 elements, excitation": {
        "excitation.amplitude_kn": 25.0,
        "excitation.frequency_rad_s": 0.287,
    },
    "28 elements, feedback": {"string.n_elements": 28, "top_drive.kd": 1e4},
    "bouncing bit": {
        "bit.contact": "unilateral",
        "excitation.amplitude_kn": 40.0,
        "excitation.frequency_rad_s": 1.7,
        "simulation.duration_s": 20.0,
    },
    "RODAS4, 150 elements": {"string.n_elements": 150, "simulation.duration_s": 20.0},
    "ROS34PW2": {"simulation.method": "fast-ros34pw2", "simulation.duration_s": 30.0},
    "high WOB": {"rock.wob_kn": 200.0, "simulation.duration_s": 30.0},
}


def _built_module() -> object:
    module = aot.load(cache.kernels_folder())
    assert module is not None, (
        f"no usable ahead-of-time module in {cache.kernels_folder()}: `make venv` builds it "
        "(python -m pipeline.model.fast)"
    )
    return module


@needs_module
def test_module_is_built_by_make_venv_and_exports_every_kernel() -> None:
    """``make venv`` (which ``make test`` runs first) leaves a module for this model version
    holding the run helpers, the metrics' reductions, the kernel of every compiled
    method of the registry and the RGD path's helpers and kernel."""
    module = _built_module()
    kernels = {row.kernel for row in INTEGRATORS.values() if row.compiled}
    rgd = {"rgd_rhs", "rgd_sample", "rgd_initial_step", "rosenbrock_rgd"}
    exported = {"rhs", "sample", "initial_step", *REDUCTIONS, *kernels, *rgd}
    for name in exported:
        assert callable(getattr(module, name)), name
    assert set(aot.jit_functions()) == exported


#: The compiled reductions the metrics call, and arguments to call them with.
REDUCTIONS = (
    "range_and_sum",
    "squared_deviations",
    "repeat_error",
    "locking_ratio",
    "spectral_input",
    "spectral_peak",
    "band_difference",
    "deepest_dip",
    "interval_integral",
    "bit_power",
)


@needs_module
def test_module_gives_numba_s_reductions_bit_for_bit() -> None:
    """The module's reductions of a read-only noisy sine return what numba's dispatchers
    return, bit for bit (the same source, signatures and CPU)."""
    module = _built_module()
    jit = aot.jit_functions()
    t = np.arange(7001) * 0.01
    x = 100.0 + 60.0 * np.sin(2 * np.pi * t / 4.3) + np.random.default_rng(3).normal(0, 5, t.size)
    t.flags.writeable = x.flags.writeable = False
    taper = np.hanning(1750)
    taper.flags.writeable = False
    spectrum = np.fft.rfft(np.sin(np.arange(1750) * 0.3), 16384)
    z = x - 100.0
    half = 0.5 * np.diff(t)
    half.flags.writeable = False
    calls = {
        "range_and_sum": (x,),
        "squared_deviations": (x, 100.0),
        "repeat_error": (t, x, 4.3, 1800.0),
        "locking_ratio": (t, x, 2.15, 8, 0.25, 0.05),  # locked 1:2 (noise: 0.014 < 0.05)
        "spectral_input": (x, 4, 1750, taper),
        "spectral_peak": (spectrum, 10),
        "band_difference": (z, 400, 460, np.linspace(-1.0, 1.0, 61)),
        "deepest_dip": (np.cos(np.linspace(0.0, 9.0, 50)),),
        "interval_integral": (t, half, x, 3.005, 61.237),
        "bit_power": (half, x, x, -x, x, 0.1, 0.2),  # some power negative
    }
    assert set(calls) == set(REDUCTIONS)
    for name, arguments in calls.items():
        expected, actual = jit[name](*arguments), getattr(module, name)(*arguments)
        assert np.array_equal(np.asarray(actual), np.asarray(expected), equal_nan=True), name
    assert module.locking_ratio(*calls["locking_ratio"]) == 2.0


@needs_module
@pytest.mark.parametrize("case", sorted(CASES))
def test_module_gives_numba_s_histories_bit_for_bit(
    monkeypatch: pytest.MonkeyPatch, case: str
) -> None:
    """Each case run through the module and through numba's dispatchers: the same step,
    evaluation and event counts, and every history and contact event equal exactly."""
    params = build_params({"simulation.duration_s": 60.0, **CASES[case]})
    runs = {}
    for name, functions in (("aot", _built_module()), ("jit", None)):
        if functions is None:
            functions = SimpleNamespace(**aot.jit_functions())
        monkeypatch.setattr(driver, "_COMPILED", [functions])
        monkeypatch.setattr(driver, "_KERNELS", {})
        runs[name] = simulate(params)
    compiled, jit = runs["aot"], runs["jit"]
    assert compiled.ok and jit.ok, (compiled.message, jit.message)
    assert compiled.method == jit.method
    assert (compiled.n_steps, compiled.n_rhs, compiled.n_jac) == (jit.n_steps, jit.n_rhs, jit.n_jac)
    assert np.array_equal(compiled.contact_events, jit.contact_events)
    for name, values in jit.timeseries.items():
        assert np.array_equal(compiled.timeseries[name], values, equal_nan=True), name
    assert np.array_equal(compiled.final_state, jit.final_state)
    if case == "bouncing bit":
        assert len(jit.contact_events) > 0  # the event path was taken


@needs_module
def test_a_study_worker_runs_without_numba(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """What a loky worker imports and runs (``prepare_worker``, then ``run_one``) loads
    neither numba nor llvmlite when the module is built."""
    script = (
        "import sys\n"
        "from pipeline.execution.pool import prepare_worker\n"
        "from pipeline.execution.records import default_simulate, run_one\n"
        "from pipeline.study import parse_study\n"
        "prepare_worker()\n"
        "spec = parse_study('name: w\\nbase:\\n  simulation.duration_s: 5\\n"
        "grid:\\n  rock.wob_kn: [90, 100]\\n')\n"
        "records = [run_one(r, simulate=default_simulate()) for r in spec.runs]\n"
        "assert all(r.ok for r in records)\n"
        "print(sorted(m for m in ('numba', 'llvmlite') if m in sys.modules))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def _fake_build(folder, **record) -> None:  # type: ignore[no-untyped-def]
    """A module file (a copy of the real one when built) and its record, in ``folder``."""
    real = aot.module_path(cache.kernels_folder())
    folder.mkdir(parents=True, exist_ok=True)
    if real.exists():
        shutil.copy(real, aot.module_path(folder))
    exports = list(aot.export_names())
    base = {"cpu": aot.cpu_fingerprint(), "numpy": np.__version__, "exports": exports}
    (folder / "_pipeline_kernels.json").write_text(json.dumps({**base, **record}))


@needs_module
@pytest.mark.parametrize(
    "record",
    [{"cpu": "another cpu"}, {"numpy": "0.0.0"}, {"exports": ["rhs"]}],
    ids=["another CPU", "another numpy", "a kernel missing"],
)
def test_a_module_built_for_something_else_is_not_used(tmp_path, record) -> None:  # type: ignore[no-untyped-def]
    """A module built on another CPU model or instruction set, against another numpy, or
    without every kernel of the registry, is left for numba's dispatchers."""
    _fake_build(tmp_path / "ok")
    assert aot.load(tmp_path / "ok") is not None  # the copy itself loads
    _fake_build(tmp_path / "other", **record)
    assert aot.load(tmp_path / "other") is None


def test_no_module_or_jit_asked_for_uses_numba(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """An empty folder (never built, or the model changed since) gives None, and so does
    ``PIPELINE_KERNELS=jit`` with a module built."""
    assert aot.load(tmp_path) is None
    monkeypatch.setenv(aot.KERNELS_ENV, "jit")
    assert aot.load(cache.kernels_folder()) is None


def test_a_failed_build_leaves_numba_s_cache(
    monkeypatch: pytest.MonkeyPatch, tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:  # type: ignore[no-untyped-def]
    """``python -m pipeline.model.fast`` on a machine where the module cannot be built (no C
    compiler, say) says why, removes any partial module and still exits normally: the
    runs load numba's cache."""
    _fake_build(tmp_path)
    monkeypatch.setattr(cache, "configure", lambda: tmp_path)
    monkeypatch.setattr(cache, "_READY", cache._READY)  # main sets it: restored after
    monkeypatch.setattr(cache, "warm", lambda: {"fast-rk": 0.0})
    real_load = aot.load
    monkeypatch.setattr(aot, "load", lambda folder: None)  # (the copy would be up to date)

    def no_compiler(folder):  # type: ignore[no-untyped-def]
        raise OSError("unable to execute 'gcc': No such file or directory")

    monkeypatch.setattr(aot, "build", no_compiler)
    cache.main()
    err = capsys.readouterr().err
    assert "no ahead-of-time module (OSError: unable to execute 'gcc'" in err
    assert "numba's cache" in err
    assert not aot.module_path(tmp_path).exists()
    assert real_load(tmp_path) is None


@needs_module
def test_an_up_to_date_module_is_not_built_again(
    monkeypatch: pytest.MonkeyPatch, tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:  # type: ignore[no-untyped-def]
    """``python -m pipeline.model.fast`` again (a reinstall, a second ``make venv``) warms
    numba's dispatchers, not the module, and keeps a module that can be used here."""
    _fake_build(tmp_path)
    warmed: list[str] = []
    monkeypatch.setattr(cache, "configure", lambda: tmp_path)
    monkeypatch.setattr(cache, "_READY", cache._READY)  # main sets it: restored after
    monkeypatch.setattr(
        cache, "warm", lambda: warmed.append(os.environ.get(aot.KERNELS_ENV, "")) or {}
    )

    def no_build(folder):  # type: ignore[no-untyped-def]
        raise AssertionError("an up-to-date module was built again")

    monkeypatch.setattr(aot, "build", no_build)
    cache.main()
    assert warmed == ["jit"]
    assert "up to date" in capsys.readouterr().out
    assert aot.load(tmp_path) is not None


def test_cpu_fingerprint_reads_the_first_processor(
    monkeypatch: pytest.MonkeyPatch, tmp_path
) -> None:  # type: ignore[no-untyped-def]
    """The fingerprint changes with the CPU model or its flags, not with the other fields
    (clock speed, core ids); a CPU listing without flags gives "" (never a module)."""
    text = "processor\t: {p}\nmodel name\t: {m}\ncpu MHz\t: {mhz}\nflags\t: {f}\n"

    def fingerprint(listing: str) -> str:
        path = tmp_path / "cpuinfo"
        path.write_text(listing)
        real = aot.Path

        def fake_path(name):  # type: ignore[no-untyped-def]
            return path if name == "/proc/cpuinfo" else real(name)

        monkeypatch.setattr(aot, "Path", fake_path)
        try:
            return aot.cpu_fingerprint()
        finally:
            monkeypatch.setattr(aot, "Path", real)

    base = (
        text.format(p=0, m="AMD EPYC", mhz=2000, f="fpu sse avx2")
        + "\n"
        + text.format(p=1, m="AMD EPYC", mhz=2100, f="fpu sse avx2")
    )
    reference = fingerprint(base)
    assert reference and len(reference) == 16
    assert fingerprint(base.replace("cpu MHz\t: 2000", "cpu MHz\t: 3000")) == reference
    assert fingerprint(base.replace("avx2", "avx512f")) != reference
    assert fingerprint(base.replace("AMD EPYC", "Intel Xeon")) != reference
    assert fingerprint("processor\t: 0\nmodel name\t: ARM\n") == ""


def test_driver_takes_numba_s_dispatchers_without_a_module(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With no module to load, the driver calls numba's dispatchers, once the cache is
    ensured; with one, it calls the module's functions."""
    from pipeline.model.fast import integrators, kernels

    ensured: list[int] = []
    monkeypatch.setattr(cache, "ensure_compiled", lambda: ensured.append(1))
    monkeypatch.setattr(driver, "_COMPILED", [])
    monkeypatch.setenv(aot.KERNELS_ENV, "jit")
    functions = driver.compiled_functions()
    assert ensured == [1]
    assert functions.rhs is kernels.rhs and functions.dopri5 is integrators.dopri5
    assert driver.compiled_functions() is functions  # resolved once a process
    if HAS_COMPILER:
        monkeypatch.setattr(driver, "_COMPILED", [])
        monkeypatch.delenv(aot.KERNELS_ENV)
        assert driver.compiled_functions() is _built_module()
        assert ensured == [1]
