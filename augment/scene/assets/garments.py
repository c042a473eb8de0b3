"""Garments as plain data: the recipe's ``scene.ranges.body``, neckline shapes and fabric textures.

A garment is the part of the body surface (``scene.assets.body``) below its neckline, pushed out by
the fabric's thickness. The body surface is parameterised per column by ``s``: -1 at the rig's
neck ring, 0 at the collar ring (base of the neck), 0..1 over the shoulder and the top of the chest,
1..2 down the torso. A neckline is ``s`` as a function of the column angle theta (0 = front).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ... import portable
from ..model import RGB, Real

GARMENTS = ("crew", "v_neck", "scoop", "collar", "turtleneck", "hoodie")
PATTERNS = ("solid", "heather", "stripes", "checks", "dots")
# Muted clothing colours, linear RGB (black, charcoal, grey, off-white, navy, denim blue, burgundy,
# red, forest green, olive, beige, brown, mustard, dusty pink).
DEFAULT_COLORS: tuple[tuple[float, float, float], ...] = (
    (0.02, 0.02, 0.022), (0.06, 0.06, 0.065), (0.25, 0.25, 0.25), (0.75, 0.74, 0.70), (0.02, 0.03, 0.09),
    (0.10, 0.17, 0.32), (0.17, 0.02, 0.04), (0.50, 0.04, 0.04), (0.03, 0.12, 0.05), (0.16, 0.17, 0.06),
    (0.55, 0.45, 0.32), (0.16, 0.08, 0.04), (0.60, 0.40, 0.06), (0.65, 0.38, 0.40))
# family: (neckline base s, front depth in s, V half-width in radians (0: rounded), thickness m)
_FAMILY = {"crew": (0.1, 0.35, 0.0, 0.003), "v_neck": (0.12, 1.45, 0.75, 0.003), "scoop": (0.35, 0.9, 0.0, 0.0025),
           "collar": (-0.45, 1.3, 0.45, 0.003), "turtleneck": (-0.7, 0.1, 0.0, 0.006), "hoodie": (0.05, 0.3, 0.0, 0.01)}
TEXELS = 64
"""Side of a fabric texture tile in texels."""


def _weights(value: dict[str, float], known: tuple[str, ...], name: str) -> None:
    unknown = sorted(set(value) - set(known))
    if unknown:
        raise ValueError(f"{name}: unknown {unknown}, expected some of {list(known)}")
    if any(not math.isfinite(w) or w < 0 for w in value.values()) or sum(value.values()) <= 0:
        raise ValueError(f"{name}: weights must be finite, >= 0 and not all 0, got {value}")


class BodyRanges(BaseModel):
    """Neck, shoulders and torso in a garment below the head (the recipe's ``scene.ranges.body``).

    On by default: a cut-off head on a backdrop is the first thing that gives a synthetic face away;
    its memory cost is ~1 %, its time cost is measured in BENCHMARKS.md (realism, body rows)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    probability: Real = 1.0
    """Chance that a sequence's subject has a body (0: the bare head, exactly as without this feature)."""
    garments: dict[str, float] = Field(default_factory=lambda: {
        "crew": 3.0, "v_neck": 2.0, "scoop": 1.0, "collar": 2.0, "turtleneck": 1.0, "hoodie": 2.0})
    """Relative weights of the garment families (crew, v_neck, scoop, collar, turtleneck, hoodie)."""
    patterns: dict[str, float] = Field(default_factory=lambda: {
        "solid": 3.0, "heather": 2.0, "stripes": 1.5, "checks": 1.0, "dots": 0.5})
    """Relative weights of the fabric patterns (solid, heather, stripes, checks, dots)."""
    colors: tuple[RGB, ...] = DEFAULT_COLORS
    """Palette of garment colours (linear RGB); a garment takes one (and a second for its pattern)."""
    color_jitter: Real = 0.15
    """Relative standard deviation applied to a drawn colour per channel."""
    shoulder_width: tuple[Real, Real] = (2.5, 3.1)
    """Shoulder width (tip to tip) as a multiple of the jaw width (landmarks 0 to 16), uniform."""
    neck_length: tuple[Real, Real] = (0.55, 0.8)
    """Chin to the front of the neck's base as a multiple of the jaw width, uniform."""

    @model_validator(mode="after")
    def _check(self) -> "BodyRanges":
        if not 0.0 <= self.probability <= 1.0:
            raise ValueError(f"probability must be in [0, 1], got {self.probability}")
        _weights(self.garments, GARMENTS, "garments")
        _weights(self.patterns, PATTERNS, "patterns")
        if not self.colors or any(not all(0.0 <= c <= 1.0 for c in rgb) for rgb in self.colors):
            raise ValueError("colors: expected one or more [r, g, b] in [0, 1]")
        if not 0.0 <= self.color_jitter <= 1.0:
            raise ValueError(f"color_jitter must be in [0, 1], got {self.color_jitter}")
        for name, (lo, hi) in (("shoulder_width", (1.5, 5.0)), ("neck_length", (0.2, 1.5))):
            a, b = getattr(self, name)
            if not lo <= a <= b <= hi:
                raise ValueError(f"{name}: expected low <= high within [{lo}, {hi}], got [{a}, {b}]")
        return self


def pick(weights: dict[str, float], rng: np.random.Generator) -> str:
    """One key of ``weights`` drawn in proportion to its weight (keys in sorted order, so the draw
    does not depend on how the recipe listed them)."""
    names = sorted(weights)
    p = np.array([weights[n] for n in names], np.float64)
    return names[int(rng.choice(len(names), p=p / p.sum()))]


def _wrap(theta: np.ndarray) -> np.ndarray:
    return (theta + np.pi) % (2 * np.pi) - np.pi


def neckline(family: str, theta: np.ndarray) -> np.ndarray:
    """(K,) body parameter ``s`` of the garment's upper edge at column angles ``theta`` (K,)."""
    base, depth, v_half, _ = _FAMILY[family]
    if v_half > 0:
        front = np.clip(1.0 - np.abs(_wrap(theta)) / v_half, 0.0, 1.0)
    else:
        front = np.clip(portable.cos(theta), 0.0, 1.0) ** 2
    return base + depth * front


def thickness(family: str, theta: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(K, R) metres the fabric stands off the skin at columns ``theta`` (K,) and body parameters
    ``s`` (K, R); a hoodie's hood lies bunched on the upper back."""
    t = np.full(s.shape, _FAMILY[family][3])
    if family == "hoodie":
        back = portable.exp(-np.minimum((_wrap(theta - np.pi) / 0.9) ** 2, 700.0))[:, None]
        t = t + 0.035 * back * portable.exp(-np.minimum(((s - 0.3) / 0.35) ** 2, 700.0))
    return t


def _periodic_noise(rng: np.random.Generator, x: np.ndarray, y: np.ndarray, waves: int = 6) -> np.ndarray:
    """Smooth noise in about [-1, 1] that tiles on the unit square (integer frequencies)."""
    out = np.zeros_like(x)
    for _ in range(waves):
        fx, fy = rng.integers(-4, 5, size=2)
        out += portable.sin_approx(2 * np.pi * (fx * x + fy * y) + rng.uniform(0, 2 * np.pi))
    return out / np.sqrt(waves / 2)


def fabric_texture(pattern: str, color: np.ndarray, color2: np.ndarray, rng: np.random.Generator,
                   texels: int = TEXELS) -> np.ndarray:
    """(texels, texels, 3) float32 linear-RGB tile of a fabric ``pattern`` in ``color`` (3,) and ``color2`` (3,)."""
    y, x = (np.mgrid[0:texels, 0:texels] + 0.5) / texels
    if pattern == "stripes":
        m = (portable.sin(2 * np.pi * (y * int(rng.integers(1, 4)))) > rng.uniform(-0.6, 0.6)).astype(np.float64)
    elif pattern == "checks":
        m = 0.5 * ((portable.sin(2 * np.pi * 2 * x) > 0).astype(np.float64) + (portable.sin(2 * np.pi * 2 * y) > 0))
    elif pattern == "dots":
        n = int(rng.integers(3, 7))
        d = np.sqrt(((x * n) % 1 - 0.5) ** 2 + ((y * n) % 1 - 0.5) ** 2)
        m = (d < rng.uniform(0.12, 0.3)).astype(np.float64)
    elif pattern == "heather":
        m = np.clip(0.5 + 0.35 * _periodic_noise(rng, x, y), 0, 1) * 0.6
    else:
        m = np.zeros_like(x)
    weave = 1.0 + 0.05 * portable.sin_approx(2 * np.pi * texels / 2 * x) * portable.sin_approx(2 * np.pi * texels / 2 * y) \
        + rng.normal(0, 0.03, x.shape)
    img = (color[None, None] * (1 - m[..., None]) + color2[None, None] * m[..., None]) * weave[..., None]
    return np.clip(img, 0.0, 1.0).astype(np.float32)
