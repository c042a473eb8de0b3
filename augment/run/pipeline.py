"""One sequence end to end: sample → decode → build scene → render → write.

``RunContext`` holds what every sequence of a run shares (rig, motion model, takes); it is built
once per worker process. ``run_sequence`` is the whole life of sequence i and commits it atomically.
"""

from __future__ import annotations

import os
import platform
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from ..dataset.layout import DatasetLayout
from ..dataset.sequence import SequenceWriter
from ..errors import InputError
from ..perf.performance import Performance
from ..recipe.schema import Recipe
from ..rig.model import FaceRig
from ..sampling.segments import check_overlap
from ..sampling.seeds import sequence_rng
from ..scene.assets.body import dress_scene
from ..scene.assets.skin import texels_for
from .blink_layer import check_eyelids
from .plan import SequencePlan, load_takes, plan_sequence
from .scene_build import build_scene, resolve_hdris, scene_renderer, wear_accessories


RELEASE_EVERY = 8
"""Sequences between releases of drjit's kernel cache in one process (bounds memory growth)."""


@dataclass
class RunContext:
    """Shared, read-only state of a run (one per worker process)."""

    recipe: Recipe
    rig: FaceRig
    checkpoint: Any
    """``augment.motion.training.checkpoint.Checkpoint`` (model in eval mode, latents); None for ``decoder: rig``."""
    takes: list[Performance]
    hdris: list[str]
    base: Path
    """Folder that relative paths in the recipe are relative to (the recipe's folder)."""
    timings: dict[str, float] = field(default_factory=dict)
    sequences_done: int = 0
    """Sequences this process has rendered (drjit's caches are released every ``RELEASE_EVERY``)."""

    @classmethod
    def load(cls, recipe: Recipe, base: Path) -> "RunContext":
        import torch

        from ..motion.training.checkpoint import load_checkpoint, resolve_checkpoint
        from ..rig.resolve import resolve_rig

        torch.set_num_threads(1)  # one worker per core; torch's own threads would oversubscribe
        rig = resolve_rig(recipe.rig, base)
        ckpt = None
        if recipe.decoder == "model":
            folder = resolve_checkpoint(recipe.checkpoint or rig.name, base)
            ckpt = load_checkpoint(folder, rig)
            check_overlap(recipe.performance.chain_overlap_s, ckpt.window_s, "performance.chain_overlap_s")
            if recipe.performance.blinks:
                check_eyelids(rig)
        takes = load_takes(recipe, rig, base) if recipe.performance.takes else []
        return cls(recipe, rig, ckpt, takes, resolve_hdris(recipe.scene.hdri, base), base)


def plan(ctx: RunContext, index: int) -> SequencePlan:
    ckpt = ctx.checkpoint
    return plan_sequence(ctx.recipe, index, ctx.rig, ctx.takes, ckpt.latents if ckpt else None,
                         ckpt.window_s if ckpt else None)


def run_sequence(ctx: RunContext, index: int, layout: DatasetLayout) -> dict[str, Any]:
    """Plan, decode, render and write sequence ``index``; returns its meta (the manifest row)."""
    from ..render.labels import CLASS_NAMES
    from ..render.mitsuba import release_caches
    from .decode import decode_plan, evaluate_plan

    t0 = time.perf_counter()
    recipe, rig = ctx.recipe, ctx.rig
    seq = plan(ctx, index)
    t_plan = time.perf_counter()
    decoded = decode_plan(seq, rig, ctx.checkpoint) if ctx.checkpoint else evaluate_plan(seq, rig)
    t_decode = time.perf_counter()
    scene, scene_params = build_scene(recipe.scene, recipe.render, ctx.hdris, sequence_rng(recipe.seed, index, "scene"))
    scene, scene_params = wear_accessories(scene, scene_params, recipe.scene, rig, decoded.rest,
                                           sequence_rng(recipe.seed, index, "accessories"))
    scene, body = dress_scene(scene, rig, decoded.rest, recipe.scene.ranges.body, sequence_rng(recipe.seed, index, "body"))
    if body is not None:
        scene_params = {**scene_params, "body": body}
    texels = recipe.render.skin_texels or texels_for(max(max(c.width, c.height) for c in scene.cameras))
    scene_params = {**scene_params, "skin_texels": texels}
    renderer = scene_renderer(rig, scene, sequence_rng(recipe.seed, index, "materials"), rest_vertices=decoded.rest,
                              skin_texels=texels, dense_landmarks=recipe.output.dense_landmarks)
    t_build = time.perf_counter()
    out = recipe.output
    with layout.sequence_writer(index) as folder:
        writer = SequenceWriter(folder, out.images, out.geometry, out.labels)
        stages = _render_frames(renderer, writer, seq, decoded)
        t_render = time.perf_counter()
        meta = seq.summary()
        meta["scene"] = {**scene_params, "metered_ev": renderer.metered_ev} if renderer.metered_ev else scene_params
        meta["performance"]["weights"] = decoded.weight_layer
        meta["performance"]["eye_rotation"] = decoded.eye_rotation
        meta["rig"] = {"name": rig.name, "fingerprint": rig.fingerprint()}
        meta["cameras"] = [c.name for c in scene.cameras]
        meta["rendered_by"] = {"host": platform.node(), "pid": os.getpid()}  # which worker, for a failing sequence
        # where the time went (seconds): decode is the motion model or the rig; upload the vertices
        # and Mitsuba's acceleration rebuild; rgb the path tracing; labels the exact label pass;
        # post compositing, sRGB and OIDN; write the frame files
        meta["timing_s"] = {"plan": t_plan - t0, "decode": t_decode - t_plan, "scene_build": t_build - t_decode,
                            "render_and_write": t_render - t_build, **stages}
        writer.finish(meta, {
            "vertices": decoded.vertices, "times": seq.times, "head_pose": seq.head_pose,
            "identity_weights": seq.identity_weights, "z_id": decoded.z_id, "z_perf": decoded.z_perf,
            "segment_start_s": np.asarray(seq.performance.segment_starts) if decoded.z_perf is not None else None,
            "weights": decoded.weights, "rest": decoded.rest, "rest_landmark_centre": renderer.anchor,
            **_dense_definition(renderer.dense),
        }, rig.triangles, CLASS_NAMES)
    del renderer
    ctx.sequences_done += 1
    if ctx.sequences_done % RELEASE_EVERY == 0:
        release_caches()
    return meta


