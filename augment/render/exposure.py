"""Face-priority auto-exposure (``Scene.metering == "face"``), pure numpy.

A phone or a photographer exposes for the face: a backlit face under a bright sky is not left
black, and a face in front of a dim wall is not blown out. With a fixed exposure the shipped
templates did both (recipes/sim2real.yaml's outdoor frames: median skin pixel 47 / 255; its HDRI
frames: 8.7 % of the skin pixels clipped; real photographs: 125; ``benchmarks/render/face_exposure.py``).
The meter reads the *light on the face*, not its brightness: the median linear luminance of the skin pixels divided by
the luminance of the drawn skin tone, so dark skin stays dark and light skin light, as under an
incident-light meter. Each camera meters on its first frame and holds the value for the sequence
(AE lock): no flicker, and every frame of a sequence shares one exposure.
"""

from __future__ import annotations

import numpy as np

from . import labels as L
from .materials import LUMA

FACE_KEY = 0.70
"""Metered exposure: a white diffuse surface lit as the median skin pixel reads this linear value.
With the median drawn skin tone (albedo luminance 0.29) the median skin pixel then reads about 0.205
linear, 125 / 255 in sRGB: the median of the face pixels in the HELEN and AFW photographs (a
statistic measured once in benchmarks/render/face_exposure.py; no photograph is used here)."""
METER_LIMIT_EV = 4.0
"""The metered correction is clipped to +-4 EV of the fixed exposure (a face in deep shadow or
behind a prop is not pushed into noise)."""
METER_STEP_EV = 1.0 / 16.0
"""The metered EV is rounded to this step, as a camera's exposure settings are discrete: last-bit
differences of the render between CPUs or thread counts then almost never change it."""
MIN_SKIN_PIXELS = 32
"""Fewer skin pixels than this (a face out of frame or hidden): no metering, the fixed exposure."""
SKIN_CLASS = next(k for k, v in L.CLASS_NAMES.items() if v == "skin")


def face_meter_ev(rgb: np.ndarray, seg: np.ndarray, skin_tone: tuple[float, ...] | np.ndarray) -> float | None:
    """EV to add to the fixed exposure so the face's light reads ``FACE_KEY``: ``rgb`` (H, W, 3) linear
    render after white balance and fixed exposure, ``seg`` (H, W) segmentation classes, ``skin_tone``
    (3,) the drawn linear albedo. None when fewer than ``MIN_SKIN_PIXELS`` pixels are skin."""
    skin = np.asarray(seg) == SKIN_CLASS
    if int(skin.sum()) < MIN_SKIN_PIXELS:
        return None
    lum = np.asarray(rgb, np.float32)[skin] @ LUMA.astype(np.float32)
    light = float(np.median(lum)) / max(float(np.dot(np.asarray(skin_tone, np.float32), LUMA)), 1e-3)
    if light <= 0.0:
        return METER_LIMIT_EV
    ev = round(float(np.log2(FACE_KEY / light)) / METER_STEP_EV) * METER_STEP_EV
    return float(np.clip(ev, -METER_LIMIT_EV, METER_LIMIT_EV))
