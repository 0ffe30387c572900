"""The driver's kernels compiled ahead of time into one extension module, loaded without numba.

Through numba's dispatchers, every worker of every study pays before its first run
for importing numba (0.2–0.3 s of CPU) and for numba's first load of a cached kernel
(its typing and target registries: 0.3–0.4 s): a quarter of a 1 000-run study's CPU
on two workers. ``python -m pipeline.model.fast`` (``make venv``) therefore also
compiles the functions the driver calls (:func:`jit_functions`) with ``numba.pycc``
into an extension module, in numba's cache folder of this model version (so a model
edit leaves it behind, as it does numba's cache). :func:`load` imports it in under a
millisecond. The source, the signatures (those numba's dispatchers compiled for the
driver's arguments) and the host CPU are the JIT's, and so is the machine code:
histories agree bit for bit (a test keeps it so).

:func:`load` gives None, and the driver falls back to numba's dispatchers and their
cache (:mod:`pipeline.model.fast.cache`), when the module is missing (no C compiler at
installation, a model edit since), was built on another CPU model or instruction set
or against another numpy, or when ``PIPELINE_KERNELS=jit`` asks for the dispatchers.
Like :mod:`~pipeline.model.fast.cache`, this module reads and writes files: the
compiled code is one.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import json
import logging
import os
import platform
import shutil
import sysconfig
import tempfile
import time
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

LOGGER = logging.getLogger("pipeline.model.fast")
MODULE_NAME = "_pipeline_kernels"
#: ``PIPELINE_KERNELS=jit`` makes the driver use numba's dispatchers even with a module built.
KERNELS_ENV = "PIPELINE_KERNELS"
_SUFFIX = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
_RECORD = MODULE_NAME + ".json"


def module_path(folder: Path) -> Path:
    """Where the extension module of the kernels cached in ``folder`` lives."""
    return folder / (MODULE_NAME + _SUFFIX)


#: The helpers of a run's start that the driver calls, and the reductions the metrics
#: call (:mod:`~pipeline.model.fast.reductions`), with the module of each.
_HELPERS = {
    "rhs": "kernels",
    "sample": "kernels",
    "initial_step": "integrators",
    "rgd_rhs": "rgd_kernels",
    "rgd_sample": "rgd_kernels",
    "rgd_initial_step": "rgd_integrator",
    "rosenbrock_rgd": "rgd_integrator",
    "range_and_sum": "reductions",
    "squared_deviations": "reductions",
    "repeat_error": "reductions",
    "locking_ratio": "reductions",
    "spectral_input": "reductions",
    "spectral_peak": "reductions",
    "band_difference": "reductions",
    "deepest_dip": "reductions",
    "interval_integral": "reductions",
    "bit_power": "reductions",
}


def export_names() -> tuple[str, ...]:
    """The functions the module holds: the run's helpers, then the kernel of every
    compiled method of :data:`~pipeline.model.methods.INTEGRATORS` (a new method's
    kernel is exported with no change here). Imports no numba."""
    from pipeline.model.methods import INTEGRATORS

    kernels = (row.kernel for row in INTEGRATORS.values() if row.compiled)
    return tuple(dict.fromkeys((*_HELPERS, *kernels)))


def jit_functions() -> dict[str, Any]:
    """Numba's dispatchers of :func:`export_names`, by name (kernels in ``integrators``)."""
    from pipeline.model.fast import integrators, kernels, reductions, rgd_integrator, rgd_kernels

    modules = {
        "kernels": kernels,
        "integrators": integrators,
        "reductions": reductions,
        "rgd_kernels": rgd_kernels,
        "rgd_integrator": rgd_integrator,
    }
    return {
        name: getattr(modules[_HELPERS.get(name, "integrators")], name) for name in export_names()
    }


