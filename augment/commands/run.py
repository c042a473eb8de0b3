"""Handlers of ``augment validate`` and ``augment run``."""

from __future__ import annotations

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
from ..run.backend import BACKENDS, BackendSettings, open_backend
from .options_dataset import RunOptions, ValidateOptions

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


def validate(opts: ValidateOptions) -> int:
    r, _, _ = load_recipe(opts.recipe, opts.set_values)
    if opts.json:
        print(jsonlib.dumps(r.model_dump(mode="json"), indent=2))
    else:
        print(f"{opts.recipe}: valid — {r.sequences} sequence(s) of {r.name!r} on rig {r.rig!r}")
    return 0


def run(opts: RunOptions) -> int:
    from ..run.plan import sequence_timing

    r, text, base = load_recipe(opts.recipe, opts.set_values)
    _check_options(opts)
    workers, threads, backend, resume, overwrite = opts.workers, opts.threads, opts.backend, opts.resume, opts.overwrite
    layout = DatasetLayout(check_output_dir(opts.out) / r.name)
    resolved = dump_yaml(r)
    if opts.dry_run:
        return _dry_run(r, base)
    done = _kept_sequences(layout, resolved, resume, overwrite)
    todo = [i for i in range(r.sequences) if i not in done]
    settings = BackendSettings(r, base, layout, workers, threads, opts.ray_address, len(todo))
    # The workers (local or Ray) start loading now, alongside this process's own check of the inputs.
    with open_backend(backend, settings) as renderer:
        ctx = _start_dataset(r, base, layout, text, resolved, resume, len(todo), workers, threads, overwrite)
        frames_of = lambda i: sequence_timing(r, i)[1].shape[0]  # noqa: E731
        # Longest first: the workers then finish close together instead of one waiting out a long
        # last sequence. Any order gives the same dataset, since sequence i depends only on (seed, i).
        todo.sort(key=lambda i: (-frames_of(i), i))
        t0 = time.perf_counter()
        rows = renderer.render(ctx, layout, todo, frames_of, show_progress=not opts.no_progress)
    wall = time.perf_counter() - t0
    n_rows = layout.rebuild_manifest()
    _finish_dataset(r, layout)
    frames = sum(m["n_frames"] * len(m["cameras"]) for m in rows)
    rate = frames / wall * 3600 if wall > 0 else 0.0
    print(f"{r.name}: {n_rows} sequence(s) in {layout.root}; rendered {frames} frame(s) in {wall:.1f} s "
          f"({rate:.0f} frames/hour, {workers} worker(s), {backend} backend)")
    return 0


def _check_options(opts: RunOptions) -> None:
    workers, threads, backend, ray_address = opts.workers, opts.threads, opts.backend, opts.ray_address
    if workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    if threads is not None and threads < 1:
        raise InputError(f"--threads must be >= 1, got {threads}")
    if backend not in BACKENDS:
        raise InputError(f"--backend must be {' or '.join(BACKENDS)}, got {backend!r}")
    if ray_address and backend != "ray":
        raise InputError("--ray-address needs --backend ray")
    if backend == "ray" and not ray_address and (threads or 1) > workers:
        raise InputError(f"--backend ray --workers {workers} --threads {threads}: each task asks for {threads} CPUs, "
                         f"and the local Ray instance has {workers} (--workers), so no task could ever start; "
                         f"use --workers {threads} or more, or --threads {workers} or fewer")
    if opts.resume and opts.overwrite:
        raise InputError("--resume keeps a dataset and --overwrite replaces it: pass one of them")


def _kept_sequences(layout: DatasetLayout, resolved: str, resume: bool, overwrite: bool) -> set[int]:
    """The committed sequences this run keeps: none with --overwrite (the old dataset is replaced once
    the inputs are loaded, in ``_start_dataset``), those of the same recipe with --resume."""
    from ..run.pipeline import check_replaceable, check_resumable

    if overwrite:
        check_replaceable(layout)
        return set()
    done = set(layout.committed())
    if done and not resume:
        raise InputError(f"{str(layout.root)!r} already holds {len(done)} sequence(s); pass --resume to finish "
                         "it (or to grow it: --resume --set sequences=N), --overwrite to replace it, or choose "
                         "another --out")
    check_resumable(layout, resolved)
    return done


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


def _start_dataset(r: Recipe, base: Path, layout: DatasetLayout, text: str, resolved: str, resume: bool,
                   n_todo: int, workers: int, threads: int | None, overwrite: bool = False) -> "RunContext":
    """Load the run context (bad rig, checkpoint or takes fail here, before anything is written),
    then remove the dataset it replaces (--overwrite), clear partial sequences and write the recipe,
    seed and versions. Returns the context."""
    from ..render.variant import choose_variant
    from ..run.pipeline import RunContext, remove_dataset, versions

    ctx = RunContext.load(r, base)
    if overwrite and layout.root.exists():
        n_old = remove_dataset(layout)
        print(f"{r.name}: replaced the dataset in {layout.root} ({n_old} sequence(s)) (--overwrite)")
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


DRY_RUN_IN_FULL = 20
"""Sequences ``--dry-run`` plans in full (identity, motion, head pose) and prints one by one."""


def _dry_run(r: Recipe, base: Path) -> int:
    """Print what would be rendered; writes nothing. The first ``DRY_RUN_IN_FULL`` sequences are
    planned in full; every sequence's length and motion source (the first draws of its own
    generators, microseconds each) are counted, and a take source is checked against the longest
    sequence, which is what a full plan of every sequence would refuse."""
    from collections import Counter

    from ..run.pipeline import RunContext, plan
    from ..run.plan import motion_source, sequence_timing

    ctx = RunContext.load(r, base)
    for i in range(min(r.sequences, DRY_RUN_IN_FULL)):
        s = plan(ctx, i).summary()
        print(f"seq {i:6d}: {s['n_frames']:4d} frames @ {s['fps']:g} fps, performance {s['performance']['source']}"
              + (f" ({', '.join(s['performance']['takes'])})" if s["performance"]["takes"] else ""))
    total, longest, sources = 0, 0.0, Counter()
    for i in range(r.sequences):
        times = sequence_timing(r, i)[1]
        total, longest = total + times.shape[0], max(longest, float(times[-1]))
        sources[motion_source(r, i)] += 1
    if ctx.takes and set(sources) - {"sample"}:
        have = max(t.duration for t in ctx.takes)
        if have < longest:
            raise InputError(f"performance.takes: no take lasts {longest:.2f} s, the longest sequence (longest take "
                             f"{have:.2f} s); shorten timing.duration_s")
    if r.sequences > DRY_RUN_IN_FULL:
        print(f"... and {r.sequences - DRY_RUN_IN_FULL} more (length and source counted below)")
    mix = ", ".join(f"{n} {k}" for k, n in sorted(sources.items()))
    print(f"{r.name}: {r.sequences} sequence(s) ({mix}), {total} frame(s) per camera, longest {longest:.2f} s; "
          "nothing written (--dry-run)")
    return 0
