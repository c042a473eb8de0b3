"""Handlers of ``augment animate sample|retarget|interpolate|extrapolate|retime|inpaint|denoise``.

Each takes its options object (``options_animate``) and returns an exit code; the outputs are
described in ``edit_output``. Takes are shown on a prior identity drawn with ``--seed`` (or the
mean face with ``--mean-face``), so every input has a ground-truth rig evaluation to plot against.
Decodes go through ``Checkpoint.inference`` (portable: the same bits on every CPU); the projection
commands (``inpaint``, ``denoise``) optimise through the torch model.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..sampling.segments import check_overlap, segment_starts
from ..motion.apps import edit
from ..motion.apps.chain import decode_segments
from .animate_output import OutputSequence, finish, load_take, open_context, take_identity
from .options_animate import (DenoiseOptions, ExtrapolateOptions, InpaintOptions, InterpolateOptions, ProjectOptions,
                              RetargetOptions, RetimeOptions, SampleOptions)


def _code_take(ctx, take, mean_face: bool):
    """(identity weights (K,), z_id (D,), z_perf (D,), times (T,), rig truth (T, V, 3)) of a take window."""
    ident = take_identity(ctx, mean_face)
    model = ctx.checkpoint.inference
    times = take.times.astype(np.float32)
    z_id = edit.encode_identities(model, ident[None])[0]
    z_perf = edit.encode_performance(model, take.weights, times)
    return ident, z_id, z_perf, times, ctx.rig.evaluate(ident, take.weights)


def sample(opts: SampleOptions) -> int:
    """Random performances from the z_perf Gaussian on sampled identities. Longer than the model's
    training window, each is made of segments with codes of their own, cross-faded over ``overlap``
    seconds (``motion.chain``; ``extrapolate`` decodes one code past the window instead)."""
    count, seconds, temperature, identity, overlap = opts.count, opts.seconds, opts.temperature, opts.identity, opts.overlap
    if count < 1 or seconds <= 0:
        raise InputError(f"--count must be >= 1 and --seconds > 0, got {count}, {seconds}")
    ctx = open_context(opts)
    model, window = ctx.checkpoint.inference, ctx.checkpoint.window_s
    check_overlap(overlap, window, "--overlap")
    times = edit.frame_times(int(round(seconds * ctx.fps)) + 1, ctx.fps)
    starts = segment_starts(float(times[-1]), window, overlap, ctx.fps)
    z_perf = edit.sample_performance_codes(ctx.checkpoint.latents, ctx.rng, count * len(starts), temperature)
    z_perf = z_perf.reshape(count, len(starts), -1)
    z_id, _ = edit.sample_identity_codes(model, ctx.rng, count, identity, 1.0, ctx.checkpoint.latents)
    seqs = []
    for i in range(count):
        verts = decode_segments(model, z_id[i], z_perf[i], times, starts, window, overlap)
        one = len(starts) == 1
        seqs.append(OutputSequence(f"sample_{i:03d}", times, verts, z_id[i], z_perf[i, 0] if one else z_perf[i],
                                   segment_start_s=None if one else starts))
    return finish(ctx, "sample", seqs, opts.json, temperature=temperature, identity=identity, segments=len(starts))


def retarget(opts: RetargetOptions) -> int:
    """One take on its own identity and on ``identities`` other prior identities (same z_perf)."""
    identities = opts.identities
    if identities < 1:
        raise InputError(f"--identities must be >= 1, got {identities}")
    ctx = open_context(opts)
    perf = load_take(opts.take, ctx.rig, ctx.fps, opts.frames)
    _, z_id, z_perf, times, truth = _code_take(ctx, perf, opts.mean_face)
    others, _ = edit.sample_identity_codes(ctx.checkpoint.inference, ctx.rng, identities, "prior")
    z_ids = np.concatenate([z_id[None], others])
    verts = edit.retarget(ctx.checkpoint.inference, perf.weights, times, z_ids)
    names = ["source"] + [f"identity_{i:03d}" for i in range(identities)]
    seqs = [OutputSequence(n, times, verts[i], z_ids[i], z_perf, perf.weights, [("input (rig)", times, truth)])
            for i, n in enumerate(names)]
    return finish(ctx, "retarget", seqs, opts.json, take=opts.take)


def interpolate(opts: InterpolateOptions) -> int:
    """Code interpolation between two takes (any lengths) for each α in ``alphas``."""
    alphas = opts.alphas
    try:
        alpha_values = [float(a) for a in alphas.split(",")]
    except ValueError:
        raise InputError(f"--alphas {alphas!r}: expected comma-separated numbers, e.g. 0,0.5,1") from None
    ctx = open_context(opts)
    a = load_take(opts.take_a, ctx.rig, ctx.fps, opts.frames_a, "--take-a")
    b = load_take(opts.take_b, ctx.rig, ctx.fps, opts.frames_b, "--take-b")
    duration = opts.seconds if opts.seconds is not None else max(a.duration, b.duration)
    if duration <= 0:
        raise InputError(f"--seconds must be > 0, got {duration}")
    ident = take_identity(ctx, opts.mean_face)
    model = ctx.checkpoint.inference
    z_id = edit.encode_identities(model, ident[None])[0]
    times = edit.frame_times(int(round(duration * ctx.fps)) + 1, ctx.fps)
    verts = edit.interpolate(model, (a.weights, a.times), (b.weights, b.times), alpha_values, times, z_id)
    za, zb = (edit.encode_performance(model, p.weights, p.times) for p in (a, b))
    codes = edit.interpolate_codes(za, zb, alpha_values)
    seqs = [OutputSequence(f"alpha_{al:.2f}", times, verts[i], z_id, codes[i], extra={"alpha": al})
            for i, al in enumerate(alpha_values)]
    return finish(ctx, "interpolate", seqs, opts.json, take_a=opts.take_a, take_b=opts.take_b)


def extrapolate(opts: ExtrapolateOptions) -> int:
    """Decode ``factor`` × the take window's length from its code."""
    ctx, factor = open_context(opts), opts.factor
    perf = load_take(opts.take, ctx.rig, ctx.fps, opts.frames)
    _, z_id, z_perf, times, truth = _code_take(ctx, perf, opts.mean_face)
    out_times, verts = edit.extrapolate(ctx.checkpoint.inference, z_id, z_perf, perf.duration, factor, ctx.fps)
    seq = OutputSequence(f"extrapolate_x{factor:g}", out_times, verts, z_id, z_perf,
                         inputs=[("input (rig)", times, truth)], extra={"factor": factor})
    return finish(ctx, "extrapolate", [seq], opts.json, take=opts.take)


