"""Per-channel dynamics of expression-weight trajectories brought to those of the real takes.

The motion model's weights move too slowly on most ARKit channels (issue 25: velocity std about
0.5x of real, acceleration about 0.3x, while the amplitude within a window is about right) and
jitter on a few (jawLeft/jawRight: acceleration 3-7x). ``DynamicsStatistics`` holds what was
measured on the real takes by ``scripts/fit_motion_dynamics.py`` (``assets/motion_dynamics.json``):
per channel the root-mean-square velocity. ``DynamicsFilter.apply`` splits each channel of a
sequence into a smooth part (a Gaussian of ``SMOOTH_S``) and the rest, and scales the rest by the one
factor ``b`` (in [-1, ``MAX_GAIN``]) that gives the sequence the real RMS velocity: b > 0 sharpens a
slow channel (its amplitude barely changes: the smooth part carries it), b < 0 blends a jittery one
towards its smooth part (b = -1 is the Gaussian itself). The eyelids are left to ``sampling.blinks``.

Nothing is drawn. Sums are in a fixed order (``augment.portable``): the same bits on every CPU.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import portable
from ..errors import InputError
from ..io.files import read_format_json

STATISTICS_FILE = Path(__file__).resolve().parents[1] / "assets" / "motion_dynamics.json"
DYNAMICS_FORMAT = "augment-motion-dynamics"
SMOOTH_S = 0.1
"""σ of the Gaussian that splits a channel into its smooth part and its detail, seconds."""
MAX_GAIN = 5.0
"""Largest factor on a channel's detail (a nearly still channel is not blown up into noise)."""
SKIP = ("eyeBlink_L", "eyeBlink_R")
"""Channels left as they are (blinks come from ``sampling.blinks``)."""


@dataclass(frozen=True, eq=False)
class DynamicsStatistics:
    """Real per-channel dynamics, measured on the takes named in ``sources``."""

    velocity_rms: dict[str, float]
    """ARKit name → root-mean-square velocity of the weight (units per second)."""
    acceleration_rms: dict[str, float]
    """ARKit name → root-mean-square acceleration (units per second²; informative)."""
    sources: tuple[str, ...]
    """Takes measured."""


def load_dynamics_statistics(path: Path | str = STATISTICS_FILE) -> DynamicsStatistics:
    """The fitted statistics from ``path`` (the shipped file by default)."""
    path = Path(path)
    data = read_format_json(path, DYNAMICS_FORMAT, "motion dynamics")
    vel, acc = data.get("velocity_rms", {}), data.get("acceleration_rms", {})
    if not vel or any(not (float(v) >= 0) for v in vel.values()):
        raise InputError(f"{str(path)!r}: velocity_rms must map channel names to values >= 0")
    return DynamicsStatistics({k: float(v) for k, v in vel.items()}, {k: float(v) for k, v in acc.items()},
                              tuple(data.get("sources", ())))


def gaussian_smooth(w: np.ndarray, sigma_frames: float) -> np.ndarray:
    """(T, E) Gaussian of σ ``sigma_frames`` along axis 0 (edges repeated), taps summed in a fixed order."""
    radius = max(1, int(np.ceil(3.0 * sigma_frames)))
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    k = portable.exp(-0.5 * (x / sigma_frames) ** 2)
    k = k / portable.sum_axis(k)
    pad = np.concatenate([np.repeat(w[:1], radius, 0), w, np.repeat(w[-1:], radius, 0)])
    out = k[0] * pad[:len(w)]
    for j in range(1, len(k)):
        out = out + k[j] * pad[j:j + len(w)]
    return out


def detail_gain(vel: np.ndarray, vel_detail: np.ndarray, target: float) -> float:
    """Factor b in [-1, MAX_GAIN] with mean((vel + b vel_detail)²) = target² (nearest reachable)."""
    a = float(portable.mean_axis(vel_detail * vel_detail))
    if a <= 1e-18:
        return 0.0
    half_b = float(portable.mean_axis(vel * vel_detail))
    c = float(portable.mean_axis(vel * vel)) - target * target
    disc = half_b * half_b - a * c
    if disc < 0:  # the target is below what any b reaches: the smallest RMS velocity
        b = -half_b / a
    else:  # the root nearest 0 (the positive one when the channel must speed up)
        root = float(np.sqrt(disc))
        b = (-half_b - root) / a if c >= 0 and half_b < 0 else (-half_b + root) / a
    return float(min(max(b, -1.0), MAX_GAIN))


@dataclass(frozen=True)
class DynamicsFilter:
    """Scales each channel's detail to the real RMS velocity (see module)."""

    names: tuple[str, ...]
    """(E,) the rig's expression names, in weight order."""
    statistics: DynamicsStatistics

    def gains(self, weights: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
        """((E,) detail factors, (T, E) smooth parts) for (T, E) ``weights`` at ``fps``."""
        smooth = gaussian_smooth(np.asarray(weights, np.float64), SMOOTH_S * fps)
        detail = weights - smooth
        vel, vel_d = np.diff(weights, axis=0) * fps, np.diff(detail, axis=0) * fps
        gains = np.zeros(len(self.names))
        for i, name in enumerate(self.names):
            target = self.statistics.velocity_rms.get(name)
            if target is not None and name not in SKIP and len(weights) > 2:
                gains[i] = detail_gain(vel[:, i], vel_d[:, i], target)
        return gains, smooth

    def apply(self, weights: np.ndarray, fps: float) -> np.ndarray:
        """(T, E) float64 ``weights`` with each channel's detail scaled by its factor."""
        w = np.asarray(weights, np.float64)
        gains, smooth = self.gains(w, fps)
        return w + gains[None, :] * (w - smooth)

    def summary(self) -> dict[str, Any]:
        return {"filter": "detail gain to the real RMS velocity (sampling.dynamics, assets/motion_dynamics.json)",
                "smooth_s": SMOOTH_S, "max_gain": MAX_GAIN}
