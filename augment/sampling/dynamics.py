"""Per-channel dynamics of expression-weight trajectories brought to those of the real takes.

The motion model's weights move too slowly on most ARKit channels (issue 25: velocity std about
0.5x of real, acceleration about 0.3x: the decode looks ~1.8x slow in time) and drift too much on a
few that real faces hold still (jawLeft/jawRight: velocity 3-4x). One gain on everything above a
single cut-off cannot fix velocity, acceleration and drift at once, so each channel is split into
frequency bands by differences of Gaussians (σ ``BANDS_S``: detail above the first, the bands
between successive ones, and the slow part: the widest Gaussian less the sequence's mean) and each
band is scaled to the real takes' root-mean-square of that band (``DynamicsStatistics.band_rms``,
measured on 4 s windows of the shared takes by ``scripts/fit_motion_dynamics.py``, stored in
``assets/motion_dynamics.json``). Overall gains lie in [0, ``MAX_GAIN``] (the slow part: [0,
``MAX_SLOW_GAIN``], so the pose's amplitude is not blown up); the bands of Gaussian differences
overlap in frequency, so the split and scaling are repeated ``PASSES`` times, which brings every
band to within a few per cent of its target where no gain is capped. The sequence mean (the pose)
is kept. The eyelids are left to ``sampling.blinks``.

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
BANDS_S = (0.025, 0.05, 0.1, 0.4)
"""σ of the Gaussians that split a channel into len(BANDS_S) + 1 bands, seconds (fastest first)."""
MAX_GAIN = 8.0
"""Largest factor on a band above the widest Gaussian (a nearly still channel is not blown up into noise)."""
MAX_SLOW_GAIN = 2.0
"""Largest factor on the slow part (the widest Gaussian less the mean): it carries the pose's amplitude."""
PASSES = 3
"""Times the split and scaling are repeated (the Gaussian bands overlap: one pass leaks between them)."""
SKIP = ("eyeBlink_L", "eyeBlink_R")
"""Channels left as they are (blinks come from ``sampling.blinks``)."""


@dataclass(frozen=True, eq=False)
class DynamicsStatistics:
    """Real per-channel dynamics, measured on the takes named in ``sources``."""

    band_rms: dict[str, tuple[float, ...]]
    """ARKit name → root-mean-square of each band of ``bands_s`` (fastest first; the mean over 4 s
    windows of each band's mean square, then the root)."""
    bands_s: tuple[float, ...]
    """σ of the splitting Gaussians the statistics were measured with, seconds (``BANDS_S``)."""
    velocity_rms: dict[str, float]
    """ARKit name → root-mean-square velocity of the weight (units per second; informative)."""
    acceleration_rms: dict[str, float]
    """ARKit name → root-mean-square acceleration (units per second²; informative)."""
    sources: tuple[str, ...]
    """Takes measured."""


def load_dynamics_statistics(path: Path | str = STATISTICS_FILE) -> DynamicsStatistics:
    """The fitted statistics from ``path`` (the shipped file by default)."""
    path = Path(path)
    data = read_format_json(path, DYNAMICS_FORMAT, "motion dynamics")
    bands = tuple(float(s) for s in data.get("bands_s", ()))
    if bands != BANDS_S:
        raise InputError(f"{str(path)!r}: bands_s must be {list(BANDS_S)} (re-run scripts/fit_motion_dynamics.py)")
    rms = data.get("band_rms", {})
    if not rms or any(len(v) != len(BANDS_S) + 1 or any(not (float(x) >= 0) for x in v) for v in rms.values()):
        raise InputError(f"{str(path)!r}: band_rms must map channel names to {len(BANDS_S) + 1} values >= 0")
    return DynamicsStatistics({k: tuple(float(x) for x in v) for k, v in rms.items()}, bands,
                              {k: float(v) for k, v in data.get("velocity_rms", {}).items()},
                              {k: float(v) for k, v in data.get("acceleration_rms", {}).items()},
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


def split_bands(w: np.ndarray, fps: float) -> tuple[list[np.ndarray], np.ndarray]:
    """(len(BANDS_S) + 1 bands (T, E), fastest first; (1, E) mean) of (T, E) ``w`` at ``fps``.

    The mean plus the bands is ``w`` (up to rounding)."""
    w = np.asarray(w, np.float64)
    smooth = [gaussian_smooth(w, s * fps) for s in BANDS_S]
    mean = portable.mean_axis(w, axis=0)[None, :]
    bands = [w - smooth[0]] + [smooth[k] - smooth[k + 1] for k in range(len(smooth) - 1)]
    return bands + [smooth[-1] - mean], mean


def band_rms(bands: list[np.ndarray]) -> np.ndarray:
    """(B, E) root-mean-square over time of each (T, E) band."""
    return np.stack([np.sqrt(portable.mean_axis(b * b, axis=0)) for b in bands])


@dataclass(frozen=True)
class DynamicsFilter:
    """Scales each channel's frequency bands to the real takes' (see module)."""

    names: tuple[str, ...]
    """(E,) the rig's expression names, in weight order."""
    statistics: DynamicsStatistics

    def targets(self) -> tuple[np.ndarray, np.ndarray]:
        """((B, E) real band RMS, (E,) bool: the channel is filtered)."""
        n_bands = len(BANDS_S) + 1
        active = np.array([n in self.statistics.band_rms and n not in SKIP for n in self.names])
        target = np.array([self.statistics.band_rms.get(n, (0.0,) * n_bands) for n in self.names]).T
        return target.reshape(n_bands, len(self.names)), active

    def filter(self, weights: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
        """((T, E) float64 filtered ``weights``, (B, E) overall gain of each band: the product over passes).

        Channels without statistics, the eyelids and sequences of 2 frames or fewer are returned as they are."""
        w = np.asarray(weights, np.float64)
        target, active = self.targets()
        total = np.ones_like(target)
        if len(w) <= 2 or not active.any():
            return w.copy(), total
        caps = np.array([MAX_GAIN] * len(BANDS_S) + [MAX_SLOW_GAIN])[:, None]
        out = w
        for _ in range(PASSES):
            bands, mean = split_bands(out, fps)
            rms = band_rms(bands)
            gain = np.where(rms > 1e-12, target / np.maximum(rms, 1e-12), 1.0)
            gain = np.where(active[None, :], np.clip(gain, 0.0, caps / np.maximum(total, 1e-12)), 1.0)
            out = mean + gain[0] * bands[0]
            for k in range(1, len(bands)):
                out = out + gain[k] * bands[k]
            total = total * gain
        return np.where(active[None, :], out, w), total

    def apply(self, weights: np.ndarray, fps: float) -> np.ndarray:
        """(T, E) float64 ``weights`` with each channel's bands scaled to the real takes'."""
        return self.filter(weights, fps)[0]

    def summary(self, gains: np.ndarray | None = None) -> dict[str, Any]:
        """JSON-ready settings, and with ``gains`` ((B, E) from ``filter``) each filtered channel's band gains."""
        out: dict[str, Any] = {
            "filter": "band gains to the real band RMS (sampling.dynamics, assets/motion_dynamics.json)",
            "bands_s": list(BANDS_S), "max_gain": MAX_GAIN, "max_slow_gain": MAX_SLOW_GAIN, "passes": PASSES}
        if gains is not None:
            _, active = self.targets()
            out["gains"] = {n: [round(float(g), 4) for g in gains[:, i]]
                            for i, n in enumerate(self.names) if active[i]}
        return out
