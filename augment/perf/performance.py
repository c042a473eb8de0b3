"""Performances: blend-shape weights over time, with resampling, windows, take splits and storage.

A ``Performance`` is one take: ``weights`` (T, E) on channels ``names`` at time stamps ``times``
(seconds from the take's first frame). Times are kept per frame because captured takes drop
frames; everything that needs a fixed rate calls ``resample`` first.

Rotations follow the Live Link Face export (see ``livelink``): radians, ``head_rotation`` (T, 3) is
yaw, pitch, roll; ``eye_rotation`` (T, 2, 3) is [left, right] x [yaw, pitch, roll].
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import InputError
from ..io.npz import read_typed_npz, write_typed_npz

FORMAT = "augment-performances"
FORMAT_VERSION = 1
_ARRAY_FIELDS = ("weights", "times", "head_rotation", "eye_rotation")


@dataclass(frozen=True, eq=False)
class Performance:
    """One take of blend-shape weights over time. Arrays are not copied; treat them as read-only."""

    weights: np.ndarray
    """(T, E) float32 blend weights, usually in [0, 1]."""
    names: tuple[str, ...]
    """(E,) channel names: Live Link PascalCase for raw takes, rig names after ``map_to_rig``."""
    times: np.ndarray
    """(T,) float64 seconds from the take's first frame, strictly increasing, ``times[0] == 0``."""
    fps: float
    """Nominal rate: the resampled rate, or the measured mean rate ``(T - 1) / duration`` of a raw take."""
    source: str
    """Take name, e.g. ``livelinkface-alexdjulin/apfel``; splits are made on it."""
    head_rotation: np.ndarray | None = None
    """(T, 3) head yaw, pitch, roll in radians, or None."""
    eye_rotation: np.ndarray | None = None
    """(T, 2, 3) left/right eye yaw, pitch, roll in radians, or None."""
    rig_fingerprint: str | None = None
    """Fingerprint of the rig the channels were mapped onto (``rig.io.fingerprint``), or None."""
    clamped: int = 0
    """How many weight values were clamped into [0, 1] on import."""
    dropped: tuple[str, ...] = ()
    """Source channels the rig lacks, dropped by ``map_to_rig`` (``TongueOut`` on ICT)."""
    absent: tuple[str, ...] = ()
    """Rig channels the source lacked, filled with zeros by ``map_to_rig``."""
    skipped_rows: int = 0
    """Rows of the source file left out: duplicate or non-increasing stamps, and no-face rows."""

    def __post_init__(self) -> None:
        w, t = self.weights, self.times
        where = f"performance {self.source!r}"
        if w.ndim != 2 or w.shape[1] != len(self.names):
            raise InputError(f"{where}: weights must be (T, {len(self.names)}), got {w.shape}")
        if t.shape != (w.shape[0],):
            raise InputError(f"{where}: times must be ({w.shape[0]},), got {t.shape}")
        if w.shape[0] == 0:
            raise InputError(f"{where}: has no frames")
        if len(set(self.names)) != len(self.names):
            raise InputError(f"{where}: channel names are not unique")
        if not (np.isfinite(w).all() and np.isfinite(t).all()):
            raise InputError(f"{where}: weights or times have NaN or infinite values")
        if t[0] != 0.0 or (t.shape[0] > 1 and not (np.diff(t) > 0).all()):
            raise InputError(f"{where}: times must start at 0 and increase strictly")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise InputError(f"{where}: fps must be positive, got {self.fps}")
        for name, tail in (("head_rotation", (3,)), ("eye_rotation", (2, 3))):
            arr = getattr(self, name)
            if arr is not None and arr.shape != (w.shape[0], *tail):
                raise InputError(f"{where}: {name} must be {(w.shape[0], *tail)}, got {arr.shape}")

    # ---- sizes -------------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return int(self.weights.shape[0])

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return float(self.times[-1])

    def channel(self, name: str) -> np.ndarray:
        """(T,) weights of one channel."""
        try:
            return self.weights[:, self.names.index(name)]
        except ValueError:
            raise InputError(f"performance {self.source!r} has no channel {name!r}") from None

    # ---- derived takes -----------------------------------------------------------------------
    def window(self, start: int, length: int) -> Performance:
        """Frames ``start .. start + length - 1`` with times re-zeroed at the first of them."""
        if start < 0 or length < 1 or start + length > self.n_frames:
            raise InputError(f"performance {self.source!r}: window [{start}, {start + length}) "
                             f"outside its {self.n_frames} frames")
        sl = slice(start, start + length)
        return dataclasses.replace(
            self, weights=self.weights[sl], times=self.times[sl] - self.times[start],
            head_rotation=None if self.head_rotation is None else self.head_rotation[sl],
            eye_rotation=None if self.eye_rotation is None else self.eye_rotation[sl])

    def resample(self, fps: float) -> Performance:
        """Linear interpolation by time stamp onto ``floor(duration * fps) + 1`` frames at ``k / fps``.

        Gaps (dropped frames, lost tracking) are bridged by the straight line between the frames
        either side; ``split_at_gaps`` first keeps long gaps out of the result.
        """
        if not (np.isfinite(fps) and fps > 0):
            raise InputError(f"resample: fps must be positive, got {fps}")
        # The small epsilon keeps a duration that is an exact multiple of 1/fps from losing its last frame.
        n = int(np.floor(self.duration * fps + 1e-6)) + 1
        new_t = np.arange(n, dtype=np.float64) / fps
        lerp = _interpolator(self.times, new_t)
        return dataclasses.replace(
            self, weights=lerp(self.weights).astype(np.float32), times=new_t, fps=float(fps),
            head_rotation=None if self.head_rotation is None else lerp(self.head_rotation).astype(np.float32),
            eye_rotation=None if self.eye_rotation is None else lerp(self.eye_rotation).astype(np.float32))

    def select(self, names: Sequence[str]) -> Performance:
        """The channels ``names`` in that order."""
        missing = [n for n in names if n not in self.names]
        if missing:
            raise InputError(f"performance {self.source!r} has no channels {missing}")
        idx = [self.names.index(n) for n in names]
        return dataclasses.replace(self, weights=self.weights[:, idx], names=tuple(names))


