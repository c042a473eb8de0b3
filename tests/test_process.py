"""Process helpers: freed heap memory goes back to the system."""

from __future__ import annotations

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
