"""Ray backend: the same plan as the local backend, one Ray task per sequence.

Every task is idempotent: sequence i depends only on (seed, i), its folder is committed by one
rename, and a retried task whose sequence an earlier attempt already committed returns that
attempt's meta. So Ray's retries (a worker process killed, a node lost) give the same dataset as an
uninterrupted local run. On a cluster, the recipe's files (takes, HDRIs, checkpoint) and the output
folder must be on storage every node sees, and ``augment`` must be installed on every node.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable, Sequence

from ..dataset.layout import DatasetLayout
from ..errors import AugmentError

MAX_RETRIES = 3
"""Ray re-runs a task this many times after its worker process dies."""

_CONTEXTS: dict[tuple[str, str], Any] = {}


def _sequence_task(recipe_json: str, base: str, root: str, index: int, threads: int = 1,
                   env: dict[str, str] | None = None) -> dict[str, Any]:
    """Runs inside a Ray worker process: build (or reuse) the run context, render sequence ``index``.
    ``env``: the driver's Mitsuba variant choice (same machine only), set before drjit is imported."""
    import os

    os.environ.update(env or {})
    from ..recipe.schema import Recipe
    from .pipeline import RunContext, run_sequence

    layout = DatasetLayout(Path(root))
    if index in layout.committed():  # an earlier attempt committed it before its worker died
        return json.loads((layout.sequence_dir(index) / "meta.json").read_text())
    key = (recipe_json, base)
    if key not in _CONTEXTS:
        from ..render.mitsuba import set_render_threads

        set_render_threads(threads)  # a task reserves num_cpus=threads: render on that many threads
        _CONTEXTS.clear()
        _CONTEXTS[key] = RunContext.load(Recipe.model_validate_json(recipe_json), Path(base))
    return run_sequence(_CONTEXTS[key], index, layout)


def run_ray(ctx: Any, layout: DatasetLayout, indices: Sequence[int], workers: int, address: str | None,
            frames_of: Callable[[int], int], show_progress: bool = True, threads: int = 1) -> list[dict[str, Any]]:
    """Render ``indices`` as Ray tasks on the cluster at ``address`` (None: a local Ray instance
    with ``workers`` CPUs), each reserving and rendering on ``threads`` CPUs. Returns the meta rows
    in completion order; fails on the first task that fails after its retries."""
    try:
        import ray
    except ImportError as exc:
        raise AugmentError("--backend ray needs the optional package ray (pip install 'augment[ray]')") from exc
    from ..render.variant import child_env
    from .local import progress_bar

    started = not ray.is_initialized()
    if started:
        kwargs: dict[str, Any] = {"address": address} if address else {"num_cpus": workers}
        ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False, **kwargs)
    try:
        task = ray.remote(num_cpus=threads, max_retries=MAX_RETRIES)(_sequence_task)
        args = (ctx.recipe.model_dump_json(), str(ctx.base.resolve()), str(layout.root.resolve()))
        # a local instance shares this machine, so its workers can skip the variant probes
        env = None if address else child_env()
        pending = {task.remote(*args, i, threads, env): i for i in indices}
        rows: list[dict[str, Any]] = []
        with progress_bar(sum(frames_of(i) for i in indices), show_progress) as advance:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                i = pending.pop(done[0])
                try:
                    rows.append(ray.get(done[0]))
                except Exception:
                    for ref in pending:
                        ray.cancel(ref)
                    raise
                advance(frames_of(i))
        return rows
    finally:
        if started:
            ray.shutdown()
