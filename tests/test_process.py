"""Process helpers: freed heap memory goes back to the system; a child dies with its parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc malloc_trim")
def test_return_freed_memory_hands_back_a_freed_heap():
    """220 MB of 1 kB blocks (too big for Python's small-object pools, so glibc's heap), then all but
    every 11th freed: the freed runs lie between live blocks, so glibc keeps their pages until they
    are trimmed. Run in a fresh interpreter so that the test's own heap does not blur the figures."""
    code = textwrap.dedent("""
        import psutil
        from augment.process import return_freed_memory
        proc = psutil.Process()
        blocks = [bytes(1000) for _ in range(220_000)]
        before = proc.memory_info().rss
        kept = blocks[::11]
        del blocks
        freed = proc.memory_info().rss
        return_freed_memory()
        after = proc.memory_info().rss
        print((before - freed) / 2**20, (freed - after) / 2**20, len(kept))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True).stdout
    dropped_mb, returned_mb, _ = (float(x) for x in out.split())
    assert dropped_mb < 20, out  # freeing alone: glibc keeps nearly all of the 200 MB
    assert returned_mb > 100, out  # the trim returns the whole pages inside the freed runs


_CHILD = textwrap.dedent("""
    import sys, time
    import augment.process as p
    if sys.argv[1] == "watchdog":  # the macOS path, taken on Linux too
        p.PARENT_POLL_S = 0.05
        p.sys = type("S", (), {"platform": "darwin"})()
    print(p.die_with_parent(int(sys.argv[2])), flush=True)
    time.sleep(600)
""")
_PARENT = textwrap.dedent("""
    import os, subprocess, sys
    child = subprocess.Popen([sys.executable, "-c", sys.argv[2], sys.argv[1], str(os.getpid())],
                             stdout=subprocess.PIPE, text=True)
    print(child.pid, child.stdout.readline().strip(), flush=True)
    child.wait()
""")


@pytest.mark.parametrize("mechanism", ["prctl", "watchdog"])
def test_a_child_dies_when_its_parent_is_killed(mechanism):
    """A parent starts a child that calls die_with_parent with the parent's pid; SIGKILL of the parent
    ends the child (prctl: at once; watchdog: within a poll)."""
    import psutil

    if mechanism == "prctl" and not sys.platform.startswith("linux"):
        pytest.skip("prctl is Linux only")
    parent = subprocess.Popen([sys.executable, "-c", _PARENT, mechanism, _CHILD], stdout=subprocess.PIPE, text=True,
                              start_new_session=True)
    try:
        pid, used = parent.stdout.readline().split()
        assert used == mechanism
        child = psutil.Process(int(pid))
        assert child.is_running() and child.ppid() == parent.pid
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        _, alive = psutil.wait_procs([child], timeout=20)
        assert not [c for c in alive if c.status() != psutil.STATUS_ZOMBIE], "the child outlived its parent"
    finally:
        try:
            os.killpg(parent.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
