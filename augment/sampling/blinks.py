"""Blinks: a renewal process with real blink shapes, and the measurement of blinks in a weight curve.

The motion model blinks too rarely and too slowly (issue 25: 3.7 blinks per minute sampled against
14.6 in the real takes, blink acceleration 12x too low), so generated motion gets its blinks from
here. ``BlinkStatistics`` holds what was measured on the real takes by ``blink_events`` (made by
``scripts/fit_blink_statistics.py`` into ``augment/assets/blink_statistics.json``): the inter-blink
intervals and each blink's (closing, hold, opening, peak). ``sample_blinks`` draws a stationary
renewal process of those intervals (a smoothed bootstrap) and gives each blink the shape of a real
one, drawn whole so durations and peak keep their correlation.

A blink's closure rises from 0 to 1 as a raised cosine over ``rise_s``, holds, and falls back over
``fall_s``; between its 10 % and 90 % levels a raised cosine spends ``COSINE_10_90`` of its length,
which converts the measured 10-90 % durations into the curve's. Pure numpy with explicit Generators;
the only transcendental is ``portable.cos``/``exp``, so the curve is the same bits on every CPU.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import portable
from ..errors import InputError
from ..io.files import read_format_json

STATISTICS_FILE = Path(__file__).resolve().parents[1] / "assets" / "blink_statistics.json"
BLINK_FORMAT = "augment-blink-statistics"
COSINE_10_90 = 0.5903344358
"""Share of a raised cosine's rise spent between its 10 % and 90 % levels ((acos(-0.8) - acos(0.8)) / π)."""
COSINE_90_100 = 0.2048327821
"""Share of a raised cosine's rise spent between its 90 % and 100 % levels (acos(0.8) / π)."""
MIN_PEAK = 0.8
"""Lowest eyeBlink weight a generated blink reaches: a real blink closes the eye, while the capture's
own peaks (median 0.81, a tenth below 0.55) under-report it."""
INTERVAL_JITTER = 0.15
"""σ of the log-normal factor on each bootstrapped interval (smooths the empirical distribution)."""


@dataclass(frozen=True, eq=False)
class BlinkStatistics:
    """Real blinks, as measured by ``blink_events`` on the takes named in ``sources``."""

    intervals_s: np.ndarray
    """(N,) seconds between successive blink onsets inside one take."""
    shapes: np.ndarray
    """(M, 4) per blink: closing 10-90 % (s), time above 90 % (s), opening 90-10 % (s), peak value."""
    minutes: float
    """Length of the takes the blinks were counted in."""
    sources: tuple[str, ...]
    """Takes measured (and how they were made: the JSON's ``made_by``)."""
    rate_scale: float = 1.0
    """Interval divisor that makes ``blink_events`` count the real rate in a long draw (blinks that
    begin while the last one reopens are counted as one, as they are in the takes)."""

    @property
    def blinks_per_min(self) -> float:
        return float(self.shapes.shape[0] / self.minutes)


def load_blink_statistics(path: Path | str = STATISTICS_FILE) -> BlinkStatistics:
    """The fitted statistics from ``path`` (the shipped file by default)."""
    path = Path(path)
    data = read_format_json(path, BLINK_FORMAT, "blink statistics")
    shapes = np.asarray(data["shapes"], np.float64)
    intervals = np.asarray(data["intervals_s"], np.float64)
    if shapes.ndim != 2 or shapes.shape[1] != 4 or not len(intervals) or (shapes[:, :3] < 0).any():
        raise InputError(f"{str(path)!r}: shapes must be (M, 4) non-negative and intervals non-empty")
    scale = float(data.get("rate_scale", 1.0))
    if not scale > 0:
        raise InputError(f"{str(path)!r}: rate_scale must be > 0, got {scale}")
    return BlinkStatistics(intervals, shapes, float(data["minutes"]), tuple(data["sources"]), scale)


# ---- measurement -----------------------------------------------------------------------------------
def _crossing(b: np.ndarray, i: int, level: float, step: int) -> float:
    """Fractional frame where ``b`` last reached ``level`` walking from peak ``i`` by ``step`` (±1)."""
    j = i
    while 0 <= j + step < len(b) and b[j + step] > level:
        j += step
    k = j + step
    if not 0 <= k < len(b):
        return float(j)
    return j + step * (b[j] - level) / max(b[j] - b[k], 1e-12)


