"""Where numba keeps the compiled kernels, and building them before a run needs them.

numba caches each kernel beside its source (``__pycache__``) or in the user's cache
folder; with neither writable (a read-only install and no home directory) it refuses
to cache and every kernel fails. :func:`configure` (run when ``pipeline.model.fast`` is
imported, before any kernel is defined) keeps numba's choice when it works and
otherwise points ``NUMBA_CACHE_DIR`` at a folder in the temporary directory.

:func:`warm` compiles (or loads) every registered compiled method once: ``make venv``
runs it (``python -m pipeline.model.fast``), so users never wait for the
compiler. :func:`ensure_compiled` runs before a process's first compiled run: when the
cache holds no kernels it says so in the log and compiles under a file lock in the
cache folder, so the worker processes of one node compile once and the others load.

numba checks a cached kernel against its own source file only: a kernel whose inlined
callee in another module changed (``events.py`` under ``integrators.py``, the bit-rock
law under the rhs) would load stale machine code after an update. :func:`configure`
therefore keeps the kernels in a sub-folder named by a digest of every source file of
``pipeline.model``, so that any change to the model compiles afresh, and removes the
sub-folders of other digests beside it.
This module is the model's one exception to "no file I/O": numba's cache is files.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

LOGGER = logging.getLogger("pipeline.model.fast")
CACHE_ENV = "NUMBA_CACHE_DIR"
PACKAGE_DIR = Path(__file__).resolve().parent
MODEL_DIR = PACKAGE_DIR.parent
LOCK_NAME = "pipeline-kernels.lock"
DIGEST_PREFIX = "pipeline-kernels-"


def _usable(directory: Path) -> bool:
    """numba's own test of a cache folder: it can be created and written to."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError:
        return False
    return True


def _user_cache_dir() -> Path:
    from numba.misc.appdirs import AppDirs

    return Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)


def fallback_dir() -> Path:
    """The cache folder used when neither of numba's own is writable."""
    return Path(tempfile.gettempdir()) / f"pipeline-numba-cache-{os.getuid()}"


def source_digest() -> str:
    """A digest of every source file of ``pipeline.model``, which the kernels inline."""
    digest = hashlib.sha256()
    for path in sorted(MODEL_DIR.rglob("*.py")):
        digest.update(path.relative_to(MODEL_DIR).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _base_dir() -> Path:
    """The first writable of the user's ``NUMBA_CACHE_DIR``, the install, home, temp."""
    if os.environ.get(CACHE_ENV):
        user = Path(os.environ[CACHE_ENV])
        # a worker inherits its parent's choice, which already ends in a digest folder
        return user.parent if user.name.startswith(DIGEST_PREFIX) else user
    if _usable(PACKAGE_DIR / "__pycache__"):
        return PACKAGE_DIR / "__pycache__"
    if _usable(user := _user_cache_dir()):  # (numba's own module: only when it is needed)
        return user
    LOGGER.info("numba cache: neither the install nor the home folder is writable; "
                "using the temporary directory")  # fmt: skip
    return fallback_dir()


def _remove_other_digests(base: Path, keep: Path) -> None:
    """Delete the kernels compiled from other versions of this checkout (best effort).

    Only in the install's own ``__pycache__``: a shared folder may serve other installs.
    """
    if base != PACKAGE_DIR / "__pycache__":
        return
    with contextlib.suppress(OSError):
        for folder in base.glob(DIGEST_PREFIX + "*"):
            if folder != keep and folder.is_dir():
                shutil.rmtree(folder, ignore_errors=True)
        for stale in (*base.glob("*.nbi"), *base.glob("*.nbc")):  # from before the digests
            stale.unlink()


_CONFIGURED: list[Path] = []


def configure() -> Path:
    """Point numba at a writable cache folder of this model version; return it."""
    _CONFIGURED[:] = [folder := _configure()]
    return folder


def kernels_folder() -> Path:
    """The cache folder of this model version (:func:`configure`'s), without loading numba."""
    return _CONFIGURED[0] if _CONFIGURED else configure()


def _configure() -> Path:
    base = _base_dir()
    folder = base / f"{DIGEST_PREFIX}{source_digest()}"
    if os.environ.get(CACHE_ENV) != str(folder):
        with contextlib.suppress(OSError):
            folder.mkdir(parents=True, exist_ok=True)
            _remove_other_digests(base, folder)
    os.environ[CACHE_ENV] = str(folder)
    if "numba" in sys.modules:  # numba read its configuration already
        from numba.core import config

        config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]
    return folder


def _kernels() -> list[object]:
    """The top-level compiled kernels whose cache entries show whether the cache is built:
    numba's dispatchers of what the ahead-of-time module exports."""
    from pipeline.model.fast import aot

    return list(aot.jit_functions().values())


def cache_is_built() -> bool:
    """True when numba's cache holds an entry for every top-level kernel."""
    for kernel in _kernels():
        cache = getattr(kernel, "_cache", None)
        index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
        if index is None or not os.path.exists(index):
            return False
    return True


