"""Local backend: sequences on this process and a pool of spawned worker processes, one Mitsuba
scene per sequence.

``--workers N`` means N rendering processes: this one, which has loaded the run context anyway to
check the inputs, and N - 1 spawned workers. Workers are spawned, not forked: a forked drjit runs
single-threaded, and spawned workers build their own ``RunContext`` (rig, model) once in the
initializer. Sequences are handed out longest first to whichever process is free.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import threading
from collections import deque
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence

from ..dataset.layout import DatasetLayout
from ..errors import AugmentError
from ..recipe.schema import Recipe
from .backend import BackendSettings, progress_bar

if TYPE_CHECKING:
    from .pipeline import RunContext

_CTX: Any = None
_LAYOUT: DatasetLayout | None = None


def _init_worker(recipe_json: str, base: str, root: str, threads: int, env: dict[str, str], parent: int) -> None:
    global _CTX, _LAYOUT
    from ..process import die_with_parent, exit_without_teardown_at_exit

    die_with_parent(parent)  # a `kill -9` of the run must not leave this worker rendering on its own
    exit_without_teardown_at_exit()  # first of the atexit hooks, so that it runs after those torch and drjit register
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


@dataclass(frozen=True)
class WorkerPool:
    """Spawned workers (``worker_pool``) beside this process."""

    executor: ProcessPoolExecutor
    spawned: int
    """Worker processes besides this one."""
    threads: int
    """Render threads of each process, this one included."""


@contextmanager
def worker_pool(recipe: Recipe, base: Path, layout: DatasetLayout, workers: int, threads: int | None
                ) -> Iterator[WorkerPool | None]:
    """``workers - 1`` spawned processes, started now (this process is the last renderer); None when
    ``workers <= 1`` (render in-process only).

    Each worker imports torch and Mitsuba and loads rig and model (2.5-4 s here), so they are started
    before the main process loads its own context to check the inputs, and both overlap. On an
    error in the block the workers are terminated rather than waited for, since every sequence they
    finished is already committed."""
    if workers <= 1:
        yield None
        return
    from ..render.variant import child_env

    if threads is None:
        threads = max(1, (os.cpu_count() or 1) // workers)  # each process its share of the cores
    init = (recipe.model_dump_json(), str(base), str(layout.root), threads, child_env(), os.getpid())
    before = set(mp.active_children())
    # Every worker is started here, by the submits below, on this (the main) thread: the parent-death
    # signal of a worker follows the thread that started it (process.die_with_parent).
    pool = ProcessPoolExecutor(max_workers=workers - 1, mp_context=mp.get_context("spawn"), initializer=_init_worker,
                               initargs=init)
    try:
        for _ in range(workers - 1):
            pool.submit(_ready)
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    spawned = set(mp.active_children()) - before
    try:
        yield WorkerPool(pool, workers - 1, threads)
    except BaseException:
        for proc in spawned:
            proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def run_local(ctx: Any, layout: DatasetLayout, indices: Sequence[int], pool: WorkerPool | None,
              frames_of: Callable[[int], int], show_progress: bool = True, threads: int | None = None
              ) -> list[dict[str, Any]]:
    """Render ``indices`` (in the order given) with ``ctx`` (a loaded ``RunContext``): in this process
    alone when ``pool`` is None (on ``threads`` render threads; default drjit's, every core), else in
    this process and the workers of ``pool`` (``worker_pool``), each taking the next sequence when
    it is free. Returns the meta rows in completion order. On the first error no further sequence
    is started, and the error is raised once this process's current one ends (committed sequences
    stay; ``--resume`` continues)."""
    global _CTX, _LAYOUT
    from ..render.mitsuba import set_render_threads

    render_threads = pool.threads if pool is not None else threads
    if render_threads is not None:
        set_render_threads(render_threads)
    _CTX, _LAYOUT = ctx, layout
    hand_out = _HandOut(indices)
    with progress_bar(sum(frames_of(i) for i in indices), show_progress) as advance:
        feeders = [threading.Thread(target=_feed_worker, args=(pool.executor, hand_out, advance, frames_of), daemon=True)
                   for _ in range(pool.spawned if pool is not None else 0)]
        for t in feeders:
            t.start()
        try:
            while (i := hand_out.next()) is not None:
                hand_out.done(_work(i))
                advance(frames_of(i))
        except BaseException as exc:
            hand_out.fail(exc)
            raise  # the pool's context terminates the workers
        for t in feeders:
            t.join()
    if hand_out.error is not None:
        raise hand_out.error
    return hand_out.rows


@dataclass(frozen=True)
class LocalBackend:
    """The local ``backend.Backend``: this process and the spawned workers of ``pool`` (if any)."""

    pool: WorkerPool | None
    threads: int | None
    """``--threads`` (render threads of this process when it renders alone; None: drjit's default)."""

    def render(self, ctx: RunContext, layout: DatasetLayout, indices: Sequence[int], frames_of: Callable[[int], int],
               show_progress: bool = True) -> list[dict[str, Any]]:
        return run_local(ctx, layout, indices, self.pool, frames_of, show_progress, self.threads)


@contextmanager
def open_local(settings: BackendSettings) -> Iterator[LocalBackend]:
    """The local backend: ``settings.workers`` rendering processes (started now, ``worker_pool``), or
    this one alone when there is only one sequence to render."""
    workers = settings.workers if settings.n_sequences > 1 else 1
    with worker_pool(settings.recipe, settings.base, settings.layout, workers, settings.threads) as pool:
        yield LocalBackend(pool, settings.threads)


class _HandOut:
    """Sequence indices handed to whichever renderer asks first; the first error stops the hand-out."""

    def __init__(self, indices: Sequence[int]) -> None:
        self._todo = deque(indices)
        self._lock = threading.Lock()
        self.rows: list[dict[str, Any]] = []
        self.error: BaseException | None = None

    def next(self) -> int | None:
        with self._lock:
            return self._todo.popleft() if self._todo and self.error is None else None

    def done(self, row: dict[str, Any]) -> None:
        with self._lock:
            self.rows.append(row)

    def fail(self, exc: BaseException) -> None:
        with self._lock:
            self.error = self.error or exc


def _feed_worker(executor: ProcessPoolExecutor, hand_out: _HandOut, advance: Callable[[int], None],
                 frames_of: Callable[[int], int]) -> None:
    """A thread of this process that keeps one spawned worker busy: one sequence at a time, so the
    next one goes to whichever process is free first."""
    while (i := hand_out.next()) is not None:
        try:
            row = executor.submit(_work, i).result()
        except BrokenProcessPool as exc:
            died = AugmentError(f"a worker process died (killed, or out of memory?) while rendering sequence {i}; "
                                "the sequences already committed are kept: run again with --resume to finish")
            died.__cause__ = exc
            hand_out.fail(died)
            return
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread, which raises it
            hand_out.fail(exc)
            return
        hand_out.done(row)
        advance(frames_of(i))
