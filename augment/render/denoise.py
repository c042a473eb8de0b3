"""OIDN denoising of linear HDR RGB (never labels), on a CPU device with a chosen thread count.

``pyoidn.denoise`` runs on a shared device that takes every core. A worker among N must keep to
its share, as drjit does (``set_render_threads``), or N workers each denoise on all cores and
slow each other down. So the device is made here with OIDN's ``numThreads`` parameter and kept,
with one committed filter per image size.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

log = logging.getLogger(__name__)


class Denoiser:
    """OIDN's ``RT`` filter (HDR colour only) on a CPU device of ``threads`` threads (0: all cores)."""

    def __init__(self, threads: int = 0):
        self.threads = int(threads)
        self._device: Any = None
        self._filters: dict[tuple[int, int], tuple[Any, np.ndarray, np.ndarray]] = {}

    def _filter_for(self, height: int, width: int) -> tuple[Any, np.ndarray, np.ndarray]:
        """(filter, input, output) for an image size; the filter reads and writes the two arrays."""
        import pyoidn

        if self._device is None:
            self._device = pyoidn.Device(pyoidn.OIDN_DEVICE_TYPE_CPU)
            self._device.set_int("numThreads", self.threads)
            self._device.commit()
            self._check("device")
        key = (height, width)
        if key not in self._filters:
            color = np.zeros((height, width, 3), np.float32)
            output = np.zeros_like(color)
            filt = pyoidn.Filter(self._device, pyoidn.OIDN_FILTER_TYPE_RT)
            filt.set_image(pyoidn.OIDN_IMAGE_COLOR, color, pyoidn.OIDN_FORMAT_FLOAT3)
            filt.set_image(pyoidn.OIDN_IMAGE_OUTPUT, output, pyoidn.OIDN_FORMAT_FLOAT3)
            filt.set_bool("hdr", True)
            filt.commit()
            self._check("filter")
            self._filters[key] = (filt, color, output)
        return self._filters[key]

    def _check(self, what: str) -> None:
        err = self._device.get_error()
        if err:
            raise RuntimeError(f"OIDN {what}: {err}")

    def __call__(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) linear HDR RGB → denoised copy, float32."""
        filt, color, output = self._filter_for(rgb.shape[0], rgb.shape[1])
        color[...] = rgb
        filt.execute()
        self._check("execute")
        return output.copy()


_DENOISER: Denoiser | None = None


def set_denoise_threads(n: int) -> None:
    """Threads of this process's denoiser (a new device on next use)."""
    global _DENOISER
    _DENOISER = Denoiser(n)


def denoise(rgb: np.ndarray) -> np.ndarray | None:
    """Denoised (H, W, 3) float32 RGB; None with a warning when the optional pyoidn is missing."""
    global _DENOISER
    try:
        import pyoidn  # noqa: F401
    except ImportError:
        log.warning("scene.denoise is set but the optional package pyoidn is missing (pip install pyoidn); "
                    "writing noisy RGB")
        return None
    if _DENOISER is None:
        _DENOISER = Denoiser()
    return _DENOISER(np.asarray(rgb, np.float32))
