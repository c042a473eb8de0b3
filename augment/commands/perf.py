"""Handlers of ``augment perf import``, ``augment perf info`` and ``augment fit``."""

from __future__ import annotations

import json as jsonlib
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..perf.performance import Performance, load_performances, save_performances
from .options import FitOptions, PerfImportOptions, PerfInfoOptions


def _rig(spec: str):
    from ..rig.resolve import resolve_rig

    return resolve_rig(spec)


def import_csv(opts: PerfImportOptions) -> int:
    """Import Live Link CSVs onto ``opts.rig`` at ``opts.fps`` and write them to one performance file."""
    from ..perf.livelink import import_take

    face_rig = _rig(opts.rig)
    perfs = [import_take(p, face_rig, opts.fps) for p in opts.csv]
    save_performances(perfs, opts.out)
    for p in perfs:
        print(f"{p.source}: {p.n_frames} frames, {p.duration:.2f} s at {p.fps:g} fps, "
              f"{p.clamped} values clamped, dropped {list(p.dropped)}")
    print(f"wrote {len(perfs)} take(s) to {opts.out}")
    return 0


def blink_count(perf: Performance) -> int | None:
    """Eye closures: rising crossings of 0.5 by the mean of left and right eyeBlink; None without them."""
    from ..rig.names import livelink_to_rig_name

    names = [n if n in ("eyeBlink_L", "eyeBlink_R") else livelink_to_rig_name(n) for n in perf.names]
    if "eyeBlink_L" not in names or "eyeBlink_R" not in names:
        return None
    blink = 0.5 * (perf.weights[:, names.index("eyeBlink_L")] + perf.weights[:, names.index("eyeBlink_R")])
    closed = blink >= 0.5
    return int(np.count_nonzero(closed[1:] & ~closed[:-1]))


def summarize(perf: Performance) -> dict[str, Any]:
    """Frames, duration, rate, per-channel min/max/mean, blink count, clamped and dropped channels."""
    w = perf.weights.astype(np.float64)
    return {
        "source": perf.source,
        "frames": perf.n_frames,
        "duration_s": round(perf.duration, 4),
        "fps": round(perf.fps, 4),
        "blinks": blink_count(perf),
        "clamped": perf.clamped,
        "out_of_range": int(np.count_nonzero((w < 0) | (w > 1))),  # nonzero only for raw (unclamped) takes
        "skipped_rows": perf.skipped_rows,
        "dropped_channels": list(perf.dropped),
        "absent_channels": list(perf.absent),
        "rig_fingerprint": perf.rig_fingerprint,
        "head_rotation": perf.head_rotation is not None,
        "eye_rotation": perf.eye_rotation is not None,
        "channels": {n: {"min": round(float(w[:, i].min()), 4), "max": round(float(w[:, i].max()), 4),
                         "mean": round(float(w[:, i].mean()), 4)} for i, n in enumerate(perf.names)},
    }


def _load_any(file: str, rig: str | None) -> list[Performance]:
    if file.lower().endswith(".csv"):
        from ..perf.livelink import map_to_rig, read_live_link_csv

        perf = read_live_link_csv(file)
        return [map_to_rig(perf, _rig(rig)) if rig else perf]
    if rig:
        raise InputError("--rig applies to a Live Link CSV only; a performance file is already mapped")
    return load_performances(file)


def info(opts: PerfInfoOptions) -> int:
    """Print a summary of every take in a performance file (or of one Live Link CSV)."""
    summaries = [summarize(p) for p in _load_any(opts.file, opts.rig)]
    if opts.json:
        print(jsonlib.dumps({"file": opts.file, "takes": summaries}, indent=2))
        return 0
    for s in summaries:
        print(f"{s['source']}: {s['frames']} frames, {s['duration_s']:.2f} s, {s['fps']:g} fps, "
              f"{s['blinks']} blinks, {s['clamped']} clamped, {s['out_of_range']} outside [0, 1], "
              f"{s['skipped_rows']} rows skipped")
        if s["dropped_channels"]:
            print(f"  dropped channels: {', '.join(s['dropped_channels'])}")
        if s["absent_channels"]:
            print(f"  absent channels (zero): {', '.join(s['absent_channels'])}")
        print(f"  {'channel':<20} {'min':>7} {'max':>7} {'mean':>7}")
        for name, c in s["channels"].items():
            print(f"  {name:<20} {c['min']:7.3f} {c['max']:7.3f} {c['mean']:7.3f}")
    return 0


def fit(opts: FitOptions) -> int:
    """Fit blend weights to a mesh sequence and write them as a performance; report the error in mm.

    With ``--rig`` the sequence is fitted onto that rig: on its mean face, or with ``--neutral-frame``
    on the identity fitted to that expression-neutral frame first. With ``--extremes``
    per-actor blend shapes are built from the chosen frames first (frame 0 is the neutral) and
    written to ``--rig-out`` as an actor-basis ``.npz`` when asked.
    """
    from ..perf import fit as fitlib
    from ..perf.meshseq import read_mesh_sequence

    meshes, rig, extremes, rig_out, neutral_frame = opts.meshes, opts.rig, opts.extremes, opts.rig_out, opts.neutral_frame
    if rig is not None and extremes is not None:
        raise InputError("give either --rig or --extremes, not both")
    if neutral_frame is not None and rig is None:
        raise InputError("--neutral-frame applies with --rig (with --extremes frame 0 is the neutral)")
    vertices, triangles = read_mesh_sequence(meshes, opts.units, with_triangles=True)
    if rig is not None:  # a native rig, or blend shapes an earlier --extremes run wrote with --rig-out
        basis = fitlib.load_actor_basis(rig) if fitlib.is_actor_basis(rig) else _rig(rig)
    elif extremes is not None:
        try:
            chosen = jsonlib.loads(Path(extremes).read_text())
        except (OSError, jsonlib.JSONDecodeError) as exc:
            raise InputError(f"--extremes {extremes!r}: expected a JSON file {{shape name: frame index}} ({exc})") from exc
        if not isinstance(chosen, dict):
            raise InputError(f"--extremes {extremes!r}: expected a JSON object {{shape name: frame index}}")
        basis = fitlib.build_blendshapes_from_extremes(vertices, chosen, neutral_frame=0,
                                                       name=Path(meshes).stem, triangles=triangles)
        if rig_out:
            fitlib.save_actor_basis(basis, rig_out)
    else:
        raise InputError("augment fit needs --rig (a rig to fit) or --extremes (build blend shapes first)")
    weights, report = fitlib.fit_weights(basis, vertices, smooth=opts.smooth, neutral_frame=neutral_frame)
    perf = fitlib.weights_to_performance(weights, basis, opts.fps, source=Path(meshes).stem)
    save_performances([perf], opts.out)
    if opts.json:
        d = report.as_dict()
        d.pop("frame_mean_error_mm")
        print(jsonlib.dumps({"out": opts.out, "rig": basis.name, **d}, indent=2, default=str))
    else:
        print(f"fitted {perf.n_frames} frames onto {basis.name!r}: error mean {report.mean_error_mm:.4f} mm, "
              f"max {report.max_error_mm:.4f} mm; {report.seconds_per_frame * 1e3:.2f} ms/frame; wrote {opts.out}")
    return 0
