"""Process exit without the interpreter's teardown, for processes whose work is complete; and
handing freed heap memory back to the system in long-running workers.

With torch and Mitsuba loaded, Python's own teardown (the final garbage collection, then every
module's objects) takes 0.5-0.9 s per process, and a run waits for its own and its workers'.
Skipping it is safe once every output is written and closed: files are committed by rename,
so there is nothing left to flush but the standard streams and logging.
"""

from __future__ import annotations

import atexit
import ctypes
import logging
import os
import sys


def exit_now(code: int) -> None:
    """Flush the standard streams and logging, then end the process with ``code`` at once."""
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # closed or a broken pipe: nothing more can be said
            pass
    os._exit(code)


def exit_without_teardown_at_exit() -> None:
    """For a spawned worker: end the process right after the other ``atexit`` hooks have run.

    Call it before importing anything that registers its own hooks: ``atexit`` runs hooks last
    registered first, so this one runs after theirs. The exit code is 0; a pool notices a worker
    that died early by its closed pipe, not by its exit code."""
    atexit.register(exit_now, 0)


def return_freed_memory() -> None:
    """Hand the heap pages that are free back to the system (glibc ``malloc_trim``; elsewhere nothing).

    glibc keeps freed heap memory for reuse, and a worker's sequences (each a new scene, its buffers
    and arrays) leave it fragmented: over 1,000 frames RSS rose 12 % above the first sequence's
    without this and 3 % with it (``benchmarks/run/run_memory.py``): retained free memory, not a leak."""
    if not sys.platform.startswith("linux"):
        return
    try:
        trim = ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):  # not glibc (e.g. musl)
        return
    trim(0)


PR_SET_PDEATHSIG = 1
"""``prctl`` option (linux/prctl.h): the signal this process gets when its parent ends."""
PARENT_POLL_S = 0.5
"""How often the portable watchdog looks at the parent pid."""


def die_with_parent(parent_pid: int) -> str:
    """End this process when process ``parent_pid`` (its parent) ends, even by SIGKILL, so that a
    worker of a killed run does not go on rendering and committing. Returns the mechanism used.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, then a check of ``getppid()`` for a parent that
    died before the call. The signal follows the parent *thread* that started this process, so
    workers are started from the main thread (``run.local.worker_pool``). Elsewhere (macOS), or if
    prctl fails: a daemon thread that exits the process once its parent pid changes (the orphan is
    re-parented), checked every ``PARENT_POLL_S``."""
    import signal

    if os.getppid() != parent_pid:
        os._exit(1)  # the parent is gone already
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            ok = libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
        except (OSError, AttributeError):
            ok = False
        if ok:
            if os.getppid() != parent_pid:  # it died between the check above and prctl
                os._exit(1)
            return "prctl"
    import threading

    threading.Thread(target=_watch_parent, args=(parent_pid,), name="augment-parent-watchdog", daemon=True).start()
    return "watchdog"


def _watch_parent(parent_pid: int) -> None:
    import time

    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    os._exit(1)
