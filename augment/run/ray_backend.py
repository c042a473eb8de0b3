"""Ray backend: the same plan as the local backend, one Ray task per sequence.

Every task is idempotent: sequence i depends only on (seed, i), its folder is committed by one
rename, and a retried task whose sequence an earlier attempt already committed returns that
attempt's meta. So Ray's retries (a worker process killed, a node lost) give the same dataset as an
uninterrupted local run. On a cluster, the recipe's files (takes, HDRIs, checkpoint) and the output
folder must be on storage every node sees, and ``augment`` must be installed on every node.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence

from ..dataset.layout import DatasetLayout
from ..errors import AugmentError
from .backend import BackendSettings, progress_bar

if TYPE_CHECKING:
    from .pipeline import RunContext

MAX_RETRIES = 3
"""Ray re-runs a task this many times after its worker process dies."""
FEASIBLE_CHECK_S = 5.0
"""While waiting for tasks, how often the driver checks that some node can still take one."""

_CONTEXTS: dict[tuple[str, str], Any] = {}


def _context(recipe_json: str, base: str, threads: int) -> Any:
    """This worker's run context, loaded once per (recipe, base)."""
    key = (recipe_json, base)
    if key not in _CONTEXTS:
        from ..recipe.schema import Recipe
        from ..render.mitsuba import set_render_threads
        from .pipeline import RunContext

        set_render_threads(threads)  # a task reserves num_cpus=threads: render on that many threads
        _CONTEXTS.clear()
        _CONTEXTS[key] = RunContext.load(Recipe.model_validate_json(recipe_json), Path(base))
    return _CONTEXTS[key]


def _warm_task(recipe_json: str, base: str, threads: int = 1, env: dict[str, str] | None = None) -> bool:
    """Runs inside a Ray worker process while the driver checks the inputs: import torch and Mitsuba
    and load the context, so the first sequence starts at once. Any failure here is left to the
    driver's own check to report (with its message); the sequence task then loads again."""
    import os

    os.environ.update(env or {})
    try:
        _context(recipe_json, base, threads)
    except Exception:  # noqa: BLE001 - reported by the driver, which loads the same inputs
        return False
    return True


def _sequence_task(recipe_json: str, base: str, root: str, index: int, threads: int = 1,
                   env: dict[str, str] | None = None) -> dict[str, Any]:
    """Runs inside a Ray worker process: build (or reuse) the run context, render sequence ``index``.
    ``env``: the driver's Mitsuba variant choice (same machine only), set before drjit is imported."""
    import os

    os.environ.update(env or {})
    from .pipeline import run_sequence

    layout = DatasetLayout(Path(root))
    if index in layout.committed():  # an earlier attempt committed it before its worker died
        return json.loads((layout.sequence_dir(index) / "meta.json").read_text())
    return run_sequence(_context(recipe_json, base, threads), index, layout)


@dataclass(frozen=True)
class RaySession:
    """A connected Ray (``ray_session``) and how its tasks are made."""

    task: Any
    """The remote sequence task (``_sequence_task``, reserving ``threads`` CPUs, retried)."""
    env: dict[str, str] | None
    """The driver's Mitsuba variant choice for a local instance; None on a cluster."""
    threads: int
    """CPUs each task reserves and renders on."""


