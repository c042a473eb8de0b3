"""Motion applications of a trained model: sample, encode/decode, retarget, interpolate, extrapolate, retime.

Every function takes the model (or checkpoint latents) explicitly and is pure apart from running the
network without gradients; samplers take an explicit ``numpy.random.Generator``. Arrays in and out
are numpy: times in seconds from the sequence start (see ``motion.model`` for the time convention),
vertices in metres in rig space, codes float32 (D,) or (N, D).

Projection by optimisation (key-frames, gaps, denoising, blending) lives in ``edit_project``.
"""

from __future__ import annotations

from typing import Callable, Literal, Sequence

import numpy as np
import torch

from ... import portable
from ...errors import InputError
from ...rig.model import FaceRig
from ..training.latents import Gaussian
from ..network.model import MotionBase

IdentitySource = Literal["prior", "gaussian"]


# ---- times ---------------------------------------------------------------------------------------
def frame_times(n_frames: int, fps: float, start_s: float = 0.0) -> np.ndarray:
    """(T,) float32 times ``start_s + k / fps`` for k < n_frames."""
    if n_frames < 1 or not (np.isfinite(fps) and fps > 0):
        raise InputError(f"frame_times: need n_frames >= 1 and fps > 0, got {n_frames}, {fps}")
    return (start_s + np.arange(n_frames, dtype=np.float64) / fps).astype(np.float32)


def extrapolation_times(window_s: float, factor: float, fps: float) -> np.ndarray:
    """(T,) times covering ``factor`` × a ``window_s`` window at ``fps`` (extrapolation beyond training)."""
    if factor <= 0 or window_s <= 0:
        raise InputError(f"extrapolation_times: need window_s > 0 and factor > 0, got {window_s}, {factor}")
    return frame_times(int(round(window_s * factor * fps)) + 1, fps)


