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
import threading
import time
import warnings
from collections.abc import Sequence
from typing import Any

from pipeline.errors import PipelineError  # the package's import set the BLAS threads


class _Parser(argparse.ArgumentParser):
    """argparse with its errors on one line (``Error: pipeline query: …``), exit status 2."""

    def error(self, message: str) -> Any:
        print(f"Error: {self.prog}: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)


class _Terminated(KeyboardInterrupt):
    """SIGTERM: the command stops as on Ctrl-C."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _terminate(signum: int, frame: object) -> None:
    raise _Terminated(signum)


#: Seconds the main thread may stay inside one compiled call after SIGINT/SIGTERM.
STUCK_AFTER_SIGNAL_S = 0.6
_WATCHER = "pipeline-signal-watch"


def _watch_signals() -> None:
    """End the process when a signal finds the main thread stuck in compiled code.

    Python runs a signal's handler only between bytecodes; inside one long call into
    C (a numba compilation, an eigensolver, a DuckDB scan) Ctrl-C would wait for it.
    The interpreter's C-level handler writes each signal's number to a wake-up pipe;
    this thread reads it and, when the main thread is still at the same instruction
    :data:`STUCK_AFTER_SIGNAL_S` later (its handler never ran), prints the one line of
    an interrupt and exits with 128 + the signal number. Every file is written under a
    temporary name and renamed, so nothing stored is left half-written.
    """
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)
    try:
        signal.set_wakeup_fd(write_end, warn_on_full_buffer=False)
    except ValueError:  # not the main thread (an embedding caller): leave signals alone
        return
    main = threading.main_thread()

    def position() -> tuple[int, int] | None:
        frame = sys._current_frames().get(main.ident or -1)
        return None if frame is None else (id(frame), frame.f_lasti)

    def watch() -> None:
        while data := os.read(read_end, 64):
            signum = data[-1]
            if signum not in (signal.SIGINT, signal.SIGTERM):
                continue
            before = position()
            time.sleep(STUCK_AFTER_SIGNAL_S)
            if before is not None and position() == before:
                name = signal.Signals(signum).name
                print(f"Interrupted ({name}).", file=sys.stderr, flush=True)
                os._exit(128 + signum)

    threading.Thread(target=watch, name=_WATCHER, daemon=True).start()


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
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
    if args.command != "study" and threading.current_thread() is threading.main_thread():
        # A study stops on SIGTERM in its own way (storing what finished, then its workers).
        signal.signal(signal.SIGTERM, _terminate)
        _watch_signals()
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

    processes = sys.modules.get("multiprocessing")  # none if never imported
    # Daemon threads (the watcher, a query's DuckDB worker still unwinding) are joined by
    # no exit: tearing the interpreter down under one still in C++ aborts the process.
    others = [t for t in threading.enumerate() if not t.daemon]
    if len(others) > 1 or (processes is not None and processes.active_children()):
        sys.exit(status)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a reader gone (`| head`) or a closed stream
            pass
    os._exit(status)
