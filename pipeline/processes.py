"""What a forked child process of the package does to end with its parent.

Both rooms that fork (``execution``, for the report's background computation, and
``report``, for its figure workers) need the same guard, and neither may import the
other; like :mod:`pipeline.errors` this room imports nothing of the package.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys


def die_with_parent(parent_pid: int) -> None:
    """In a forked child: be killed by the kernel when the parent ends (Linux).

    A parent killed outright (SIGKILL, the OOM killer) runs no clean-up, and the
    child would go on alone for a minute or more.
    """
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # PDEATHSIG
    if os.getppid() != parent_pid:  # the parent died before the guard was set
        os._exit(1)
