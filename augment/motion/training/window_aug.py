"""Training-window augmentation: left/right mirroring, playback speed, per-channel gain and a held pose.

Why: a model trained on a few takes of one performer fits its training windows far better than
held-out ones, worst on another performer (BENCHMARKS.md, Motion model). Each augmentation makes a
plausible performance the takes do not contain:

- mirror: every ``…_L`` channel trades values with its ``…_R`` twin and ``…Left`` with ``…Right``
  (``jawLeft`` ↔ ``jawRight``), i.e. the same performance on a mirrored face;
- speed: the window is read from the take at ``speed`` source frames per output frame (linear
  interpolation), i.e. the same motion played faster or slower;
- gain: each channel is scaled by ``exp(σ n)``, n ~ N(0, 1) per window and channel, and clipped to
  [0, 1]: another performer's (or another calibration's) range of each blend shape;
- pose offset: ``u`` times the weights of one frame drawn uniformly from the training takes, u ~
  U(0, ``pose_offset_max``) per window, is added to every frame and the sum clipped to [0, 1]: the same
  motion over another resting face. Another performer's neutral can read as a held expression (the
  unseen performer's take holds browDown ≈ 0.3-0.5 and noseSneer ≈ 0.3 throughout, where the training
  performer rests near 0; BENCHMARKS.md), and a real frame gives an offset whose channels co-occur.

Pure numpy; every draw comes from the caller's generator.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ...errors import InputError
from ...perf.performance import Performance, random_window

_TWINS = (("_L", "_R"), ("Left", "Right"))


@dataclass(frozen=True)
class WindowAugmentation:
    """How training windows are varied (see the module docstring); the defaults change nothing."""

    mirror_prob: float = 0.0
    """Probability that a window is mirrored left/right."""
    speed_range: tuple[float, float] = (1.0, 1.0)
    """Playback speed drawn log-uniformly from this range (1: as captured)."""
    gain_std: float = 0.0
    """σ of the log-normal per-channel gain (0: none)."""
    pose_offset_max: float = 0.0
    """Largest share of a random training frame's weights added to a window as a held pose (0: none)."""

    @property
    def active(self) -> bool:
        return (self.mirror_prob > 0 or self.speed_range != (1.0, 1.0) or self.gain_std > 0
                or self.pose_offset_max > 0)


def mirror_permutation(names: Sequence[str]) -> np.ndarray:
    """(E,) index of each channel's left/right twin (itself where it has none).

    A channel whose name has a twin marker but whose twin is missing is its own twin, so a rig with
    one-sided channels still mirrors what it can.
    """
    index = {n: i for i, n in enumerate(names)}
    perm = np.array([_twin(name, index, i) for i, name in enumerate(names)], dtype=int)
    if not np.array_equal(perm[perm], np.arange(len(names))):
        raise InputError(f"mirror_permutation: channel names {list(names)} do not pair up one to one")
    return perm


def _twin(name: str, index: dict[str, int], own: int) -> int:
    """Index of the first existing name with one twin marker swapped for the other, else ``own``."""
    for left, right in _TWINS:
        for a, b in ((left, right), (right, left)):
            if a in name and name.replace(a, b) in index:
                return index[name.replace(a, b)]
    return own


def window_at_speed(perf: Performance, rng: np.random.Generator, min_frames: int, max_frames: int,
                    speed: float) -> Performance:
    """A window of uniformly drawn length in [min_frames, max_frames] frames at ``perf.fps``, read from
    the take at ``speed`` source frames per output frame from a uniform start (weights only).

    The length is capped so the read span fits the take; ``speed`` 1 reads frames as they are.
    """
    if not (speed > 0 and np.isfinite(speed)):
        raise InputError(f"window_at_speed: speed must be positive, got {speed}")
    longest = int(np.floor((perf.n_frames - 1) / speed + 1e-9)) + 1
    if longest < min_frames:
        raise InputError(f"performance {perf.source!r} has {perf.n_frames} frames, too few for {min_frames} frames "
                         f"at speed {speed:g}")
    length = int(rng.integers(min_frames, min(max_frames, longest) + 1))
    span = (length - 1) * speed
    start = rng.uniform(0.0, perf.n_frames - 1 - span)
    pos = start + speed * np.arange(length)
    lo = np.minimum(np.floor(pos).astype(int), perf.n_frames - 2)
    frac = (pos - lo)[:, None].astype(np.float32)
    weights = (1 - frac) * perf.weights[lo] + frac * perf.weights[lo + 1]
    return dataclasses.replace(perf, weights=weights.astype(np.float32), times=np.arange(length) / perf.fps,
                               head_rotation=None, eye_rotation=None)


def pose_offset(takes: Sequence[Performance], rng: np.random.Generator, scale: float) -> np.ndarray:
    """(E,) ``u`` × the weights of one frame drawn uniformly from all frames of ``takes`` (a take in
    proportion to its length, then a frame in it), u ~ U(0, ``scale``)."""
    frames = np.array([p.n_frames for p in takes], float)
    take = takes[int(rng.choice(len(takes), p=frames / frames.sum()))]
    frame = take.weights[int(rng.integers(take.n_frames))]
    return (rng.uniform(0.0, scale) * frame).astype(np.float32)


def augmented_window(perf: Performance, rng: np.random.Generator, min_frames: int, max_frames: int,
                     aug: WindowAugmentation, mirror: np.ndarray | None = None,
                     pose_takes: Sequence[Performance] | None = None) -> Performance:
    """One training window of ``perf`` with ``aug`` applied; ``mirror``: ``mirror_permutation(perf.names)``;
    ``pose_takes``: the takes the pose offset's frames are drawn from (needed when ``aug.pose_offset_max`` > 0).

    Draws, in order: speed, window, mirror coin, gains, pose offset (each only when that augmentation is on).
    """
    lo, hi = aug.speed_range
    speed = float(np.exp(rng.uniform(np.log(lo), np.log(hi)))) if hi > lo else lo
    # at speed 1 the window starts on a frame, as without augmentation (no interpolation blur)
    window = (random_window(perf, rng, min_frames, max_frames) if speed == 1.0
              else window_at_speed(perf, rng, min_frames, max_frames, speed))
    weights = window.weights
    if aug.mirror_prob > 0 and rng.random() < aug.mirror_prob:
        perm = mirror if mirror is not None else mirror_permutation(perf.names)
        weights = weights[:, perm]
    if aug.gain_std > 0:
        gain = np.exp(aug.gain_std * rng.standard_normal(weights.shape[1])).astype(np.float32)
        weights = np.clip(weights * gain, 0.0, 1.0)
    if aug.pose_offset_max > 0:
        if not pose_takes:
            raise InputError("augmented_window: pose_offset_max > 0 needs the takes to draw pose offsets from")
        weights = np.clip(weights + pose_offset(pose_takes, rng, aug.pose_offset_max), 0.0, 1.0)
    return dataclasses.replace(window, weights=np.ascontiguousarray(weights, np.float32))
