"""Command line: ``pipeline SUB-COMMAND ...`` (also ``python -m pipeline``).

Each sub-command lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a callable
``(args) -> int`` (the exit status). User errors print ``Error: ...`` on one line
and exit with status 2 (so do file-system errors: a read-only or missing folder, a name
too long); ``--debug`` shows the traceback instead. Warnings print as one
``Warning: ...`` line each. An interrupt (Ctrl-C, or SIGTERM from ``timeout``, systemd
or a batch scheduler) exits with 128 + the signal number after the command has stored
what it finished.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import signal
import sys
import warnings
from collections.abc import Sequence
from typing import Any

# Before numpy loads: OpenBLAS otherwise starts a thread per core that spins at start-up
# (0.1 s of CPU a process) and helps nothing here: the matrices of a command are small
# (the compiled kernels use no BLAS), and the cores go to the study's or report's workers.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pipeline.errors import PipelineError  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pipeline", description="Drill-string vibration simulator and study pipeline."
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module_info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if module_info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{module_info.name}")
        module.register(subparsers)
    return parser


def _warning_line(message: Any, category: Any, *args: Any, **kwargs: Any) -> None:
    print(f"Warning: {message}", file=sys.stderr)


def _os_error_line(error: OSError) -> str:
    where = f"{error.filename}: " if error.filename else ""
    return f"{where}{error.strerror or error}"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.debug:
        warnings.showwarning = _warning_line
    try:
        return int(args.func(args))
    except PipelineError as error:
        if args.debug:
            raise
        print(f"Error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:
        signum = int(getattr(interrupt, "signum", signal.SIGINT))
        kept = getattr(interrupt, "kept", "")  # how many runs a study kept, when it says
        print(f"Interrupted ({signal.Signals(signum).name}).{' ' + kept if kept else ''}",
              file=sys.stderr)  # fmt: skip
        return 128 + signum
    except BrokenPipeError:
        # The reader went away (`pipeline study x --dry-run | head`): stop quietly, and
        # point stdout at /dev/null so Python's own flush at exit does not complain.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except OSError as error:  # the file system refused: a user's folder, not a bug
        if args.debug:
            raise
        print(f"Error: {_os_error_line(error)}", file=sys.stderr)
        return 2


def entry() -> None:
    """The ``pipeline`` command (and ``python -m pipeline``): :func:`main`, then exit."""
    exit_now(main())


def exit_now(status: int) -> None:
    """End the process with ``status`` without Python's teardown of every module.

    That teardown frees the objects of every loaded module one by one: after a report
    (matplotlib, pandas, the figures' data) it took 0.3–0.4 s of a 5-s command, with
    every file already written and closed. The exit handlers still run and the
    standard streams are flushed; with other threads or child processes still alive
    (a study's workers and their managers) the ordinary exit joins them instead.
    """
    import atexit
    import threading

    processes = sys.modules.get("multiprocessing")  # none if never imported
    if threading.active_count() > 1 or (processes is not None and processes.active_children()):
        sys.exit(status)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a reader gone (`| head`) or a closed stream
            pass
    os._exit(status)