def retime_times(duration_s: float, fps: float, speed: float = 1.0,
                 warp: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(playback times (T,), source times (T,)): what to decode for a retimed playback at ``fps``.

    ``speed`` > 1 plays the source faster: the output lasts ``duration_s / speed`` and frame i shows
    source time ``speed * i / fps``. ``warp`` (optional, applied after ``speed``) maps normalised
    playback time u in [0, 1] to normalised source time in [0, 1]; it must be non-decreasing with
    warp(0) = 0 and warp(1) = 1 (e.g. ``lambda u: u ** 2`` for an ease-in).
    """
    if speed <= 0 or duration_s <= 0:
        raise InputError(f"retime: need speed > 0 and duration > 0, got {speed}, {duration_s}")
    out_s = duration_s / speed
    playback = frame_times(int(np.floor(out_s * fps + 1e-6)) + 1, fps)
    u = playback.astype(np.float64) / out_s
    if warp is not None:
        mapped = np.asarray(warp(u), dtype=np.float64)
        if mapped.shape != u.shape or not np.isfinite(mapped).all():
            raise InputError("retime: warp must map (T,) normalised times to (T,) finite values")
        if (np.diff(mapped) < -1e-9).any() or abs(mapped[0]) > 1e-6 or abs(mapped[-1] - u[-1]) > 1e-3:
            raise InputError("retime: warp must be non-decreasing with warp(0) = 0 and warp(1) = 1")
        u = mapped
    return playback, (u * duration_s).astype(np.float32)


def power_warp(power: float) -> Callable[[np.ndarray], np.ndarray]:
    """Time warp ``u ** power``: > 1 starts slow and ends fast, < 1 the opposite."""
    if power <= 0:
        raise InputError(f"retime: warp power must be > 0, got {power}")
    return lambda u: np.clip(u, 0.0, None) ** power


# ---- codes -----------------------------------------------------------------------------------------
def _tensor(x: np.ndarray, model: MotionBase) -> torch.Tensor:
    return torch.as_tensor(np.array(x, np.float32), device=model.space.canonical.device)  # a copy: inputs may be read-only views


@torch.no_grad()
def encode_identities(model: MotionBase, identity_weights: np.ndarray) -> np.ndarray:
    """(N, K) rig identity weights → (N, D) z_id through the identity encoder."""
    ident = _tensor(np.atleast_2d(identity_weights), model)
    if ident.shape[1] != model.space.identity_coeffs.shape[0]:
        raise InputError(f"identity weights have {ident.shape[1]} modes, the model's rig has "
                         f"{model.space.identity_coeffs.shape[0]}")
    coeffs = portable.exact_matmul(ident.double().cpu().numpy(), model.space.identity_coeffs.double().cpu().numpy())
    return model.encode_identity(_tensor(coeffs, model)).float().cpu().numpy()


@torch.no_grad()
def encode_performance(model: MotionBase, weights: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(T, E) blend weights at (T,) times in seconds → (D,) z_perf."""
    w = np.asarray(weights, np.float32)
    t = np.asarray(times, np.float32)
    n_expr = int(model.space.expression_coeffs.shape[0])
    if w.ndim != 2 or w.shape[1] != n_expr or t.shape != (w.shape[0],):
        raise InputError(f"encode_performance: need weights (T, {n_expr}) and times (T,), got {w.shape} and {t.shape}")
    times0 = t - t[0]  # the encoder reads positions relative to the first frame
    return model.encode_performance(_tensor(w, model)[None], _tensor(times0, model)[None])[0].float().cpu().numpy()


def sample_performance_codes(latents: dict[str, Gaussian] | None, rng: np.random.Generator, n: int,
                             temperature: float = 1.0) -> np.ndarray:
    """(n, D) z_perf drawn from the checkpoint's fitted Gaussian, spread scaled by ``temperature``."""
    if not latents or "z_perf" not in latents:
        raise InputError("sampling performances needs a checkpoint with fitted latents (latents.safetensors)")
    if temperature < 0:
        raise InputError(f"temperature must be >= 0, got {temperature}")
    return latents["z_perf"].sample(rng, n, temperature)


def sample_identity_codes(model: MotionBase, rng: np.random.Generator, n: int, source: IdentitySource = "prior",
                          temperature: float = 1.0, latents: dict[str, Gaussian] | None = None
                          ) -> tuple[np.ndarray, np.ndarray | None]:
    """(n, D) z_id and the (n, K) rig identity weights they encode (None for ``gaussian``).

    ``prior``: identity weights ~ N(0, temperature² I) from the rig prior through the identity
    encoder (the rest face is known exactly); ``gaussian``: the checkpoint's z_id Gaussian.
    """
    if source == "prior":
        k = int(model.space.identity_coeffs.shape[0])
        ident = (temperature * rng.standard_normal((n, k))).astype(np.float32)
        return encode_identities(model, ident), ident
    if source == "gaussian":
        if not latents or "z_id" not in latents:
            raise InputError("identity source 'gaussian' needs a checkpoint with fitted latents")
        return latents["z_id"].sample(rng, n, temperature), None
    raise InputError(f"identity source must be 'prior' or 'gaussian', got {source!r}")


# ---- decoding ----------------------------------------------------------------------------------------
@torch.no_grad()
def decode(model: MotionBase, z_id: np.ndarray, z_perf: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Codes (D,) and (D,) at (T,) times in seconds → (T, V, 3) float32 vertices in metres."""
    return decode_many(model, np.asarray(z_id)[None], np.asarray(z_perf)[None], np.asarray(times)[None])[0]


@torch.no_grad()
def decode_many(model: MotionBase, z_id: np.ndarray, z_perf: np.ndarray, times: np.ndarray, chunk: int = 4
                ) -> np.ndarray:
    """(N, D) identity and performance codes at (N, T) or (T,) times → (N, T, V, 3) vertices.

    Decoded ``chunk`` sequences at a time, so long batches do not hold every activation at once.
    """
    z_id, z_perf = np.atleast_2d(z_id), np.atleast_2d(z_perf)
    n = max(z_id.shape[0], z_perf.shape[0])
    z_id = np.broadcast_to(z_id, (n, z_id.shape[1]))
    z_perf = np.broadcast_to(z_perf, (n, z_perf.shape[1]))
    times = np.broadcast_to(np.asarray(times, np.float32), (n, np.shape(times)[-1]))
    if not np.isfinite(times).all():
        raise InputError("decode: times must be finite")
    out = []
    for s in range(0, n, chunk):
        v = model.decode(_tensor(z_id[s:s + chunk], model), _tensor(z_perf[s:s + chunk], model),
                         _tensor(times[s:s + chunk], model))
        out.append(v.float().cpu().numpy())
    return np.concatenate(out)


def rest_face(model: MotionBase, z_id: np.ndarray, window_s: float = 4.0, fps: float = 30.0) -> np.ndarray:
    """(V, 3) the identity's neutral face: an all-zero performance of one training window
    (``window_s`` at ``fps``) decoded over that window and averaged over its frames.

    Why a whole window: the performance encoder is trained on windows of 30-120 frames, and a
    two-frame zero performance is far outside that; its decode misses the true neutral by twice as
    much (mean 0.47 / 0.84 mm on 8 prior identities, built-in / ICT, against 0.21 / 0.41 mm), and
    the averaging removes the small wobble of a constant code's decode over t.
    """
    e = int(model.space.expression_coeffs.shape[0])
    times = frame_times(max(int(round(window_s * fps)) + 1, 2), fps)
    neutral = encode_performance(model, np.zeros((len(times), e), np.float32), times)
    return portable.mean_axis(decode(model, z_id, neutral, times), axis=0)


# ---- applications ------------------------------------------------------------------------------------
def retarget(model: MotionBase, weights: np.ndarray, times: np.ndarray, z_ids: np.ndarray) -> np.ndarray:
    """One captured performance (T, E) at (T,) times on each of (N, D) identities → (N, T, V, 3).

    The performance is encoded once; only z_id changes between the sequences.
    """
    z_perf = encode_performance(model, weights, times)
    return decode_many(model, z_ids, z_perf[None], np.asarray(times) - np.asarray(times)[0])


def interpolate_codes(z_a: np.ndarray, z_b: np.ndarray, alphas: Sequence[float]) -> np.ndarray:
    """(A, D) codes ``(1 - α) z_a + α z_b`` for each α."""
    a = np.asarray(alphas, np.float32)[:, None]
    return ((1 - a) * np.asarray(z_a, np.float32)[None] + a * np.asarray(z_b, np.float32)[None]).astype(np.float32)


def interpolate(model: MotionBase, take_a: tuple[np.ndarray, np.ndarray], take_b: tuple[np.ndarray, np.ndarray],
                alphas: Sequence[float], times: np.ndarray, z_id: np.ndarray) -> np.ndarray:
    """Code interpolation between two performances of any lengths → (A, T, V, 3) at ``times``.

    take_a, take_b: (weights (Ta, E), times (Ta,)) and (weights (Tb, E), times (Tb,)); each is
    encoded on its own (the encoder pools any length), then the codes are blended per α.
    """
    za = encode_performance(model, *take_a)
    zb = encode_performance(model, *take_b)
    return decode_many(model, np.asarray(z_id)[None], interpolate_codes(za, zb, alphas), times)


def expression_offset_range(rig: FaceRig, takes: Sequence, chunk: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex-coordinate (min, max) of the rig's expression offsets over every frame of ``takes``:
    (V, 3) each. The range decoded motion should stay in (offsets taken from the model's own neutral,
    ``rest_face``): what "no blow-up" means for extrapolation and sampling."""
    flat = rig.expression_basis.reshape(rig.n_expressions, -1)
    lo, hi = np.full(flat.shape[1], np.inf, np.float32), np.full(flat.shape[1], -np.inf, np.float32)
    for take in takes:
        for s in range(0, take.n_frames, chunk):
            off = take.weights[s:s + chunk] @ flat  # (chunk, V*3)
            lo, hi = np.minimum(lo, off.min(0)), np.maximum(hi, off.max(0))
    return lo.reshape(-1, 3), hi.reshape(-1, 3)


def range_excess(rest: np.ndarray, verts: np.ndarray, lo: np.ndarray, hi: np.ndarray, tolerance_m: float = 1e-3
                 ) -> tuple[float, float]:
    """(share of coordinates whose offset from ``rest`` (V, 3) leaves [lo - tol, hi + tol], largest excess
    in mm) of (..., V, 3) ``verts``; ``lo``/``hi`` from ``expression_offset_range``. Offsets are taken from
    the model's own neutral, so identity error does not count as leaving the range."""
    off = verts - rest
    excess = np.maximum(off - (hi + tolerance_m), 0) + np.maximum((lo - tolerance_m) - off, 0)
    return float((excess > 0).mean()), float(excess.max() * 1e3)


def extrapolate(model: MotionBase, z_id: np.ndarray, z_perf: np.ndarray, window_s: float, factor: float,
                fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Decode ``factor`` × the window length: (times (T,), vertices (T, V, 3))."""
    times = extrapolation_times(window_s, factor, fps)
    return times, decode(model, z_id, z_perf, times)


def retime(model: MotionBase, z_id: np.ndarray, z_perf: np.ndarray, duration_s: float, fps: float,
           speed: float = 1.0, warp: Callable[[np.ndarray], np.ndarray] | None = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Retimed playback through the continuous time input: (playback times, source times, (T, V, 3))."""
    playback, source = retime_times(duration_s, fps, speed, warp)
    return playback, source, decode(model, z_id, z_perf, source)
