"""A smooth random head-pose process: rotations and translations over time from an explicit rng."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import portable


DEFAULT_ROTATION_STD_DEG = (10.0, 6.0, 3.0)
"""Yaw, pitch, roll standard deviations of the head's motion (degrees); the recipe's default too."""
DEFAULT_TRANSLATION_STD_M = (0.005, 0.005, 0.005)
DEFAULT_TIMESCALE_S = 0.8


@dataclass(frozen=True)
class HeadPoseProcess:
    """Stationary, smooth random process per axis with a squared-exponential covariance of length
    ``timescale_s``, scaled to the stated standard deviations. Sample paths are smooth (C∞) and do not
    depend on the frame rate: the same rng gives the same motion sampled at 30 or 60 fps."""

    rotation_std_deg: tuple[float, float, float] = DEFAULT_ROTATION_STD_DEG
    """Standard deviation of yaw (about +y), pitch (about +x), roll (about +z) in degrees."""
    rotation_mean_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Mean yaw, pitch, roll in degrees."""
    translation_std_m: tuple[float, float, float] = DEFAULT_TRANSLATION_STD_M
    """Standard deviation of the head translation along x, y, z in metres."""
    timescale_s: float = DEFAULT_TIMESCALE_S
    """Width (standard deviation, seconds) of the smoothing kernel: larger is slower motion."""

    def __post_init__(self) -> None:
        if not self.timescale_s > 0:
            raise ValueError(f"timescale_s must be > 0, got {self.timescale_s}")
        if min(self.rotation_std_deg) < 0 or min(self.translation_std_m) < 0:
            raise ValueError("standard deviations must be >= 0")

    def sample(self, rng: np.random.Generator, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """times (T,) seconds → (rotations (T, 3, 3), translations (T, 3) metres)."""
        curves = smooth_gaussian_curves(rng, np.asarray(times, float), 6, self.timescale_s)  # (T, 6)
        ypr = np.deg2rad(np.asarray(self.rotation_mean_deg) + curves[:, :3] * np.asarray(self.rotation_std_deg))
        trans = curves[:, 3:] * np.asarray(self.translation_std_m)
        return euler_ypr_to_matrix(ypr), trans


def smooth_gaussian_curves(rng: np.random.Generator, times: np.ndarray, n: int, timescale_s: float) -> np.ndarray:
    """(T,) times → (T, n) smooth curves with zero mean and unit marginal variance.

    Sum of 64 random Fourier features of a squared-exponential kernel (length ``timescale_s``);
    their covariance equals the kernel in expectation over the features, and any time stamps work,
    irregular ones included.
    """
    n_features = 64
    freq = rng.normal(0.0, 1.0 / timescale_s, size=(n, n_features))  # rad/s
    phase = rng.uniform(0.0, 2 * np.pi, size=(n, n_features))
    amp = np.sqrt(2.0 / n_features)
    return portable.sum_axis(amp * portable.cos(times[:, None, None] * freq[None] + phase[None]), axis=-1)


def euler_ypr_to_matrix(ypr: np.ndarray) -> np.ndarray:
    """(..., 3) yaw (about +y), pitch (about +x), roll (about +z), radians → (..., 3, 3) R = Ry @ Rx @ Rz."""
    y, p, r = ypr[..., 0], ypr[..., 1], ypr[..., 2]
    cy, sy, cp, sp, cr, sr = (f(a) for a in (y, p, r) for f in (portable.cos, portable.sin))
    one, zero = np.ones_like(y), np.zeros_like(y)
    ry = np.stack([cy, zero, sy, zero, one, zero, -sy, zero, cy], -1).reshape(ypr.shape[:-1] + (3, 3))
    rx = np.stack([one, zero, zero, zero, cp, -sp, zero, sp, cp], -1).reshape(ypr.shape[:-1] + (3, 3))
    rz = np.stack([cr, -sr, zero, sr, cr, zero, zero, zero, one], -1).reshape(ypr.shape[:-1] + (3, 3))
    return portable.matmul(portable.matmul(ry, rx), rz)
