"""Decoding sequences longer than the trained window as cross-faded segments.

The layout (segment starts, blend weights) is ``augment.sampling.segments``; see there for why.
"""

from __future__ import annotations

import numpy as np

from ...errors import InputError
from ...sampling.segments import blend_weights, segment_frames
from .edit import decode, encode_performance
from ..network.model import MotionBase


def decode_segments(model: MotionBase, z_id: np.ndarray, z_perfs: np.ndarray, times: np.ndarray, starts: np.ndarray,
                    window_s: float, overlap_s: float) -> np.ndarray:
    """Codes (D,) and (S, D) at (T,) times with ``segment_starts`` → (T, V, 3) float32 vertices.

    Segment k is decoded at ``times - starts[k]`` over all frames of its window (the decoder attends
    across frames, so a frame's decode depends on the window it is decoded in: a training-like,
    contiguous window), then the segments are blended with ``blend_weights``. One segment is
    exactly ``edit.decode`` of its code.
    """
    z_perfs = np.atleast_2d(np.asarray(z_perfs, np.float32))
    if z_perfs.shape[0] != len(starts):
        raise InputError(f"chain: {z_perfs.shape[0]} performance codes for {len(starts)} segments")
    t = np.asarray(times, np.float64)
    if len(starts) == 1:
        return decode(model, z_id, z_perfs[0], (t - starts[0]).astype(np.float32))
    weights = blend_weights(t, starts, window_s, overlap_s)
    out = None
    for k, frames in enumerate(segment_frames(t, starts, window_s)):
        verts = decode(model, z_id, z_perfs[k], (t[frames] - starts[k]).astype(np.float32))
        if out is None:
            out = np.zeros((t.shape[0],) + verts.shape[1:], np.float32)
        out[frames] += weights[k, frames, None, None].astype(np.float32) * verts
    return out


def segment_codes(model: MotionBase, weights: np.ndarray, times: np.ndarray, starts: np.ndarray,
                  window_s: float) -> np.ndarray:
    """(S, D) performance codes of a take's (T, E) weights at (T,) times, each segment's frames
    encoded on their own at segment-local times (one segment: the code of the whole window)."""
    t = np.asarray(times, np.float64)
    return np.stack([encode_performance(model, np.asarray(weights)[f], (t[f] - s).astype(np.float32))
                     for s, f in zip(starts, segment_frames(t, starts, window_s))])
