"""Shared plumbing of ``augment animate`` (see ``animate``): context, take loading, sequence writing.

Every command writes, per output sequence, a folder ``OUT/<sequence>/`` with ``sequence.npz``
(``vertices`` (T, V, 3) metres, ``times`` (T,) seconds, ``z_id``, ``z_perf`` and ``weights`` (T, E)
where the sequence has source blend weights), per-frame meshes ``meshes/frame_00000.ply`` (or
``.obj``), and on request ``preview.mp4``/``preview.gif`` and ``vertex_<v>.png``; plus
``OUT/animate.json`` listing what was written. Inputs are checked before anything is written.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import InputError
from ..perf.performance import Performance
from ..rig.model import FaceRig
from .options_animate import AnimateOptions


@dataclasses.dataclass
class Context:
    """What every animate command shares: rig, checkpoint, output settings, seeded generator."""

    rig: FaceRig
    checkpoint: Any
    out: Path
    fps: float
    rng: np.random.Generator
    mesh_format: str
    preview: str | None
    plot_vertex: str | None


@dataclasses.dataclass
class OutputSequence:
    """One output sequence before it is written."""

    name: str
    times: np.ndarray  # (T,)
    vertices: np.ndarray  # (T, V, 3)
    z_id: np.ndarray | None = None
    z_perf: np.ndarray | None = None  # (D,), or (S, D) with one code per segment
    weights: np.ndarray | None = None  # (T, E)
    inputs: list[tuple[str, np.ndarray, np.ndarray]] = dataclasses.field(default_factory=list)
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)
    segment_start_s: np.ndarray | None = None  # (S,) when the sequence is decoded in segments


def open_context(opts: AnimateOptions) -> Context:
    """Rig, checkpoint and seeded generator of the options every animate command shares (checked first)."""
    import torch

    from ..rig.resolve import resolve_rig
    from ..motion.training.checkpoint import load_checkpoint, resolve_checkpoint
    from .animate_preview import vertex_index

    face_rig = resolve_rig(opts.rig)
    if opts.plot_vertex is not None:
        vertex_index(face_rig, opts.plot_vertex)  # fail before any work
    if not (np.isfinite(opts.fps) and opts.fps > 0):
        raise InputError(f"--fps must be positive, got {opts.fps}")
    torch.set_num_threads(max(1, min(torch.get_num_threads(), 4)))
    ckpt = load_checkpoint(resolve_checkpoint(opts.checkpoint), face_rig)
    return Context(face_rig, ckpt, Path(opts.out), float(opts.fps), np.random.default_rng(opts.seed), opts.mesh_format,
                   opts.preview, opts.plot_vertex)


def parse_frames(spec: str, n_frames: int, what: str = "--frames") -> tuple[int, int]:
    """``a:b`` (b exclusive; empty b = the end) → (start, length) inside ``n_frames``."""
    try:
        a_text, b_text = spec.split(":")
        a = int(a_text or 0)
        b = int(b_text) if b_text else n_frames
    except ValueError:
        raise InputError(f"{what} {spec!r}: expected start:stop frame indices, e.g. 0:120") from None
    if not 0 <= a < b <= n_frames or b - a < 2:
        raise InputError(f"{what} {spec!r}: need 0 <= start < stop <= {n_frames} and at least 2 frames")
    return a, b - a


def load_take(path: str, rig: FaceRig, fps: float, frames: str, what: str = "--take") -> Performance:
    """A window of a Live Link CSV or a performance ``.npz`` (its first take), on ``rig`` at ``fps``."""
    from ..perf.livelink import import_take, map_to_rig
    from ..perf.performance import load_performances

    p = Path(path)
    if not p.is_file():
        raise InputError(f"{what} {path!r} does not exist")
    if p.suffix.lower() == ".csv":
        take = import_take(p, rig, fps)
    elif p.suffix == ".npz":
        perf = load_performances(p)[0]
        if perf.rig_fingerprint not in (None, rig.fingerprint()):
            raise InputError(f"{what} {path!r} was made for another rig ({perf.rig_fingerprint}), not {rig.name!r}")
        take = map_to_rig(perf.resample(fps), rig)
    else:
        raise InputError(f"{what} {path!r}: expected a Live Link .csv or a performance .npz")
    start, length = parse_frames(frames, take.n_frames, f"{what} frames")
    return take.window(start, length)


def take_identity(ctx: Context, mean_face: bool) -> np.ndarray:
    """(K,) identity weights of the actor a take is shown on: the mean face or a prior draw."""
    k = ctx.rig.n_identity
    return np.zeros(k, np.float32) if mean_face else ctx.rng.standard_normal(k).astype(np.float32)


# ---- writing -------------------------------------------------------------------------------------
def write_sequence(ctx: Context, seq: OutputSequence) -> dict[str, Any]:
    """Write one sequence's NPZ, meshes, preview and plot; returns its summary."""
    from ..io.files import write_npz
    from ..io.mesh import obj_face_text, write_obj, write_ply
    from ..rig.model import PART_NAMES
    from ..rig.obj import polygon_parts

    folder = ctx.out / seq.name
    arrays = {"vertices": seq.vertices.astype(np.float32), "times": seq.times.astype(np.float32)}
    for key in ("z_id", "z_perf", "weights", "segment_start_s"):
        if getattr(seq, key) is not None:
            arrays[key] = np.asarray(getattr(seq, key), np.float32)
    write_npz(folder / "sequence.npz", **arrays)
    files = ["sequence.npz"]
    if ctx.mesh_format != "none":
        # Both formats load with the rig's vertex count and order (trimesh.load(..., process=False)).
        rig = ctx.rig
        faces = None if ctx.mesh_format == "ply" else obj_face_text(
            rig.polygon_offsets, rig.polygon_vertices, [PART_NAMES[p] for p in polygon_parts(rig)])
        for i, v in enumerate(seq.vertices):
            name = f"meshes/frame_{i:05d}.{ctx.mesh_format}"
            if faces is None:
                write_ply(folder / name, v, rig.triangles)
            else:
                write_obj(folder / name, v, faces)
        files.append(f"meshes/ ({len(seq.vertices)} {ctx.mesh_format})")
    if ctx.preview is not None:
        from .animate_preview import write_preview

        write_preview(folder / f"preview.{ctx.preview}", ctx.rig, seq.vertices, 1.0 / _frame_step(seq.times))
        files.append(f"preview.{ctx.preview}")
    if ctx.plot_vertex is not None:
        from .animate_preview import plot_vertex, vertex_index

        v = vertex_index(ctx.rig, ctx.plot_vertex)
        plot_vertex(folder / f"vertex_{v}.png", seq.times, seq.vertices, v, str(ctx.plot_vertex), seq.inputs)
        files.append(f"vertex_{v}.png")
    speed = np.linalg.norm(np.diff(seq.vertices, axis=0), axis=-1).mean() * 1e3 if len(seq.vertices) > 1 else 0.0
    return {"name": seq.name, "folder": str(folder), "frames": int(len(seq.times)),
            "duration_s": float(seq.times[-1] - seq.times[0]), "mean_speed_mm_per_frame": float(speed),
            "files": files, **seq.extra}


def _frame_step(times: np.ndarray) -> float:
    return float(np.median(np.diff(times))) if len(times) > 1 else 1.0 / 30


def finish(ctx: Context, command: str, sequences: Sequence[OutputSequence], json_out: bool, **info: Any) -> int:
    """Write every sequence and ``animate.json``; print a summary."""
    from ..io.files import write_json

    written = [write_sequence(ctx, s) for s in sequences]
    summary = {"command": command, "checkpoint": str(ctx.checkpoint.folder), "step": ctx.checkpoint.step,
               "rig": ctx.rig.name, "out": str(ctx.out), **info, "sequences": written}
    write_json(ctx.out / "animate.json", summary)
    if json_out:
        print(json.dumps(summary, indent=2, default=float))
    else:
        for s in written:
            extra = "".join(f", {k} {v:.3g}" if isinstance(v, float) else f", {k} {v}"
                            for k, v in s.items() if k not in ("name", "folder", "frames", "duration_s", "files",
                                                               "mean_speed_mm_per_frame"))
            print(f"{s['folder']}: {s['frames']} frames, {s['duration_s']:.2f} s, "
                  f"{s['mean_speed_mm_per_frame']:.3f} mm/frame{extra}")
    return 0
