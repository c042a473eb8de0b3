"""Local backend: sequences on a pool of spawned worker processes, one Mitsuba scene per sequence.

Workers are spawned, not forked: a forked drjit runs single-threaded, and spawned workers build
their own ``RunContext`` (rig, model) once in the initializer. The main process is one of the
workers: it has loaded the context already (to check the inputs), so it renders from the start.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import threading
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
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
    """Render ``indices`` (in this order of dispatch) with ``ctx`` (a loaded ``RunContext``): in this
    process, and with ``workers`` > 1 also on ``workers - 1`` spawned processes that each load their
    own. Each renders on ``threads`` threads (default: its share of the cores; one process alone:
    drjit's default, every core). Returns the meta rows in completion order. Fails fast on the first
    error (committed sequences stay; ``--resume`` continues)."""
    global _CTX, _LAYOUT
    workers = max(1, min(workers, len(indices)))
    if threads is None and workers > 1:
        threads = max(1, (os.cpu_count() or 1) // workers)  # each worker its share of the cores
    if threads is not None:
        from ..render.mitsuba import set_render_threads

        set_render_threads(threads)
    _CTX, _LAYOUT = ctx, layout
    todo = deque(indices)
    rows: list[dict[str, Any]] = []
    with progress_bar(sum(frames_of(i) for i in indices), show_progress) as advance:
        if workers == 1:
            while todo:
                i = todo.popleft()
                rows.append(_work(i))
                advance(frames_of(i))
            return rows
        # This process already holds the context, so it renders too instead of waiting while the
        # spawned workers start (imports, rig and model loading): N workers cost N - 1 start-ups.
        init = (ctx.recipe.model_dump_json(), str(ctx.base), str(layout.root), threads)
        lock = threading.Lock()
        with ProcessPoolExecutor(max_workers=workers - 1, mp_context=mp.get_context("spawn"),
                                 initializer=_init_worker, initargs=init) as pool:
            feeder = _PoolFeeder(pool, workers - 1, todo, lock, rows, advance, frames_of)
            feeder.start()
            try:
                while not feeder.failed.is_set():
                    with lock:
                        if not todo:
                            break
                        i = todo.popleft()
                    row = _work(i)
                    with lock:
                        rows.append(row)
                        advance(frames_of(i))
            except BaseException:
                feeder.stop()
                raise
            feeder.join()
        if feeder.error is not None:
            raise feeder.error
    return rows


class _PoolFeeder(threading.Thread):
    """Keeps ``slots`` sequences in flight on the pool, taking indices from the shared queue."""

    def __init__(self, pool: ProcessPoolExecutor, slots: int, todo: deque, lock: threading.Lock,
                 rows: list, advance: Callable[[int], None], frames_of: Callable[[int], int]) -> None:
        super().__init__(daemon=True)
        self.pool, self.slots, self.todo, self.lock = pool, slots, todo, lock
        self.rows, self.advance, self.frames_of = rows, advance, frames_of
        self.failed, self.error = threading.Event(), None
        self._stopping = threading.Event()

    def _next(self) -> int | None:
        with self.lock:
            return self.todo.popleft() if self.todo and not self._stopping.is_set() else None

    def run(self) -> None:
        pending: dict = {}
        try:
            while True:
                while len(pending) < self.slots and (i := self._next()) is not None:
                    pending[self.pool.submit(_work, i)] = i
                if not pending:
                    return
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = pending.pop(fut)
                    row = fut.result()  # re-raises a worker's error
                    with self.lock:
                        self.rows.append(row)
                        self.advance(self.frames_of(i))
        except BaseException as exc:  # noqa: BLE001  (handed to the main thread)
            self.error = exc
            self.failed.set()
            for fut in pending:
                fut.cancel()

    def stop(self) -> None:
        self._stopping.set()
