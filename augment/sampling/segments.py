"""Time layout of sequences longer than the motion model's training window (pure numpy).

The motion model is trained on windows of at most ``window_s`` seconds (the checkpoint's longest
training window, 4 s by default). Asked for times past that, one code extrapolates: what it holds
past its own window is the model's guess. The shipped checkpoints were fine-tuned with windows at
random start times (γ(t) seen up to 16 s), so a 4× extrapolation stays mostly in range (1.3 % of
ICT's coordinates leave the range of the training meshes, against 18 % before), but it moves more
slowly than the window it came from (``benchmarks/motion/motion_applications.py``). A longer sequence is
therefore made of ``S`` segments of
``window_s`` seconds, evenly spaced and overlapping by at least ``overlap_s``; each is decoded from
its own performance code at times local to the segment (``augment.motion.apps.chain``), and consecutive
segments are cross-faded with a smoothstep over ``overlap_s`` in the middle of their overlap. A
sequence that fits one window is one segment.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError


def check_overlap(overlap_s: float, window_s: float, name: str = "chain") -> None:
    """InputError naming ``name`` unless 0 <= overlap <= window / 3: longer cross-fades could overlap
    each other (see ``blend_weights``)."""
    if not (window_s > 0 and 0 <= overlap_s <= window_s / 3):
        raise InputError(f"{name}: need window_s > 0 and 0 <= overlap_s <= window_s / 3 (a third of the training "
                         f"window), got overlap {overlap_s:g} s, window {window_s:g} s")


def segment_starts(duration_s: float, window_s: float, overlap_s: float, fps: float | None = None) -> np.ndarray:
    """(S,) float64 start times of full windows covering [0, duration_s], evenly spaced, consecutive
    ones overlapping by at least ``overlap_s``; S = 1 (start 0) when the sequence fits one window.

    With ``fps`` (frames at k / fps, ``duration_s`` the last frame's time) every start is a frame
    time, so each segment begins on a frame at local time 0, as training windows do; the spacing is
    planned two frames tighter so that rounding keeps every overlap.
    """
    check_overlap(overlap_s, window_s)
    if duration_s <= window_s:
        return np.zeros(1)
    margin = 0.0 if fps is None else 2.0 / fps
    stride = window_s - overlap_s - margin
    if stride <= 0:
        raise InputError(f"chain: {fps} fps is too coarse for a {window_s} s window with {overlap_s} s overlap")
    n = 1 + math.ceil((duration_s - window_s) / stride - 1e-9)
    starts = np.linspace(0.0, duration_s - window_s, n)
    if fps is not None:
        frame = np.round(starts * fps)
        frame[-1] = math.ceil((duration_s - window_s) * fps - 1e-6)  # the last window still reaches the end
        starts = frame / fps
    return starts


def blend_weights(times: np.ndarray, starts: np.ndarray, window_s: float, overlap_s: float) -> np.ndarray:
    """(S, T) non-negative weights summing to 1 over segments at every time.

    Segments k-1 and k cross-fade by a smoothstep over ``overlap_s`` centred in the middle of their
    overlap; elsewhere one segment has weight 1. With the spacing of ``segment_starts`` (stride at most
    window - overlap, overlap at most a third of the window) the cross-fades are disjoint and each
    segment's support lies inside its own window, so every decoded time is in the trained range.
    The blend is C¹ in time.
    """
    t = np.asarray(times, np.float64)
    st = np.asarray(starts, np.float64)
    ramp = max(overlap_s, 1e-6)
    centres = (st[1:] + st[:-1] + window_s) / 2  # (S-1,) middles of the overlaps
    x = np.clip((t[None] - centres[:, None]) / ramp + 0.5, 0.0, 1.0)
    rise = np.concatenate([np.ones((1, t.size)), x * x * (3 - 2 * x), np.zeros((1, t.size))])  # (S+1, T)
    return rise[:-1] * (1 - rise[1:])


def segment_frames(times: np.ndarray, starts: np.ndarray, window_s: float) -> list[np.ndarray]:
    """Indices of the frames inside each segment [start, start + window_s] (with round-off slack)."""
    t = np.asarray(times, np.float64)
    eps = 1e-6 * max(1.0, window_s)
    return [np.flatnonzero((t >= s - eps) & (t <= s + window_s + eps)) for s in starts]
