"""Real-photo backgrounds: which HDR panoramas exist, and random crops of them drawn per sequence.

The panoramas are the ones the templates' environment maps are resolved from (``$AUGMENT_HDRI_DIR``,
then ``<repo>/../shared/hdri``). A crop is a pinhole view into the equirectangular image (yaw,
pitch, field of view) scaled to a drawn mean luminance; render/backgrounds.py projects it.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from ... import portable
from ..model import Background

PANORAMA_SUFFIXES = (".hdr", ".exr")


def hdri_dirs() -> list[Path]:
    """Where bare envmap and panorama names are looked up: ``$AUGMENT_HDRI_DIR``, then ``<repo>/../shared/hdri``."""
    out = []
    if os.environ.get("AUGMENT_HDRI_DIR"):
        out.append(Path(os.environ["AUGMENT_HDRI_DIR"]))
    out.append(Path(__file__).resolve().parents[4] / "shared" / "hdri")
    return out


def panorama_names() -> list[str]:
    """File names of the panoramas found in ``hdri_dirs()`` (sorted, first folder wins)."""
    seen: dict[str, None] = {}
    for d in hdri_dirs():
        if d.is_dir():
            for p in sorted(d.iterdir()):
                if p.suffix.lower() in PANORAMA_SUFFIXES and p.is_file():
                    seen.setdefault(p.name, None)
    return list(seen)


def sample_photo_background(bg: Background, rng: np.random.Generator, fov_deg: tuple[float, float],
                            level: tuple[float, float], names: list[str] | None = None) -> Background | None:
    """A crop of a random panorama, or None when no panorama is found (the caller keeps ``bg``).

    The same number of values is drawn either way, so the rest of the scene draws the same."""
    names = panorama_names() if names is None else names
    pick = float(rng.uniform())
    yaw = float(rng.uniform(0.0, 360.0))
    pitch = float(rng.uniform(-10.0, 15.0))  # a camera at head height looks roughly level
    fov = float(rng.uniform(*fov_deg))
    mean = float(portable.exp(rng.uniform(*portable.log(list(level)))))
    blur = float(rng.uniform(0.0, 1.0))
    if not names:
        return None
    return dataclasses.replace(bg, kind="photo", image=names[min(int(pick * len(names)), len(names) - 1)],
                               photo_yaw_deg=yaw, photo_pitch_deg=pitch, photo_fov_deg=fov, photo_level=mean,
                               photo_blur=blur)