def cpu_fingerprint() -> str:
    """The machine, CPU model and instruction-set flags (``/proc/cpuinfo``); "" if unknown.

    Read without llvmlite, which would cost what the module saves. A CPU without a
    ``flags`` line (not x86 Linux) gives "": no module is ever used there.
    """
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""
    first = text.split("\n\n", 1)[0]
    fields = dict(
        (key.strip(), value.strip())
        for key, _, value in (line.partition(":") for line in first.splitlines())
    )
    if not fields.get("flags"):
        return ""
    identity = "\n".join((platform.machine(), fields.get("model name", ""), fields["flags"]))
    return hashlib.sha256(identity.encode()).hexdigest()[:16]


def _expected_record() -> dict[str, str]:
    return {"cpu": cpu_fingerprint(), "numpy": np.__version__}


_LOADED: dict[Path, ModuleType] = {}


def load(folder: Path) -> ModuleType | None:
    """The ahead-of-time module of ``folder`` if it can be used here, else None.

    A module once loaded is kept for the process; a folder without one is looked at
    again at the next call (another process may have built it since).
    """
    if os.environ.get(KERNELS_ENV, "").strip().lower() == "jit":
        return None
    module = _LOADED.get(folder) or _load(folder)
    if module is not None:
        _LOADED[folder] = module
    return module


def _load(folder: Path) -> ModuleType | None:
    path = module_path(folder)
    try:
        record = json.loads((folder / _RECORD).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None  # never built here, or not since the model changed
    expected = _expected_record()
    if not expected["cpu"] or any(record.get(key) != value for key, value in expected.items()):
        LOGGER.info("compiled kernels: the module at %s was built for another CPU or numpy; "
                    "using numba's cache", path)  # fmt: skip
        return None
    names = export_names()
    if set(record.get("exports", ())) != set(names):
        LOGGER.info("compiled kernels: the module at %s lacks kernels; using numba's cache", path)
        return None
    spec = importlib.util.spec_from_file_location(MODULE_NAME, path)
    if spec is None or spec.loader is None:
        return None
    try:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except ImportError as error:
        LOGGER.warning("compiled kernels: cannot load %s (%s); using numba's cache", path, error)
        return None
    if not all(hasattr(module, name) for name in names):  # a record that lies: a damaged file
        LOGGER.info("compiled kernels: the module at %s lacks kernels; using numba's cache", path)
        return None
    return module


def build(folder: Path) -> float:
    """Compile :func:`jit_functions` into the module of ``folder``; seconds it took.

    The dispatchers must have compiled once (:func:`~pipeline.model.fast.cache.warm`):
    their one signature each is what gets exported. Written beside and then moved into
    place, the record last, so a process never loads a half-written module.

    Raises
    ------
    RuntimeError
        If a dispatcher has not exactly one signature to export.
    Exception
        Whatever numba's compiler or the C compiler raise (the caller reports it).
    """
    started = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numba.pycc is pending deprecation; it is what works
        from numba.pycc import CC

    functions = jit_functions()
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder, prefix=".aot-build-") as scratch:
        compiler = CC(MODULE_NAME)
        compiler.output_dir = scratch
        compiler.target_cpu = "host"  # as numba's JIT: the same machine code, the same numbers
        compiler.verbose = False
        for name, dispatcher in functions.items():
            signatures = dispatcher.nopython_signatures
            if len(signatures) != 1:
                raise RuntimeError(
                    f"kernel {name} has {len(signatures)} compiled signatures, not 1: "
                    "run it once (cache.warm) before exporting it"
                )
            compiler.export(name, signatures[0])(dispatcher.py_func)
        compiler.compile()
        built = module_path(Path(scratch))
        record = {**_expected_record(), "exports": list(functions)}
        os.replace(built, module_path(folder))
        staged = Path(scratch) / _RECORD
        staged.write_text(json.dumps(record), encoding="utf-8")
        os.replace(staged, folder / _RECORD)
    _LOADED.pop(folder, None)
    return time.perf_counter() - started


def remove(folder: Path) -> None:
    """Delete the module of ``folder`` and its record, if any (best effort)."""
    _LOADED.pop(folder, None)
    with contextlib.suppress(OSError):
        (folder / _RECORD).unlink()
    with contextlib.suppress(OSError):
        module_path(folder).unlink()
    for scratch in folder.glob(".aot-build-*"):
        shutil.rmtree(scratch, ignore_errors=True)
