"""Local backend: sequences on a pool of spawned worker processes, one Mitsuba scene per sequence.

Workers are spawned, not forked: a forked drjit runs single-threaded, and spawned workers build
their own ``RunContext`` (rig, model) once in the initializer.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from ..dataset.layout import DatasetLayout
from ..recipe.schema import Recipe

_CTX: Any = None
_LAYOUT: DatasetLayout | None = None


def _init_worker(recipe_json: str, base: str, root: str, threads: int) -> None:
    global _CTX, _LAYOUT
    from ..render.mitsuba import set_render_threads
    from .pipeline import RunContext

    set_render_threads(threads)
    _CTX = RunContext.load(Recipe.model_validate_json(recipe_json), Path(base))
    _LAYOUT = DatasetLayout(Path(root))


def _work(index: int) -> dict[str, Any]:
    from .pipeline import run_sequence

    assert _CTX is not None and _LAYOUT is not None, "worker not initialised"
    return run_sequence(_CTX, index, _LAYOUT)


@contextmanager
def progress_bar(total_frames: int, enabled: bool) -> Iterator[Callable[[int], None]]:
    """Yields ``advance(frames)``; a rich bar with frames done, rate and ETA when ``enabled``."""
    if not enabled:
        yield lambda n: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(TextColumn("[bold]rendering"), BarColumn(), MofNCompleteColumn(), TextColumn("frames"),
                  TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn()) as bar:
        task = bar.add_task("frames", total=total_frames)
        yield lambda n: bar.advance(task, n)


def run_local(ctx: Any, layout: DatasetLayout, indices: Sequence[int], workers: int,
              frames_of: Callable[[int], int], show_progress: bool = True, threads: int | None = None
              ) -> list[dict[str, Any]]:
    """Render ``indices`` with ``ctx`` (a loaded ``RunContext``) in this process, or on ``workers``
    spawned processes that each load their own, each rendering on ``threads`` threads (default:
    its share of the cores; in-process: drjit's default, every core). Returns the meta rows in
    completion order. Fails fast on the first error (committed sequences stay; ``--resume`` continues)."""
    global _CTX, _LAYOUT
    rows: list[dict[str, Any]] = []
    total = sum(frames_of(i) for i in indices)
    with progress_bar(total, show_progress) as advance:
        if workers <= 1 or len(indices) <= 1:
            if threads is not None:
                from ..render.mitsuba import set_render_threads

                set_render_threads(threads)
            _CTX, _LAYOUT = ctx, layout
            for i in indices:
                rows.append(_work(i))
                advance(frames_of(i))
            return rows
        spawn = mp.get_context("spawn")
        if threads is None:
            threads = max(1, (os.cpu_count() or 1) // workers)  # each worker its share of the cores
        init = (ctx.recipe.model_dump_json(), str(ctx.base), str(layout.root), threads)
        with ProcessPoolExecutor(max_workers=workers, mp_context=spawn, initializer=_init_worker, initargs=init) as pool:
            pending = {pool.submit(_work, i): i for i in indices}
            while pending:
                done, _ = wait(pending, return_when=FIRST_EXCEPTION)
                for fut in done:
                    i = pending.pop(fut)
                    exc = fut.exception()
                    if exc is not None:
                        for other in pending:
                            other.cancel()
                        raise exc
                    rows.append(fut.result())
                    advance(frames_of(i))
    return rows
