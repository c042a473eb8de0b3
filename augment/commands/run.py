"""Handlers of ``augment validate`` and ``augment run``."""

from __future__ import annotations

import contextlib
import json as jsonlib
import time
from pathlib import Path
from typing import TYPE_CHECKING

from ..dataset.layout import DatasetLayout
from ..io.files import write_json, write_text
from ..errors import InputError
from ..io.paths import check_output_dir
from ..recipe.load import apply_overrides, dump_yaml, read_yaml, validate as validate_model
from ..recipe.schema import Recipe

if TYPE_CHECKING:
    from ..run.pipeline import RunContext


def load_recipe(recipe: str, set_values: list[str] | None) -> tuple[Recipe, str, Path]:
    """(validated recipe, the recipe text as given, folder its relative paths refer to), after the
    pre-flight of every input it names (``run.preflight``): nothing is written before this passes."""
    from ..run.preflight import preflight

    path = Path(recipe)
    data = apply_overrides(read_yaml(path, "recipe"), set_values or [])
    r, base = validate_model(Recipe, data, str(path)), path.resolve().parent
    try:
        preflight(r, base)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    return r, path.read_text(), base


def validate(recipe: str, set_values: list[str] | None = None, json: bool = False) -> int:
    r, _, _ = load_recipe(recipe, set_values)
    if json:
        print(jsonlib.dumps(r.model_dump(mode="json"), indent=2))
    else:
        print(f"{recipe}: valid — {r.sequences} sequence(s) of {r.name!r} on rig {r.rig!r}")
    return 0


def run(recipe: str, set_values: list[str] | None = None, out: str = "datasets_out", workers: int = 1,
        backend: str = "local", ray_address: str | None = None, resume: bool = False, dry_run: bool = False,
        no_progress: bool = False, threads: int | None = None) -> int:
    from ..run.plan import sequence_timing

    r, text, base = load_recipe(recipe, set_values)
    if workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    if threads is not None and threads < 1:
        raise InputError(f"--threads must be >= 1, got {threads}")
    if backend not in ("local", "ray"):
        raise InputError(f"--backend must be local or ray, got {backend!r}")
    if ray_address and backend != "ray":
        raise InputError("--ray-address needs --backend ray")
    if backend == "ray" and not ray_address and (threads or 1) > workers:
        raise InputError(f"--backend ray --workers {workers} --threads {threads}: each task asks for {threads} CPUs, "
                         f"and the local Ray instance has {workers} (--workers), so no task could ever start; "
                         f"use --workers {threads} or more, or --threads {workers} or fewer")
    layout = DatasetLayout(check_output_dir(out) / r.name)
    resolved = dump_yaml(r)
    if dry_run:
        return _dry_run(r, base)
    done = set(layout.committed())
    if done and not resume:
        raise InputError(f"{str(layout.root)!r} already holds {len(done)} sequence(s); pass --resume to finish "
                         "it, or choose another --out")
    from ..run.pipeline import check_resumable

    check_resumable(layout, resolved)
    todo = [i for i in range(r.sequences) if i not in done]
    from ..run.local import worker_pool

    local_workers = workers if backend == "local" and len(todo) > 1 else 1
    recipe_json, base_dir = r.model_dump_json(), str(base.resolve())
    # The workers (local or Ray) start loading now, alongside this process's own check of the inputs.
    with worker_pool(r, base, layout, local_workers, threads) as pool, \
            _ray_or_nothing(backend, recipe_json, base_dir, workers, ray_address, threads or 1) as session:
        ctx = _start_dataset(r, base, layout, text, resolved, resume, len(todo), workers, threads)
        frames_of = lambda i: sequence_timing(r, i)[1].shape[0]  # noqa: E731
        # Longest first: the workers then finish close together instead of one waiting out a long
        # last sequence. Any order gives the same dataset, since sequence i depends only on (seed, i).
        todo.sort(key=lambda i: (-frames_of(i), i))
        t0 = time.perf_counter()
        if backend == "ray":
            from ..run.ray_backend import run_ray

            rows = run_ray(session, recipe_json, base_dir, layout, todo, frames_of, show_progress=not no_progress)
        else:
            from ..run.local import run_local

            rows = run_local(ctx, layout, todo, pool, frames_of, show_progress=not no_progress, threads=threads)
    wall = time.perf_counter() - t0
    n_rows = layout.rebuild_manifest()
    _finish_dataset(r, layout)
    frames = sum(m["n_frames"] * len(m["cameras"]) for m in rows)
    rate = frames / wall * 3600 if wall > 0 else 0.0
    print(f"{r.name}: {n_rows} sequence(s) in {layout.root}; rendered {frames} frame(s) in {wall:.1f} s "
          f"({rate:.0f} frames/hour, {workers} worker(s), {backend} backend)")
    return 0


def _finish_dataset(r: Recipe, layout: DatasetLayout) -> None:
    """The dataset card, then the sha256 manifest of every file, written last (see dataset.checksums)."""
    from importlib import metadata

    from ..dataset.card import write_card
    from ..dataset.checksums import write_dataset_checksums

    try:
        version: str | None = metadata.version("augment")
    except metadata.PackageNotFoundError:
        version = None
    write_card(layout.root, r.model_dump(mode="json"), layout.read_manifest(), version)
    write_dataset_checksums(layout.root)


def _ray_or_nothing(backend: str, recipe_json: str, base: str, workers: int, address: str | None, threads: int):
    """``ray_backend.ray_session`` for the Ray backend, else a context that yields None."""
    if backend != "ray":
        return contextlib.nullcontext()
    from ..run.ray_backend import ray_session

    return ray_session(recipe_json, base, workers, address, threads)


def _start_dataset(r: Recipe, base: Path, layout: DatasetLayout, text: str, resolved: str, resume: bool,
                   n_todo: int, workers: int, threads: int | None) -> "RunContext":
    """Load the run context (bad rig, checkpoint or takes fail here, before anything is written),
    then clear partial sequences and write the recipe, seed and versions. Returns the context."""
    from ..render.variant import choose_variant
    from ..run.pipeline import RunContext, versions

    ctx = RunContext.load(r, base)
    removed = layout.remove_partial()
    layout.root.mkdir(parents=True, exist_ok=True)
    write_text(layout.root / "recipe.yaml", text)
    write_text(layout.root / "resolved.yaml", resolved)
    write_text(layout.root / "seed.txt", f"{r.seed}\n")
    write_json(layout.root / "versions.json", {**versions(), "mitsuba_variant": choose_variant(), "workers": workers,
                                               "render_threads_per_worker": threads})
    print(f"{r.name}: {n_todo} of {r.sequences} sequence(s) to render into {layout.root}"
          + (f" ({r.sequences - n_todo} kept, {removed} partial removed)" if resume else ""))
    return ctx


def _dry_run(r: Recipe, base: Path) -> int:
    """Plan every sequence (sampling only) and print what would be rendered; writes nothing."""
    from ..run.pipeline import RunContext, plan

    ctx = RunContext.load(r, base)
    total = 0
    for i in range(r.sequences):
        s = plan(ctx, i).summary()
        total += s["n_frames"]
        print(f"seq {i:6d}: {s['n_frames']:4d} frames @ {s['fps']:g} fps, performance {s['performance']['source']}"
              + (f" ({', '.join(s['performance']['takes'])})" if s["performance"]["takes"] else ""))
    print(f"{r.name}: {r.sequences} sequence(s), {total} frame(s) per camera; nothing written (--dry-run)")
    return 0
