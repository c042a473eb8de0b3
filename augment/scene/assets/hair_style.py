"""How hair styles are drawn per sequence: the recipe's ``scene.ranges.hair`` and its sampler.

Colour comes from the two melanins of the hair fibre (Mitsuba's ``hair`` BSDF, after d'Eon et al.
2011): eumelanin (brown-black) is drawn log-uniformly, pheomelanin (red) mostly low with a small
chance of red hair; greying with age replaces a growing fraction of strands by unpigmented ones.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ... import portable
from ..model import FACIAL_HAIR, HAIR_FAMILIES, HairStyle, Real

Pair = tuple[Real, Real]

# family: nominal (length m, coverage layers, curl radius m, curl period m, clumping)
FAMILY_DEFAULTS = {"none": (0.0, 0.0, 0.0, 0.02, 0.0), "buzz": (0.006, 1.5, 0.0, 0.02, 0.0),
                   "short": (0.045, 3.0, 0.0, 0.02, 0.3), "medium": (0.12, 3.0, 0.0, 0.02, 0.45),
                   "long": (0.26, 3.0, 0.0, 0.02, 0.5), "curly": (0.12, 3.0, 0.006, 0.025, 0.6),
                   "coily": (0.05, 4.0, 0.0025, 0.007, 0.3), "tied": (0.14, 3.0, 0.0, 0.02, 0.3)}


class HairRanges(BaseModel):
    """How each sequence's hair is drawn (the recipe's ``scene.ranges.hair``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    probability: Real = Field(0.5, ge=0.0, le=1.0)
    """Probability that a sequence's head gets hair geometry at all (else bald, brows only painted).
    Half the heads by default: over the default style mix a hair frame costs 1.6x (ICT) to 2.0x (built-in
    head) a bare one at 256^2 / 64 spp (buzz and short 1.2-1.5x, coily and beards 1.6-2.6x;
    benchmarks/render/hair_cost.py, BENCHMARKS.md), so the mean frame about 1.3-1.5x."""
    families: dict[str, Real] = Field(default_factory=lambda: {
        "buzz": 0.12, "short": 0.3, "medium": 0.2, "long": 0.15, "curly": 0.1, "coily": 0.08, "tied": 0.05})
    """Relative weights of the scalp styles (none, buzz, short, medium, long, curly, coily, tied)."""
    length_scale: Pair = (0.7, 1.4)
    """Factor on the family's nominal strand length, log-uniform."""
    coverage: Pair = (2.0, 4.0)
    """Mean strand layers over the scalp, uniform (more is denser)."""
    clumping: Pair = (0.6, 1.4)
    """Factor on the family's nominal clumping (clipped to 1), uniform."""
    eumelanin: Pair = (0.15, 9.0)
    """Eumelanin concentration, log-uniform (0.3 blond, 1.3 brown, 8 black)."""
    red_probability: Real = Field(0.06, ge=0.0, le=1.0)
    """Probability of red hair: pheomelanin 1-4 and eumelanin at most 0.8 (else pheomelanin 0.05-0.5)."""
    grey_probability: Real = Field(0.2, ge=0.0, le=1.0)
    """Probability that a head is greying; its grey fraction is then uniform in (0, 1)."""
    brow_strands: tuple[int, int] = (200, 500)
    """Strands per eyebrow, uniform integer (0, 0: no brow geometry)."""
    facial: dict[str, Real] = Field(default_factory=lambda: {"none": 0.65, "stubble": 0.15, "moustache": 0.05,
                                                             "beard": 0.15})
    """Relative weights of the facial hair kinds (none, stubble, moustache, beard)."""
    beard_length_m: Pair = (0.004, 0.025)
    """Length of moustache and beard strands, log-uniform (stubble is 0.5-2 mm)."""

    @model_validator(mode="after")
    def _check(self) -> "HairRanges":
        for name, allowed in (("families", HAIR_FAMILIES), ("facial", FACIAL_HAIR)):
            weights = getattr(self, name)
            bad = [k for k in weights if k not in allowed]
            if bad:
                raise ValueError(f"{name}: unknown keys {bad}; expected some of {list(allowed)}")
            if any(w < 0 or not math.isfinite(w) for w in weights.values()) or sum(weights.values()) <= 0:
                raise ValueError(f"{name}: weights must be finite, >= 0 and not all 0, got {weights}")
        for name in ("length_scale", "coverage", "clumping", "eumelanin", "beard_length_m", "brow_strands"):
            lo, hi = getattr(self, name)
            if lo > hi or lo < 0:
                raise ValueError(f"{name}: expected 0 <= low <= high, got {[lo, hi]}")
        return self


def _choice(weights: dict[str, float], rng: np.random.Generator) -> str:
    keys = list(weights)
    w = np.array([weights[k] for k in keys], np.float64)
    return keys[int(np.searchsorted(np.cumsum(w), rng.uniform(0, float(np.cumsum(w)[-1])), side="right").clip(0, len(keys) - 1))]


def _log_uniform(pair: tuple[float, float], rng: np.random.Generator) -> float:
    return float(portable.exp(rng.uniform(*portable.log([max(pair[0], 1e-9), max(pair[1], 1e-9)]))))


def sample_hair_style(rng: np.random.Generator, r: HairRanges) -> HairStyle | None:
    """A hair style drawn from ``r`` (None: no hair). The same number of values is drawn either way,
    so what is drawn after it does not depend on the outcome."""
    on = float(rng.uniform()) < r.probability
    family = _choice(r.families, rng)
    length, coverage, curl_r, curl_p, clump = FAMILY_DEFAULTS[family]
    scale = _log_uniform(r.length_scale, rng)
    cover = float(rng.uniform(*r.coverage))
    clumping = min(1.0, clump * float(rng.uniform(*r.clumping)))
    eu = _log_uniform(r.eumelanin, rng)
    red = float(rng.uniform()) < r.red_probability
    pheo = float(rng.uniform(1.0, 4.0)) if red else _log_uniform((0.05, 0.5), rng)
    grey = float(rng.uniform()) if float(rng.uniform()) < r.grey_probability else 0.0
    brows = int(rng.integers(r.brow_strands[0], r.brow_strands[1] + 1))
    facial = _choice(r.facial, rng)
    beard = _log_uniform(r.beard_length_m, rng)
    stubble = float(rng.uniform(0.0005, 0.002))
    parting, fringe, seed = float(rng.uniform(-1, 1)), float(rng.uniform()) ** 2, int(rng.integers(0, 2**31 - 1))
    if not on:
        return None
    return HairStyle(family=family, length_m=length * scale, coverage=cover if family != "none" else 0.0,
                     curl_radius_m=curl_r * scale ** 0.5, curl_period_m=curl_p, clumping=clumping, parting=parting,
                     fringe=fringe, eumelanin=min(eu, 0.8) if red else eu, pheomelanin=pheo, grey_fraction=grey,
                     brow_strands=brows, facial=facial, facial_length_m=stubble if facial == "stubble" else beard,
                     seed=seed)