def cache_folder() -> Path:
    """The folder numba writes the kernels' cache to."""
    cache = getattr(_kernels()[0], "_cache", None)
    return Path(getattr(cache, "_cache_path", fallback_dir()))


#: The run that compiles one method's kernels (a 0.1-s run of the method named), which
#: the driver gives when it loads (:func:`use_warm_up`): this module builds the driver's
#: kernels by running them, and the driver asks it to at its first run, so the driver
#: imports this module and never the other way round.
_WARM_UP: list[Callable[[str], object]] = []


def use_warm_up(run: Callable[[str], object]) -> None:
    """Let :func:`warm` compile a method by ``run(method)`` too (the Tucker–Wang driver's
    run, then the RGD driver's: each compiles the kernels it calls)."""
    if run not in _WARM_UP:
        _WARM_UP.append(run)


def warm(methods: tuple[str, ...] | None = None) -> dict[str, float]:
    """Compile or load the metrics' reductions and every compiled method (a 0.1-s run
    each); seconds of each, by method name and ``"reductions"``."""
    from pipeline.model.fast import reductions
    from pipeline.model.methods import INTEGRATORS

    if not _WARM_UP:  # the package imports the driver with this module: never
        raise RuntimeError("no warm-up run: import pipeline.model.fast, not its cache alone")
    names = methods or tuple(name for name, row in INTEGRATORS.items() if row.compiled)
    started = time.perf_counter()
    reductions.warm()
    seconds = {"reductions": time.perf_counter() - started}
    for name in names:
        started = time.perf_counter()
        for run in _WARM_UP:
            run(name)
        seconds[name] = time.perf_counter() - started
    return seconds


@contextlib.contextmanager
def _node_lock(folder: Path) -> Iterator[None]:
    """An exclusive lock shared by every process that uses ``folder`` (one node's workers)."""
    import fcntl

    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / LOCK_NAME, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


_READY = False


def ensure_compiled() -> None:
    """Before this process's first compiled run: compile the kernels once per node if needed."""
    global _READY
    if _READY:
        return
    _READY = True
    if cache_is_built():
        return
    folder = cache_folder()
    LOGGER.warning("no compiled kernels in the numba cache at %s: building them once for "
                   "this machine (20–90 s; while another process builds them, this one "
                   "waits, then loads them)", folder)  # fmt: skip
    try:
        with _node_lock(folder):
            if not cache_is_built():  # another process may have built it while we waited
                seconds = warm()
                LOGGER.warning("compiled the kernels in %.0f s", sum(seconds.values()))
                took, failure = build_module(kernels_folder())
                if failure:
                    LOGGER.warning("compiled kernels: %s", failure)
                else:
                    LOGGER.warning("compiled the kernels' module in %.0f s: the node's other "
                                   "processes load it without numba", took)  # fmt: skip
    except OSError as error:  # no lock possible: compile in this process all the same
        LOGGER.warning("could not lock the numba cache (%s); compiling in this process", error)


def build_module(folder: Path) -> tuple[float, str]:
    """Build the ahead-of-time module in ``folder``: ``(seconds, "")``, or ``(0, why not)``.

    A failure (no C compiler, say) leaves no partial module: the runs load numba's cache.
    """
    from pipeline.model.fast import aot

    try:
        return aot.build(folder), ""
    except Exception as error:  # whatever numba's or the C compiler raise: the JIT path stays
        aot.remove(folder)
        why = " ".join(str(error).split())  # compilers' messages run over several lines
        return 0.0, (f"no ahead-of-time module ({type(error).__name__}: {why}); "
                     "runs will load numba's cache instead")  # fmt: skip


def main() -> None:
    """``python -m pipeline.model.fast``: build the cache of every compiled method, then the
    ahead-of-time module of the driver's kernels (:mod:`~pipeline.model.fast.aot`)."""
    from pipeline.model.fast import aot

    global _READY
    folder = configure()
    _READY = True  # this process builds both, here: not ensure_compiled at the first run
    asked = os.environ.get(aot.KERNELS_ENV)
    os.environ[aot.KERNELS_ENV] = "jit"  # warm numba's dispatchers: the module exports them
    try:
        for method, took in warm().items():
            print(f"compiled kernels: {method:<16} {took:6.2f} s  (cache: {folder})")
    finally:
        if asked is None:
            del os.environ[aot.KERNELS_ENV]
        else:
            os.environ[aot.KERNELS_ENV] = asked
    if aot.load(folder) is not None:  # built for these sources, this CPU and this numpy
        print(f"compiled kernels: {'ahead of time':<16} up to date ({aot.module_path(folder)})")
        return
    took, failure = build_module(folder)
    if failure:
        print(f"compiled kernels: {failure}", file=sys.stderr)
        return
    print(f"compiled kernels: {'ahead of time':<16} {took:6.2f} s  ({aot.module_path(folder)})")
