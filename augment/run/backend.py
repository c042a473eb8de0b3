"""The backends that render the sequences of ``augment run``: one protocol, ``Backend``, and its two
implementations, ``local`` (this process and spawned workers, ``run.local``) and ``ray`` (one Ray
task per sequence, ``run.ray_backend``; Ray is imported only when that backend starts).

``open_backend`` is the one place a backend is chosen by name; the caller then only calls
``Backend.render``.
"""

from __future__ import annotations

from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, Protocol, Sequence, runtime_checkable

from ..dataset.layout import DatasetLayout
from ..progress import progress
from ..recipe.schema import Recipe

if TYPE_CHECKING:
    from .pipeline import RunContext


@dataclass(frozen=True)
class BackendSettings:
    """What a backend is started with."""

    recipe: Recipe
    base: Path
    """Folder the recipe's relative paths refer to."""
    layout: DatasetLayout
    """The dataset being written."""
    workers: int
    """Rendering processes (local: this one and ``workers - 1`` spawned; Ray: the CPUs of a local instance)."""
    threads: int | None
    """Render threads per process or task; None: local, the cores / workers; Ray, 1."""
    address: str | None = None
    """A running Ray cluster to join (Ray only); None starts a local instance."""
    n_sequences: int = 1
    """Sequences the run will render: with one, the local backend spawns no worker."""


@runtime_checkable
class Backend(Protocol):
    """A started backend (from ``open_backend``). Both backends keep the same contract:

    * **what**: ``render`` renders exactly ``indices``, handed out in the order given; the caller
      leaves out the sequences already committed, which is all that ``--resume`` needs. Sequence i
      depends only on (seed, i), so the dataset is the same whatever the backend, order or workers.
    * **commit**: each sequence is committed by one rename as it finishes (``DatasetLayout``), so an
      interrupted run keeps every finished sequence.
    * **failure**: on the first sequence that fails (for Ray, after its retries) no further sequence
      is started and the error is raised; committed sequences stay, and ``--resume`` continues.
    * **progress**: with ``show_progress``, one bar of frames done (``progress_bar``).
    """

    def render(self, ctx: RunContext, layout: DatasetLayout, indices: Sequence[int], frames_of: Callable[[int], int],
               show_progress: bool = True) -> list[dict[str, Any]]:
        """Render ``indices`` (``frames_of(i)``: frames of sequence i, for the bar); returns the meta
        rows (manifest rows) in completion order. ``ctx`` is this process's loaded run context."""
        ...


def _local(settings: BackendSettings) -> AbstractContextManager[Backend]:
    from .local import open_local

    return open_local(settings)


def _ray(settings: BackendSettings) -> AbstractContextManager[Backend]:
    from .ray_backend import open_ray

    return open_ray(settings)


BACKENDS: dict[str, Callable[[BackendSettings], AbstractContextManager[Backend]]] = {"local": _local, "ray": _ray}
"""Backend name (``--backend``) → the function that starts it."""


def open_backend(name: str, settings: BackendSettings) -> AbstractContextManager[Backend]:
    """Start backend ``name`` now, so that its workers load (rig, model, Mitsuba) while the caller
    checks the inputs; leaving the context stops what it started (on an error, without waiting for
    running sequences)."""
    return BACKENDS[name](settings)


@contextmanager
def progress_bar(total_frames: int, enabled: bool) -> Iterator[Callable[[int], None]]:
    """Yields ``advance(frames)``; frames done, rate and ETA (``augment.progress``) when ``enabled``."""
    done = 0
    with progress("rendering", total_frames, unit="frames", enabled=enabled) as shown:
        def advance(n: int) -> None:
            nonlocal done
            done += n
            shown.update(done)
        yield advance