def retime(opts: RetimeOptions) -> int:
    """Speed up / slow down (``speed``) and optionally warp (``u ** warp_power``) a take through time."""
    ctx, speed, warp_power = open_context(opts), opts.speed, opts.warp_power
    perf = load_take(opts.take, ctx.rig, ctx.fps, opts.frames)
    _, z_id, z_perf, times, truth = _code_take(ctx, perf, opts.mean_face)
    warp = edit.power_warp(warp_power) if warp_power is not None else None
    playback, source, verts = edit.retime(ctx.checkpoint.inference, z_id, z_perf, perf.duration, ctx.fps, speed, warp)
    weights = np.stack([np.interp(source, perf.times, perf.weights[:, j]) for j in range(perf.weights.shape[1])], 1)
    # Inputs are drawn at the playback time at which the retimed output shows them.
    inv = np.interp(times, source, playback) if np.all(np.diff(source) > 0) else times / speed
    seq = OutputSequence("retimed", playback, verts, z_id, z_perf, weights, [("input (rig)", inv, truth)],
                         extra={"speed": speed, "warp_power": warp_power})
    return finish(ctx, "retime", [seq], opts.json, take=opts.take)


# ---- projection commands ---------------------------------------------------------------------------
def _read_observation(path: str, rig, fps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``--input`` NPZ: (vertices (T, V, 3) with NaN where missing, times, frame mask, vertex mask)."""
    from pathlib import Path

    p = Path(path)
    if not p.is_file():
        raise InputError(f"--input {path!r} does not exist")
    try:
        with np.load(p, allow_pickle=False) as z:
            verts = np.asarray(z["vertices"], np.float32)
            times = np.asarray(z["times"], np.float32) if "times" in z.files else None
    except KeyError:
        raise InputError(f"--input {path!r}: no 'vertices' array (T, V, 3)") from None
    except (ValueError, OSError, EOFError) as exc:
        raise InputError(f"--input {path!r} is not a readable .npz ({exc})") from exc
    if verts.ndim != 3 or verts.shape[1:] != (rig.n_vertices, 3) or len(verts) < 2:
        raise InputError(f"--input {path!r}: vertices must be (T >= 2, {rig.n_vertices}, 3), got {verts.shape}")
    times = edit.frame_times(len(verts), fps) if times is None else times
    if times.shape != (len(verts),) or not (np.diff(times) > 0).all():
        raise InputError(f"--input {path!r}: times must be ({len(verts)},) and increasing")
    finite = np.isfinite(verts).all(-1)  # (T, V)
    frame_mask = finite.any(1)
    vertex_mask = finite[frame_mask].all(0)
    if not vertex_mask.any():
        raise InputError(f"--input {path!r}: no vertex is observed in every observed frame")
    return verts, times - times[0], frame_mask, vertex_mask


def _projection_config(opts: ProjectOptions):
    from ..motion.apps.edit_project import ProjectionConfig

    if opts.steps < 0 or opts.prior_weight < 0:
        raise InputError(f"--steps and --prior-weight must be >= 0, got {opts.steps}, {opts.prior_weight}")
    return ProjectionConfig(steps=opts.steps, prior_weight=opts.prior_weight, optimise_time_shift=opts.time_shift)


def _face_error_mm(rig, a: np.ndarray, b: np.ndarray, frames: np.ndarray) -> float:
    face = rig.face_region()
    return float(np.linalg.norm(a[frames][:, face] - b[frames][:, face], axis=-1).mean() * 1e3)


def _inpaint_masks(n_frames: int, rig, opts: InpaintOptions) -> tuple[np.ndarray, np.ndarray]:
    """(frame mask (T,), vertex mask (V,)) of ``--keyframes-every``, ``--gap`` and ``--hide-part``."""
    from ..rig.model import PART_ID
    from ..motion.apps.edit_project import gap_mask, keyframe_mask

    every = opts.keyframes_every
    frame_mask = keyframe_mask(n_frames, every) if every else np.ones(n_frames, bool)
    for g in opts.gap or []:
        try:
            start, length = (int(x) for x in g.split(":"))
        except ValueError:
            raise InputError(f"--gap {g!r}: expected START:LENGTH frames, e.g. 50:20") from None
        frame_mask &= gap_mask(n_frames, start, length)
    vertex_mask = np.ones(rig.n_vertices, bool)
    for part in opts.hide_part or []:
        if part not in PART_ID:
            raise InputError(f"--hide-part {part!r}: expected one of {sorted(PART_ID)}")
        vertex_mask[rig.part_vertices(part)] = False
    return frame_mask, vertex_mask


def _take_observation(ctx, opts: InpaintOptions) -> dict[str, Any]:
    """Target, masks and ground truth of ``inpaint --take`` (with ``--blend-with``: two takes stacked)."""
    from ..motion.apps.edit_project import blend_target

    perf = load_take(opts.take, ctx.rig, ctx.fps, opts.frames)
    ident = take_identity(ctx, opts.mean_face)
    truth, weights = ctx.rig.evaluate(ident, perf.weights), perf.weights
    frame_mask = np.ones(len(truth), bool)
    real_truth = True
    if opts.blend_with is not None:
        second = load_take(opts.blend_with, ctx.rig, ctx.fps, opts.blend_frames, "--blend-with")
        truth, frame_mask = blend_target(truth, ctx.rig.evaluate(ident, second.weights), opts.transition)
        weights, _ = blend_target(perf.weights, second.weights, opts.transition)
        real_truth = False  # the transition has no ground truth
    observed_frames, vertex_mask = _inpaint_masks(len(truth), ctx.rig, opts)
    frame_mask = frame_mask & observed_frames
    target = truth.copy()
    target[~frame_mask] = np.nan
    target[:, ~vertex_mask] = np.nan
    return {"target": target, "times": edit.frame_times(len(truth), ctx.fps), "frame_mask": frame_mask,
            "vertex_mask": vertex_mask, "identity": ident, "truth": truth if real_truth else None, "weights": weights}


def inpaint(opts: InpaintOptions) -> int:
    """Key-frame in-betweening, gap / region completion and blending by projection onto the model."""
    from ..motion.apps.edit_project import linear_fill, project

    if (opts.take is None) == (opts.input is None):
        raise InputError("inpaint: give exactly one of --take and --input")
    config = _projection_config(opts)
    ctx = open_context(opts)
    if opts.input is not None:
        target, times, frame_mask, vertex_mask = _read_observation(opts.input, ctx.rig, ctx.fps)
        ident, truth, weights = None, None, None
    else:
        obs = _take_observation(ctx, opts)
        target, times, frame_mask, vertex_mask = obs["target"], obs["times"], obs["frame_mask"], obs["vertex_mask"]
        ident, truth, weights = obs["identity"], obs["truth"], obs["weights"]
    res = project(ctx.checkpoint.model, ctx.rig, target, times, frame_mask, vertex_mask, ctx.checkpoint.latents,
                  config, identity_weights=ident)
    out = res.vertices
    if opts.exact_keys and vertex_mask.all():
        out = out + linear_fill(np.nan_to_num(target - out), times, frame_mask)
    linear = linear_fill(np.nan_to_num(target), times, frame_mask)
    observed = np.where(frame_mask[:, None, None] & vertex_mask[None, :, None], target, np.nan)
    extra = {"observed_frames": int(frame_mask.sum()), "observed_vertices": int(vertex_mask.sum()),
             "observed_rms_mm": res.observed_rms_mm, "time_shift_s": res.time_shift_s}
    if truth is not None and (~frame_mask).any():
        extra["error_mm"] = _face_error_mm(ctx.rig, out, truth, ~frame_mask)
        if vertex_mask.all():  # the linear baseline has nothing to offer where whole regions are missing
            extra["linear_error_mm"] = _face_error_mm(ctx.rig, linear, truth, ~frame_mask)
    shown = [("observed", times, observed)] + ([("ground truth", times, truth)] if truth is not None else [])
    seqs = [OutputSequence("inpainted", times, out, res.z_id, res.z_perf, weights, shown, extra=extra)]
    if vertex_mask.all():
        seqs.append(OutputSequence("linear", times, linear, weights=weights, inputs=[("observed", times, observed)]))
    return finish(ctx, "inpaint", seqs, opts.json, steps=opts.steps)


def denoise(opts: DenoiseOptions) -> int:
    """Project a noisy sequence (``--input``, or a take with added noise) onto the model."""
    from ..motion.apps.edit_project import project

    noise_mm, noise_weights = opts.noise_mm, opts.noise_weights
    if (opts.take is None) == (opts.input is None):
        raise InputError("denoise: give exactly one of --take and --input")
    if noise_mm < 0 or noise_weights < 0:
        raise InputError(f"--noise-mm and --noise-weights must be >= 0, got {noise_mm}, {noise_weights}")
    config = _projection_config(opts)
    ctx = open_context(opts)
    ident, truth, weights = None, None, None
    if opts.input is not None:
        noisy, times, frame_mask, vertex_mask = _read_observation(opts.input, ctx.rig, ctx.fps)
    else:
        perf = load_take(opts.take, ctx.rig, ctx.fps, opts.frames)
        ident = take_identity(ctx, opts.mean_face)
        truth, weights = ctx.rig.evaluate(ident, perf.weights), perf.weights
        noisy_w = np.clip(perf.weights + noise_weights * ctx.rng.standard_normal(perf.weights.shape), 0, 1)
        noisy = ctx.rig.evaluate(ident, noisy_w) + noise_mm * 1e-3 * ctx.rng.standard_normal(truth.shape)
        noisy = noisy.astype(np.float32)
        times, frame_mask, vertex_mask = edit.frame_times(len(truth), ctx.fps), None, None
    res = project(ctx.checkpoint.model, ctx.rig, noisy, times, frame_mask, vertex_mask, ctx.checkpoint.latents,
                  config, identity_weights=ident)
    extra = {"observed_rms_mm": res.observed_rms_mm, "time_shift_s": res.time_shift_s}
    if truth is not None:
        every = np.ones(len(truth), bool)
        extra["error_before_mm"] = _face_error_mm(ctx.rig, noisy, truth, every)
        extra["error_after_mm"] = _face_error_mm(ctx.rig, res.vertices, truth, every)
    shown = [("noisy input", times, noisy)] + ([("ground truth", times, truth)] if truth is not None else [])
    seq = OutputSequence("denoised", times, res.vertices, res.z_id, res.z_perf, weights, shown, extra=extra)
    return finish(ctx, "denoise", [seq], opts.json, steps=opts.steps, noise_mm=noise_mm, noise_weights=noise_weights)
