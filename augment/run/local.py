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


def _init_worker(recipe_json: str, base: str, root: str, threads: int, env: dict[str, str]) -> None:
    global _CTX, _LAYOUT
    from ..process import exit_without_teardown_at_exit

    exit_without_teardown_at_exit()  # first, so that it runs after the hooks torch and drjit register
    os.environ.update(env)  # the parent's Mitsuba variant choice, before anything imports drjit
    from ..render.mitsuba import set_render_threads
    from .pipeline import RunContext

    set_render_threads(threads)
    _CTX = RunContext.load(Recipe.model_validate_json(recipe_json), Path(base))
    _LAYOUT = DatasetLayout(Path(root))


def _ready() -> int:
    """A no-op task: submitting one per worker spawns the workers, whose initialiser then runs."""
    return os.getpid()


def _work(index: int) -> dict[str, Any]:
    from .pipeline import run_sequence

    assert _CTX is not None and _LAYOUT is not None, "worker not initialised"
    return run_sequence(_CTX, index, _LAYOUT)


@contextmanager
def worker_pool(recipe: Recipe, base: Path, layout: DatasetLayout, workers: int, threads: int | None
                ) -> Iterator[ProcessPoolExecutor | None]:
    """``workers`` spawned processes, started now; None when ``workers <= 1`` (render in-process).

    Each worker imports torch and Mitsuba and loads rig and model (2.5-4 s here), so they are started
    before the main process loads its own context to check the inputs, and both overlap. On an
    error in the block the workers are terminated rather than waited for, since none has been
    given a sequence yet or every sequence they finished is already committed."""
    if workers <= 1:
        yield None
        return
    from ..render.variant import child_env

    if threads is None:
        threads = max(1, (os.cpu_count() or 1) // workers)  # each worker its share of the cores
    init = (recipe.model_dump_json(), str(base), str(layout.root), threads, child_env())
    before = set(mp.active_children())
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_init_worker,
                               initargs=init)
    try:
        for _ in range(workers):
            pool.submit(_ready)
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    spawned = set(mp.active_children()) - before
    try:
        yield pool
    except BaseException:
        for proc in spawned:
            proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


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


def run_local(ctx: Any, layout: DatasetLayout, indices: Sequence[int], pool: ProcessPoolExecutor | None,
              frames_of: Callable[[int], int], show_progress: bool = True, threads: int | None = None
              ) -> list[dict[str, Any]]:
    """Render ``indices`` with ``ctx`` (a loaded ``RunContext``) in this process when ``pool`` is
    None (on ``threads`` render threads; default drjit's, every core), else on the workers of
    ``pool`` (from ``worker_pool``), which load their own. Returns the meta rows in completion
    order. Fails fast on the first error (committed sequences stay; ``--resume`` continues)."""
    global _CTX, _LAYOUT
    rows: list[dict[str, Any]] = []
    total = sum(frames_of(i) for i in indices)
    with progress_bar(total, show_progress) as advance:
        if pool is None:
            if threads is not None:
                from ..render.mitsuba import set_render_threads

                set_render_threads(threads)
            _CTX, _LAYOUT = ctx, layout
            for i in indices:
                rows.append(_work(i))
                advance(frames_of(i))
            return rows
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