def _interpolator(times: np.ndarray, new_times: np.ndarray):
    """A function mapping (T, ...) samples at ``times`` to (N, ...) samples at ``new_times`` (linear)."""
    hi = np.clip(np.searchsorted(times, new_times, side="right"), 1, max(len(times) - 1, 1))
    lo = hi - 1
    if len(times) == 1:
        frac = np.zeros_like(new_times)
        hi = lo
    else:
        frac = np.clip((new_times - times[lo]) / (times[hi] - times[lo]), 0.0, 1.0)

    def lerp(values: np.ndarray) -> np.ndarray:
        f = frac.reshape((-1,) + (1,) * (values.ndim - 1))
        v = values.astype(np.float64)
        return v[lo] * (1.0 - f) + v[hi] * f

    return lerp


def clamp_weights(perf: Performance, low: float = 0.0, high: float = 1.0) -> Performance:
    """Weights clipped into [low, high]; ``clamped`` grows by the number of values changed."""
    outside = int(np.count_nonzero((perf.weights < low) | (perf.weights > high)))
    return dataclasses.replace(perf, weights=np.clip(perf.weights, low, high).astype(np.float32),
                               clamped=perf.clamped + outside)


def split_at_gaps(perf: Performance, max_gap: float) -> list[Performance]:
    """Pieces of a raw take between gaps longer than ``max_gap`` seconds (lost tracking), times re-zeroed."""
    cuts = np.flatnonzero(np.diff(perf.times) > max_gap) + 1
    bounds = [0, *cuts.tolist(), perf.n_frames]
    return [perf.window(a, b - a) for a, b in zip(bounds[:-1], bounds[1:])]


def split_by_take(perfs: Sequence[Performance], validation_sources: Sequence[str]
                  ) -> tuple[list[Performance], list[Performance]]:
    """(training, validation) split by whole takes, never by frame.

    A validation source matches a take whose ``source`` equals it or ends with ``/<it>``
    (``apfel`` matches ``livelinkface-alexdjulin/apfel``). A name that matches no take is an error,
    so a typo cannot silently leave the validation set empty.
    """
    def matches(source: str, want: str) -> bool:
        return source == want or source.endswith("/" + want)

    unknown = [v for v in validation_sources if not any(matches(p.source, v) for p in perfs)]
    if unknown:
        raise InputError(f"validation takes {unknown} match none of {[p.source for p in perfs]}")
    val = [p for p in perfs if any(matches(p.source, v) for v in validation_sources)]
    train = [p for p in perfs if not any(matches(p.source, v) for v in validation_sources)]
    return train, val


def random_window(perf: Performance, rng: np.random.Generator, min_frames: int, max_frames: int) -> Performance:
    """A window of uniformly drawn length in [min_frames, min(max_frames, T)] at a uniform start."""
    if min_frames < 1 or max_frames < min_frames:
        raise InputError(f"random_window: need 1 <= min_frames <= max_frames, got {min_frames}, {max_frames}")
    if perf.n_frames < min_frames:
        raise InputError(f"performance {perf.source!r} has {perf.n_frames} frames, fewer than min_frames={min_frames}")
    length = int(rng.integers(min_frames, min(max_frames, perf.n_frames) + 1))
    start = int(rng.integers(0, perf.n_frames - length + 1))
    return perf.window(start, length)


# ---- storage -----------------------------------------------------------------------------------
def save_performances(perfs: Sequence[Performance], path: Path | str) -> Path:
    """Write takes to one ``.npz`` (plain arrays and a JSON header, no pickle), atomically."""
    path = Path(path)
    if not perfs:
        raise InputError(f"performance file {str(path)!r}: nothing to write (no takes)")
    arrays: dict[str, np.ndarray] = {}
    takes = []
    for i, p in enumerate(perfs):
        meta = {f.name: getattr(p, f.name) for f in dataclasses.fields(p) if f.name not in _ARRAY_FIELDS}
        meta["names"], meta["dropped"], meta["absent"] = list(p.names), list(p.dropped), list(p.absent)
        takes.append(meta)
        for name in _ARRAY_FIELDS:
            arr = getattr(p, name)
            if arr is not None:
                arrays[f"take{i}/{name}"] = arr
    return write_typed_npz(path, {"format": FORMAT, "version": FORMAT_VERSION, "takes": takes}, arrays,
                           "performance file")


def load_performances(path: Path | str) -> list[Performance]:
    """Takes written by ``save_performances``; errors name the file and what is wrong."""
    path = Path(path)
    header, data = read_typed_npz(path, FORMAT, FORMAT_VERSION, "performance file")
    perfs = []
    for i, meta in enumerate(header["takes"]):
        try:
            arrays = {name: data.get(f"take{i}/{name}") for name in _ARRAY_FIELDS}
            for key in ("names", "dropped", "absent"):
                meta[key] = tuple(meta[key])
            perfs.append(Performance(**meta, **arrays))
        except (TypeError, AttributeError, KeyError, InputError) as exc:
            raise InputError(f"performance file {str(path)!r}: take {i} is malformed ({exc})") from exc
    return perfs
