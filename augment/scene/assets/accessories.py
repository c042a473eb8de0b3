"""Which accessories a sequence wears (the recipe's ``scene.ranges.accessories``) and drawing them.

``sample_accessories`` draws each item independently from its own Generator (the sequence's
``accessories`` stream), so turning accessories on or off changes no other draw, and all
probabilities 0 leave the scene exactly as it was.

Default probabilities, per sequence, and why:

- glasses 0.25: about a quarter of the faces in in-the-wild landmark sets wear glasses (WFLW,
  300-W); enough for a tracker to learn rims and reflections without hiding most eyes;
- sunglasses 0.2 of those: dark lenses hide the eyes, rarer than clear ones in video;
- headwear 0.1: caps and beanies change the forehead and brow silhouette, but seldom the landmarks;
- face mask 0.05: hides the lower face's 30-odd landmarks, so kept rare by default;
- occluder 0.15: hands and props in front of the face are the most common occlusion in video
  (COFW-style annotation marks roughly a fifth of faces as partly hidden).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, model_validator

from ...rig.model import FaceRig
from ..attached import AttachedMesh
from ..model import Real
from .glasses import GLASSES_STYLES, make_glasses
from .headfit import HeadFit
from .occluders import OCCLUDER_KINDS, make_occluder
from .wearables import HEADWEAR_KINDS, make_headwear, make_mask


class AccessoryRanges(BaseModel):
    """Probabilities and ranges of the accessories a sequence wears (``scene.ranges.accessories``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    glasses: Real = 0.25
    """Probability that the head wears glasses (class 15)."""
    sunglasses: Real = 0.2
    """Fraction of glasses whose lenses are dark (they hide the eyes' landmarks; clear ones do not)."""
    glasses_styles: tuple[str, ...] = GLASSES_STYLES
    """Frame styles drawn from, uniformly: rectangular, round, aviator."""
    headwear: Real = 0.1
    """Probability of headwear (class 16)."""
    headwear_kinds: tuple[str, ...] = HEADWEAR_KINDS
    """Headwear drawn from, uniformly: cap, beanie."""
    face_mask: Real = 0.05
    """Probability of a surgical-mask-like sheet over the lower face (class 17)."""
    occluder: Real = 0.15
    """Probability of a prop between the first camera and the face (class 18)."""
    occluder_kinds: tuple[str, ...] = OCCLUDER_KINDS
    """Props drawn from, uniformly: hand, cup, phone, microphone."""
    occluder_distance: tuple[Real, Real] = (0.05, 0.25)
    """Where the prop sits on the line from a face point to the camera, as a fraction of that distance
    (0: at the face, 1: at the camera), uniform. Held props and hands sit at or near the face; farther
    out a prop is magnified and hides most of it (benchmarks/render/occluder_coverage.py)."""
    occluder_offset: tuple[Real, Real] = (0.0, 0.7)
    """How far the prop's centre moves off its face point, outwards from the face centre across the
    line of sight, as a fraction of the prop's half-size, uniform: it covers that side of the face and
    reaches past its outline rather than the whole face (0: centred on the point)."""

    @model_validator(mode="after")
    def _check(self) -> "AccessoryRanges":
        for name in ("glasses", "sunglasses", "headwear", "face_mask", "occluder"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 1.0):
                raise ValueError(f"{name}: a probability must lie in [0, 1], got {value}")
        for name, known in (("glasses_styles", GLASSES_STYLES), ("headwear_kinds", HEADWEAR_KINDS),
                            ("occluder_kinds", OCCLUDER_KINDS)):
            value = getattr(self, name)
            if not value or any(v not in known for v in value):
                raise ValueError(f"{name}: expected a non-empty list of {list(known)}, got {list(value)}")
        low, high = self.occluder_distance
        if not (0.05 <= low <= high <= 0.95):
            raise ValueError(f"occluder_distance: expected 0.05 <= low <= high <= 0.95, got {[low, high]}")
        low, high = self.occluder_offset
        if not (0.0 <= low <= high <= 1.0):
            raise ValueError(f"occluder_offset: expected 0 <= low <= high <= 1, got {[low, high]}")
        return self

    @staticmethod
    def none() -> "AccessoryRanges":
        """Every probability 0 (no accessories)."""
        return AccessoryRanges(glasses=0.0, headwear=0.0, face_mask=0.0, occluder=0.0)


def sample_accessories(rig: FaceRig, rest: np.ndarray, camera_position: np.ndarray, skin_tone: tuple[float, ...],
                       ranges: AccessoryRanges, rng: np.random.Generator
                       ) -> tuple[tuple[AttachedMesh, ...], dict[str, Any]]:
    """The accessories of one sequence and a JSON-ready record of them.

    rest: (V, 3) rest vertices (identity applied); camera_position: (3,) world position of the first
    camera (occluders go between it and the face); skin_tone: the hand's albedo. Every item's draw
    happens whether or not it is worn, so one probability never shifts another item's randomness.
    """
    draws = rng.uniform(size=5)
    seeds = rng.integers(0, 2**63 - 1, size=4)
    out: list[AttachedMesh] = []
    record: dict[str, Any] = {}
    fit = None
    if draws[0] < ranges.glasses or draws[1] < ranges.headwear or draws[2] < ranges.face_mask or \
            draws[3] < ranges.occluder:
        fit = HeadFit.of(rig, rest)
    if fit is not None and draws[0] < ranges.glasses:
        g = np.random.default_rng(seeds[0])
        style = ranges.glasses_styles[int(g.integers(len(ranges.glasses_styles)))]
        sun = bool(draws[4] < ranges.sunglasses)
        out.extend(make_glasses(fit, g, style, sun))
        record["glasses"] = {"style": style, "sunglasses": sun}
    if fit is not None and draws[1] < ranges.headwear:
        g = np.random.default_rng(seeds[1])
        kind = ranges.headwear_kinds[int(g.integers(len(ranges.headwear_kinds)))]
        out.append(make_headwear(fit, g, kind))
        record["headwear"] = kind
    if fit is not None and draws[2] < ranges.face_mask:
        mask = make_mask(fit, np.random.default_rng(seeds[2]))
        if mask is not None:
            out.append(mask)
            record["face_mask"] = True
    if fit is not None and draws[3] < ranges.occluder:
        g = np.random.default_rng(seeds[3])
        kind = ranges.occluder_kinds[int(g.integers(len(ranges.occluder_kinds)))]
        out.append(make_occluder(fit, camera_position, g, kind, tuple(skin_tone), ranges.occluder_distance,
                                   ranges.occluder_offset))
        record["occluder"] = kind
    return tuple(out), record