def blink_events(blink: np.ndarray, fps: float, threshold: float = 0.5, base_window_s: float = 0.5) -> np.ndarray:
    """(K, 6) blinks of a (T,) eyelid curve (mean of eyeBlink_L/R): per blink the peak time (s),
    closing 10-90 % (s), time above 90 % (s), opening 90-10 % (s), peak value and base value.

    A blink is a rising crossing of ``threshold`` (as ``benchmarks/motion_applications.blink_rate``);
    its base is the lowest value within ``base_window_s`` before the peak, and the 10/90 % levels are
    relative to base and peak. Blinks that touch either end of the curve are left out.
    """
    b = np.asarray(blink, np.float64)
    closed = b >= threshold
    onsets = np.flatnonzero(closed[1:] & ~closed[:-1]) + 1
    events = []
    w = max(1, int(round(base_window_s * fps)))
    for on in onsets:
        off = on
        while off < len(b) and closed[off]:
            off += 1
        if off >= len(b) or on - w < 0:
            continue
        peak_i = on + int(np.argmax(b[on:off]))
        base = float(b[max(0, peak_i - w):peak_i + 1].min())
        amp = b[peak_i] - base
        lo, hi = base + 0.1 * amp, base + 0.9 * amp
        up10, up90 = _crossing(b, peak_i, lo, -1), _crossing(b, peak_i, hi, -1)
        down90, down10 = _crossing(b, peak_i, hi, 1), _crossing(b, peak_i, lo, 1)
        if down10 >= len(b) - 1:
            continue
        events.append((peak_i / fps, (up90 - up10) / fps, (down90 - up90) / fps, (down10 - down90) / fps,
                       float(b[peak_i]), base))
    return np.asarray(events, np.float64).reshape(-1, 6)


# ---- generation ------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BlinkTrack:
    """Blinks drawn for one sequence."""

    closure: np.ndarray
    """(T,) float64 in [0, 1]: 0 open (the decoded eyelids), 1 closed to the blink's peak."""
    peak: np.ndarray
    """(T,) float64 eyeBlink weight the closure reaches at 1 (the current blink's peak, at least ``MIN_PEAK``)."""
    onsets_s: np.ndarray
    """(K,) start of each blink's closing, seconds (some may lie before the first frame)."""


def _raised_cosine(u: np.ndarray) -> np.ndarray:
    """0 → 1 over u in [0, 1] (clipped outside)."""
    u = np.clip(u, 0.0, 1.0)
    return 0.5 - 0.5 * portable.cos(np.pi * u)


def _blink_curve(t: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """(T,) closure of one blink starting at t = 0 with a measured (closing, hold, opening, peak)."""
    rise, fall = shape[0] / COSINE_10_90, shape[2] / COSINE_10_90
    hold = max(0.0, shape[1] - COSINE_90_100 * (rise + fall))
    up = _raised_cosine(t / rise)
    down = 1.0 - _raised_cosine((t - rise - hold) / fall)
    return np.where(t < rise + hold, up, down) * (t >= 0)


def blink_length_s(shape: np.ndarray) -> float:
    """Seconds from a blink's start until its eyelids are back open."""
    rise, fall = shape[0] / COSINE_10_90, shape[2] / COSINE_10_90
    return float(rise + max(0.0, shape[1] - COSINE_90_100 * (rise + fall)) + fall)


def _on_frame(times: np.ndarray, t0: float, shape: np.ndarray) -> float:
    """``t0`` moved (by under half a frame) so that the blink is fully closed at a frame time: at
    low frame rates a short blink would otherwise be seen half shut."""
    top = t0 + shape[0] / COSINE_10_90
    i = int(np.clip(np.searchsorted(times, top), 1, len(times) - 1))
    nearest = times[i] if abs(times[i] - top) < abs(times[i - 1] - top) else times[i - 1]
    return float(t0 + (nearest - top))


def sample_blinks(stats: BlinkStatistics, rng: np.random.Generator, times: np.ndarray,
                  rate_scale: float = 1.0) -> BlinkTrack:
    """Blinks over ``times`` (T,) seconds: a stationary renewal process of the real intervals
    (each ÷ ``rate_scale`` × ``stats.rate_scale``, with a log-normal jitter of σ ``INTERVAL_JITTER``), real blink shapes.

    The first onset is drawn uniformly inside a first interval that started before ``times[0]``,
    so a sequence does not begin with a blink more often than any moment does.
    """
    if rate_scale <= 0:
        raise InputError(f"blinks: rate_scale must be > 0, got {rate_scale}")
    times = np.asarray(times, np.float64)
    end = float(times[-1]) if len(times) else 0.0
    n_int, n_shape = len(stats.intervals_s), len(stats.shapes)

    def interval() -> float:
        base = stats.intervals_s[rng.integers(n_int)] / (rate_scale * stats.rate_scale)
        return float(base * portable.exp(np.asarray(INTERVAL_JITTER * rng.standard_normal())))

    onsets, shapes = [], []
    t = float(times[0]) - interval() * rng.random() if len(times) else 0.0
    while t <= end:
        shape = stats.shapes[rng.integers(n_shape)]
        onsets.append(t)
        shapes.append(shape)
        # a blink may begin while the last one reopens (as real ones do), not before it has closed
        t += max(interval(), (shape[0] + shape[1]) / COSINE_10_90 + 0.1)
    closure, peak = np.zeros_like(times), np.ones_like(times)
    for k, (t0, shape) in enumerate(zip(onsets, shapes)):
        t0 = onsets[k] = _on_frame(times, t0, shape)
        lo, hi = np.searchsorted(times, [t0, t0 + blink_length_s(shape)])
        c = _blink_curve(times[lo:hi] - t0, shape)
        inside = c >= closure[lo:hi]
        closure[lo:hi] = np.where(inside, c, closure[lo:hi])
        peak[lo:hi] = np.where(inside, max(float(shape[3]), MIN_PEAK), peak[lo:hi])
    return BlinkTrack(closure, peak, np.asarray(onsets, np.float64))