@contextmanager
def ray_session(recipe_json: str, base: str, workers: int, address: str | None, threads: int = 1
                ) -> Iterator[RaySession]:
    """Start a local Ray instance with ``workers`` CPUs (or join the cluster at ``address``) now, and
    when the instance is on this machine alone (started here, or a ``ray start`` here) have each task
    slot load the run context, so that both overlap the driver's own check of the inputs (as
    ``local.worker_pool`` does). Shuts down what it started."""
    try:
        import ray
    except ImportError as exc:
        raise AugmentError("--backend ray needs the optional package ray (pip install 'augment[ray]')") from exc
    from ..render.variant import child_env

    started = not ray.is_initialized()
    if started:
        # "local": a new instance even where one is running already (ray.init() would join that one)
        kwargs: dict[str, Any] = {"address": address} if address else {"address": "local", "num_cpus": workers}
        ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False, **kwargs)
    try:
        check_feasible(ray.nodes(), threads)
        here = not address or _only_this_machine(ray)
        # workers on this machine can skip the variant probes; a cluster's nodes choose their own
        env = child_env() if here else None
        if here:  # a cluster's other nodes load on their first task
            slots = workers if not address else int(ray.cluster_resources().get("CPU", 0))
            warm = ray.remote(num_cpus=threads, max_retries=0)(_warm_task)
            for _ in range(max(1, slots // threads)):
                warm.remote(recipe_json, base, threads, env)
        yield RaySession(ray.remote(num_cpus=threads, max_retries=MAX_RETRIES)(_sequence_task), env, threads)
    finally:
        if started:
            ray.shutdown()


@dataclass(frozen=True)
class RayBackend:
    """The Ray ``backend.Backend``: the tasks of ``session``, each loading its own run context from the
    recipe (the driver's ``ctx`` is not shipped)."""

    session: RaySession
    recipe_json: str
    base: str

    def render(self, ctx: RunContext, layout: DatasetLayout, indices: Sequence[int], frames_of: Callable[[int], int],
               show_progress: bool = True) -> list[dict[str, Any]]:
        return run_ray(self.session, self.recipe_json, self.base, layout, indices, frames_of, show_progress)


@contextmanager
def open_ray(settings: BackendSettings) -> Iterator[RayBackend]:
    """The Ray backend: a session (``ray_session``) started now, on ``settings.threads`` (default 1)
    CPUs per task."""
    recipe_json, base = settings.recipe.model_dump_json(), str(settings.base.resolve())
    with ray_session(recipe_json, base, settings.workers, settings.address, settings.threads or 1) as session:
        yield RayBackend(session, recipe_json, base)


def check_feasible(nodes: list[dict[str, Any]], threads: int) -> None:
    """AugmentError unless some live node (``ray.nodes()``) has ``threads`` CPUs for one task; Ray
    itself would queue such a task as infeasible and wait for ever, without a word."""
    alive = [n for n in nodes if n.get("Alive")]
    cpus = [float(n.get("Resources", {}).get("CPU", 0.0)) for n in alive]
    if not cpus or max(cpus) < threads:
        largest = f"{max(cpus):g}" if cpus else "none"
        raise AugmentError(f"no Ray node can take a task: each asks for {threads} CPU(s) (--threads {threads}), and "
                           f"the largest of the {len(alive)} live node(s) has {largest} CPU(s) "
                           f"(cluster total {sum(cpus):g}); lower --threads or add a node with {threads} CPUs")


def _only_this_machine(ray: Any) -> bool:
    """Whether the joined Ray cluster is one node, this machine (e.g. a ``ray start --head`` here)."""
    nodes = [n for n in ray.nodes() if n.get("Alive")]
    return len(nodes) == 1 and nodes[0].get("NodeManagerAddress") == ray.util.get_node_ip_address()


def run_ray(session: RaySession, recipe_json: str, base: str, layout: DatasetLayout, indices: Sequence[int],
            frames_of: Callable[[int], int], show_progress: bool = True) -> list[dict[str, Any]]:
    """Render ``indices`` as tasks of ``session`` (from ``ray_session``). Returns the meta rows in
    completion order; fails on the first task that fails after its retries."""
    import ray

    args = (recipe_json, base, str(layout.root.resolve()))
    pending = {session.task.remote(*args, i, session.threads, session.env): i for i in indices}
    rows: list[dict[str, Any]] = []
    with progress_bar(sum(frames_of(i) for i in indices), show_progress) as advance:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=FEASIBLE_CHECK_S)
            if not done:  # nodes may have left since the start: fail rather than wait for ever
                try:
                    check_feasible(ray.nodes(), session.threads)
                except AugmentError:
                    for ref in pending:
                        ray.cancel(ref)
                    raise
                continue
            i = pending.pop(done[0])
            try:
                rows.append(ray.get(done[0]))
            except Exception:
                for ref in pending:
                    ray.cancel(ref)
                raise
            advance(frames_of(i))
    return rows