def _dense_definition(dense: Any) -> dict[str, np.ndarray]:
    """geometry.npz's record of the dense points (``render.landmarks_dense.DenseLandmarks`` or None)."""
    if dense is None:
        return {}
    return {"dense_landmarks_triangle": dense.triangle, "dense_landmarks_barycentric": dense.barycentric}


def _render_frames(renderer: Any, writer: SequenceWriter, seq: SequencePlan, decoded: Any) -> dict[str, float]:
    """Render and write every frame; returns the seconds spent per stage, summed over frames."""
    render_stages = ("upload", "rgb", "labels", "post")  # keys of FaceRenderer.timings
    stages = dict.fromkeys(render_stages + ("write",), 0.0)
    for f in range(seq.n_frames):
        prev = (decoded.vertices[f - 1], seq.head_pose[f - 1]) if f > 0 else (None, None)
        frame = renderer.render_frame(decoded.vertices[f], seq.head_pose[f], frame_index=f,
                                      prev_vertices=prev[0], prev_pose=prev[1])
        t_write = time.perf_counter()
        writer.add_frame(f, float(seq.times[f]), frame)
        stages["write"] += time.perf_counter() - t_write
        for key in render_stages:
            stages[key] += renderer.timings[key]
    return stages


def versions() -> dict[str, Any]:
    """Package and dependency versions and the machine, written next to every dataset."""
    pkgs = {}
    for name in ("augment", "numpy", "scipy", "torch", "mitsuba", "drjit", "trimesh", "OpenImageIO", "pydantic",
                 "PyYAML", "safetensors"):
        try:
            pkgs[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pkgs[name] = None
    return {"packages": pkgs, "python": platform.python_version(), "machine": platform.machine(),
            "system": platform.platform(), "processor": platform.processor()}


def check_resumable(layout: DatasetLayout, resolved_yaml: str) -> None:
    """``--resume`` only continues a dataset made from the same resolved recipe, or grows one whose
    recipe differs only in a larger ``sequences`` (sequence i depends on (seed, i) alone, so the
    first N are the same either way). A folder with no committed sequence holds nothing to keep, so
    any recipe may start there."""
    import yaml

    old_file = layout.root / "resolved.yaml"
    done = layout.committed()
    if not old_file.is_file() or not done or old_file.read_text() == resolved_yaml:
        return
    old, new = yaml.safe_load(old_file.read_text()), yaml.safe_load(resolved_yaml)
    rest = lambda d: {k: v for k, v in d.items() if k != "sequences"}  # noqa: E731
    if isinstance(old, dict) and rest(old) == rest(new):
        if new["sequences"] >= max(old.get("sequences", 0), max(done) + 1):
            return
        raise InputError(f"{str(layout.root)!r} holds {old.get('sequences')} sequence(s) of this recipe; "
                         f"sequences may grow, not shrink (got {new['sequences']}); use --overwrite to start again")
    raise InputError(f"{str(layout.root)!r} was made from a different recipe (resolved.yaml differs in more than "
                     "sequences); use --overwrite to replace it, another --out, or a new recipe name")


def check_replaceable(layout: DatasetLayout) -> None:
    """``--overwrite`` removes only a dataset (a folder with resolved.yaml or committed sequences), or
    an empty folder; anything else at that path is refused."""
    root = layout.root
    if root.exists() and not root.is_dir():
        raise InputError(f"--overwrite: {str(root)!r} is a file, not a dataset; not removed")
    if root.is_dir() and any(root.iterdir()) and not ((root / "resolved.yaml").is_file() or layout.committed()):
        raise InputError(f"--overwrite: {str(root)!r} is not a dataset (no resolved.yaml, no sequence); not removed")


def remove_dataset(layout: DatasetLayout) -> int:
    """Remove the dataset at ``layout.root`` (checked by ``check_replaceable``): first renamed to a
    hidden sibling, so that the name never shows half a dataset, then deleted. Returns how many
    sequences it held."""
    import shutil

    check_replaceable(layout)
    n = len(layout.committed())
    trash = layout.root.with_name(f".{layout.root.name}.replaced-{os.getpid()}")
    os.replace(layout.root, trash)
    shutil.rmtree(trash)
    return n
