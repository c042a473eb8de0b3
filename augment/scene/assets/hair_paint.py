"""Hair painted into the skin maps: the scalp under the strands and stubble (pure numpy).

Strand geometry is what costs render time (every ray crosses the ribbons' triangles,
benchmarks/render/hair_cost.py), so the skin under the scalp hair, a beard or a moustache takes the
hair's colour where the roots grow: the gaps between fewer, wider strands then show hair, not bare
skin, as dense real hair does. Stubble (0.5-2 mm) is far below a pixel at the rendered sizes and is only painted: a
stipple of dark dots in the beard region, no strands.

The colour is the diffuse look of a fibre of the strands' melanins (the absorption coefficients of
Mitsuba's ``hair`` BSDF, d'Eon et al. 2011), darkened as the shaded underside of a hair layer is.
The noise comes from its own stream of the style's seed, so painting draws nothing from the
appearance generator and a bald head's maps are unchanged.
"""

from __future__ import annotations

import numpy as np

from ... import portable
from ...rig.model import PART_ID, FaceRig
from ..model import HairStyle
from .hair import FACIAL_CLASS, HAIR_CLASS, beard_weight, head_frame, scalp_weight
from .regions import smoothstep, value_noise

EUMELANIN_SIGMA_A = np.array([0.419, 0.697, 1.37], np.float32)
"""Absorption per unit eumelanin concentration (RGB, per fibre diameter; Mitsuba ``hair``)."""
PHEOMELANIN_SIGMA_A = np.array([0.187, 0.4, 1.05], np.float32)
"""Absorption per unit pheomelanin concentration."""
GREY_ALBEDO = 0.55
"""Albedo of unpigmented (white) strands as paint."""
SCALP_SHADE = 0.6
"""How bright the painted scalp is against a lit strand (the scalp lies in the hair's shadow)."""
STUBBLE_DENSITY = 0.55
"""Largest share of a stubble texel that is hair colour (the rest is the skin between the dots)."""
BEARD_SHARE = 0.8
"""Share of hair colour on the skin under a beard or moustache (the edge stays soft)."""
PAINT_SEED = 4
"""Stream of the style's seed that drives the paint noise (grow_hair uses 1-3)."""


def hair_albedo(style: HairStyle) -> np.ndarray:
    """(3,) float32 linear diffuse albedo of the style's strands, grey strands mixed in."""
    sigma = style.eumelanin * EUMELANIN_SIGMA_A + style.pheomelanin * PHEOMELANIN_SIGMA_A
    pigmented = portable.exp(-1.6 * np.asarray(sigma))
    return ((1 - style.grey_fraction) * pigmented + style.grey_fraction * GREY_ALBEDO).astype(np.float32)


def hair_paint(rig: FaceRig, rest: np.ndarray, points: np.ndarray, style: HairStyle | None
               ) -> tuple[np.ndarray, np.ndarray]:
    """((N,) 0..1 share of hair colour, (N, 3) float32 that colour) at (N, 3) rest ``points`` of the
    skin maps. The share is zero everywhere for None, or a style with neither scalp nor facial hair."""
    weight = np.zeros(len(points), np.float32)
    colour = np.zeros((len(points), 3), np.float32)
    if style is None:
        return weight, colour
    rest = np.asarray(rest, np.float64)
    p = np.asarray(points, np.float64)
    f = head_frame(rig, rest)
    rng = np.random.default_rng([style.seed, PAINT_SEED])
    if style.family != "none" and style.length_m > 0:
        # a ragged hairline: the paint fades below the strands' own 1 cm ramp, in patches
        patches = 0.5 + 0.5 * value_noise(p.astype(np.float32), rng, 0.006, octaves=2)
        scalp = scalp_weight(p, f)
        weight = scalp * smoothstep(0.2, 0.7, patches + scalp - 0.3)
        colour[:] = SCALP_SHADE * hair_albedo(style)
    lm = rest[rig.landmarks]
    if style.facial in ("beard", "moustache"):
        under = BEARD_SHARE * beard_weight(p, lm, f, style.facial == "moustache")
        colour[under > weight] = SCALP_SHADE * hair_albedo(style)
        weight = np.maximum(weight, under)
    if style.facial == "stubble":
        dots = smoothstep(0.0, 0.5, value_noise(p.astype(np.float32), rng, 0.0009, octaves=1, waves=10))
        stubble = STUBBLE_DENSITY * beard_weight(p, lm, f, False) * (0.4 + 0.6 * dots)
        colour[stubble > weight] = hair_albedo(style)
        weight = np.maximum(weight, stubble)
    return np.clip(weight, 0.0, 1.0).astype(np.float32), colour


def painted_hair_class(rig: FaceRig, rest: np.ndarray, style: HairStyle | None) -> np.ndarray:
    """(F,) uint8 segmentation class of the skin triangles of ``rig`` that lie mostly under painted
    scalp hair (``HAIR_CLASS``), beard or moustache (``FACIAL_CLASS``); 0 elsewhere. Their pixels show
    hair colour between the strands, so the label pass gives them the hair's class."""
    out = np.zeros(len(rig.triangles), np.uint8)
    if style is None:
        return out
    skin = rig.triangle_parts == PART_ID["skin"]
    rest = np.asarray(rest, np.float64)
    centroid = (rest[rig.triangles[:, 0]] + rest[rig.triangles[:, 1]] + rest[rig.triangles[:, 2]]) / 3.0
    f = head_frame(rig, rest)
    if style.facial in ("beard", "moustache"):
        beard = beard_weight(centroid, rest[rig.landmarks], f, style.facial == "moustache")
        out[skin & (BEARD_SHARE * beard > 0.5)] = FACIAL_CLASS
    if style.family != "none" and style.length_m > 0:
        out[skin & (scalp_weight(centroid, f) > 0.5)] = HAIR_CLASS
    return out
