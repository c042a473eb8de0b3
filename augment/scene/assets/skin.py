"""Per-identity skin maps in UV space: albedo from melanin and haemoglobin layers, roughness (a wet lid
margin included), pores.

``skin_maps`` rasterises the rig's skin and lip triangles into a UV atlas, evaluates face regions at
each texel's rest position (so every rig gets the same regions whatever its layout) and returns
plain arrays; render/mitsuba.py turns them into bitmap textures.

Albedo = tone * exp(-(dm * MELANIN + dh * HAEMOGLOBIN)) per channel, where ``tone`` is the drawn
mean skin albedo, dm a melanin excess (mottling, darker around the eyes, freckles, moles) and dh a
blood excess (cheeks, nose, ears, lips). The absorption colours are relative linear-RGB optical
densities: eumelanin falls with wavelength (~lambda^-3), oxy-haemoglobin absorbs green and blue.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import portable
from ...rig.model import PART_ID, FaceRig
from ..model import HairStyle, Material
from .hair_paint import hair_paint
from .regions import (brow_weight, gaussian_blobs, interocular, lid_margin_weight, lip_weight, smoothstep,
                      value_noise)
from .uvraster import dilate, rasterize_uv

MELANIN = np.array([0.6, 1.0, 1.8], np.float32)
HAEMOGLOBIN = np.array([0.12, 1.0, 0.85], np.float32)
SKIN_TEXELS = 1024  # texels per UV tile side
MIN_TEXELS = 256
TEXELS_PER_PIXEL = 3.0
"""Texels per UV tile side per pixel of image side in ``texels_for``: a face fills at most ~0.65 of the
image side in the shipped framings (the landmark box of recipes/sim2real.yaml at distance 0.8) and a
texel covers ~0.30 mm of ICT's face at 1024 (0.40 mm on the built-in head), so 3 texels per image pixel
keep a texel under half a pixel of the nearest face on both rigs."""
TEXTURED_PARTS = ("skin", "lips")
WET_ROUGHNESS = 0.08  # principled roughness of the wet lid margin


@dataclass(frozen=True)
class SkinMaps:
    """UV-space skin textures of one identity; rows run along +v from ``origin[1]``."""

    albedo: np.ndarray
    """(H, W, 3) float32 linear albedo."""
    roughness: np.ndarray
    """(H, W) float32 principled roughness."""
    height: np.ndarray
    """(H, W) float32 bump height in [-1, 1] (pores; 0 is the surface)."""
    origin: tuple[int, int]
    """(u0, v0) UV corner of the atlas."""
    tiles: tuple[int, int]
    """(tiles_u, tiles_v): the atlas spans [u0, u0 + tiles_u) x [v0, v0 + tiles_v)."""
    parts: tuple[str, ...] = TEXTURED_PARTS
    """Rig parts whose UVs index these maps."""
    bump_scale: float = 0.0
    """Strength of the bump map (0 turns it off)."""


def _melanin(p: np.ndarray, lm: np.ndarray, mat: Material, rng: np.random.Generator) -> np.ndarray:
    """(N,) melanin excess at texel positions ``p``: mottling, periorbital darkening, freckles, moles."""
    iod = interocular(lm)
    dm = 2.5 * mat.mottling * value_noise(p, rng, 0.03)
    under_eyes = np.stack([lm[36:42].mean(0), lm[42:48].mean(0)]) + np.array([0.0, -0.004, 0.0])
    dm += 0.12 * gaussian_blobs(p, under_eyes, 0.2 * iod)
    cheeks_nose = np.stack([lm[30], (lm[1] + lm[31]) / 2, (lm[15] + lm[35]) / 2])
    region = np.clip(gaussian_blobs(p, cheeks_nose, 0.55 * iod), 0, 1)
    spots = value_noise(p, rng, 0.0035, octaves=1, waves=8)
    dm += mat.freckles * 0.9 * region * smoothstep(0.35, 0.55, spots)
    n_moles = int(rng.poisson(mat.moles))
    centres = p[rng.integers(len(p), size=n_moles)] if len(p) and n_moles else np.zeros((0, 3))
    radii = rng.uniform(0.0008, 0.002, size=n_moles)
    for c, r in zip(centres, radii):
        dm += 1.6 * smoothstep(r, 0.6 * r, portable.norm(p - c, axis=1))
    return dm.astype(np.float32)


def _haemoglobin(p: np.ndarray, lm: np.ndarray, mat: Material, rng: np.random.Generator) -> np.ndarray:
    """(N,) blood excess: cheeks (``cheek_strength``), nose tip, ears (the head's sides), low noise."""
    iod = interocular(lm)
    front = p[:, 2] > lm[:, 2].min() - 0.02
    cheeks = np.stack([(lm[j] + lm[n] + lm[e].mean(0)) / 3.0 for j, n, e in ((1, 31, slice(36, 42)),
                                                                              (15, 35, slice(42, 48)))])
    dh = 2.2 * mat.cheek_strength * gaussian_blobs(p, cheeks, 0.33 * iod) * front
    dh += 0.35 * gaussian_blobs(p, lm[30:31], 0.18 * iod)
    half = float(np.abs(lm[[0, 16], 0]).max())
    ears = np.array([[s * 1.12 * half, lm[0, 1] + 0.01, lm[0, 2] - 0.035] for s in (1.0, -1.0)], np.float32)
    dh += 0.3 * gaussian_blobs(p, ears, 0.018)
    dh += 0.15 * value_noise(p, rng, 0.012, octaves=2)
    return dh.astype(np.float32)


def _pores(p: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(N,) height in [-1, 1]: pits about 0.5 mm apart on a fine grain."""
    pits = smoothstep(0.3, 0.7, value_noise(p, rng, 0.0012, octaves=1, waves=8))
    grain = value_noise(p, rng, 0.0005, octaves=1, waves=6)
    return np.clip(0.3 * grain - pits, -1.0, 1.0).astype(np.float32)


def skin_maps(rig: FaceRig, rest: np.ndarray, mat: Material, rng: np.random.Generator,
              texels: int = SKIN_TEXELS, hair: HairStyle | None = None) -> SkinMaps:
    """The identity's skin maps. rest: (V, 3) rest vertices (m); texels: per UV tile side; hair: the
    style whose scalp and stubble are painted in (``hair_paint``; None: none)."""
    tris = np.flatnonzero(np.isin(rig.triangle_parts, [PART_ID[p] for p in TEXTURED_PARTS]))
    atlas = rasterize_uv(rig.triangle_uvs[tris], texels)
    m = atlas.covered
    p = atlas.interpolate(rest[rig.triangles[tris]].astype(np.float32)).astype(np.float32)
    lm = rest[rig.landmarks].astype(np.float32)
    part = rig.triangle_parts[tris][atlas.triangle[m]]
    tone = np.asarray(mat.skin_tone, np.float32)
    dens = _melanin(p, lm, mat, rng)[:, None] * MELANIN + _haemoglobin(p, lm, mat, rng)[:, None] * HAEMOGLOBIN
    albedo = tone * portable.exp(-(dens - np.median(dens, axis=0))).astype(np.float32)  # the median texel keeps the tone
    has_lips = bool((part == PART_ID["lips"]).any())
    # the lip contour's smooth weight rounds off a coarse lips part's triangle edges
    lips = np.maximum((part == PART_ID["lips"]).astype(np.float32), lip_weight(p, lm)) if has_lips else lip_weight(p, lm)
    lip_col = np.asarray(mat.lip_tint, np.float32) * (1 + mat.mottling * 2 * value_noise(p, rng, 0.004))[:, None]
    albedo = albedo * (1 - lips[:, None]) + lip_col * lips[:, None]
    brow, along = brow_weight(p, lm)
    strands = 0.5 + 0.5 * value_noise(p * np.array([1.0, 4.0, 1.0], np.float32), rng, 0.0016, octaves=2)
    brow = np.clip(mat.brow_density * brow * smoothstep(0.25, 0.6, strands + 0.25 * (1 - along)), 0, 1)
    albedo = albedo * (1 - brow[:, None]) + np.asarray(mat.brow_color, np.float32) * brow[:, None]
    tzone = gaussian_blobs(p, np.stack([lm[27], (lm[19] + lm[24]) / 2 + [0, 0.02, 0], lm[30]]), 0.35 * interocular(lm))
    rough = mat.skin_roughness * (1 - 0.35 * mat.oiliness * np.clip(tzone, 0, 1))
    rough = np.where(lips > 0.5, 0.3, rough) * (1 - brow) + 0.95 * brow
    wet = lid_margin_weight(p, lm)  # tear film on the lid margin: a thin glossy band
    rough = rough * (1 - wet) + WET_ROUGHNESS * wet
    height = _pores(p, rng) * (1 - brow) * (1 - lips) * (1 - wet)
    paint, paint_col = hair_paint(rig, rest, p, hair)
    albedo = albedo * (1 - paint[:, None]) + paint_col * paint[:, None]
    rough = rough * (1 - paint) + 0.6 * paint
    height = height * (1 - paint)
    h, w = m.shape
    maps = []
    for values in (np.clip(albedo, 0.0, 1.0), np.clip(rough, 0.05, 1.0)[:, None], height[:, None]):
        img = np.zeros((h, w, values.shape[1]), np.float32)
        img[m] = values
        maps.append(dilate(img, m))
    return SkinMaps(maps[0], maps[1][..., 0], maps[2][..., 0], atlas.origin, atlas.tiles,
                    bump_scale=float(mat.pore_depth))


def texels_for(image_side: int) -> int:
    """Texels per UV tile side of the skin maps for images ``image_side`` pixels across: the smallest
    power of two of at least ``TEXELS_PER_PIXEL`` per pixel, from ``MIN_TEXELS`` to ``SKIN_TEXELS``.
    Finer maps add nothing to such images (Mitsuba's bitmap has no mipmaps: they only alias into
    noise) and cost scene-build time in proportion to their texel count."""
    need = TEXELS_PER_PIXEL * int(image_side)
    side = MIN_TEXELS
    while side < min(need, SKIN_TEXELS):
        side *= 2
    return side


def downsample(maps: SkinMaps, levels: int) -> SkinMaps:
    """The maps box-filtered to 2**levels times fewer texels per side (a mip level of them). The height
    is averaged too, so the bump keeps only what the coarser texels resolve (its slope is per UV unit,
    so the bump scale stays)."""
    if levels <= 0:
        return maps
    f = 2 ** levels

    def box(a: np.ndarray) -> np.ndarray:
        h, w = a.shape[0] // f, a.shape[1] // f
        return a[:h * f, :w * f].reshape(h, f, w, f, *a.shape[2:]).mean(axis=(1, 3)).astype(np.float32)

    return SkinMaps(box(maps.albedo), box(maps.roughness), box(maps.height), maps.origin, maps.tiles, maps.parts,
                    maps.bump_scale)


FITZPATRICK_ITA = (55.0, 41.0, 28.0, 10.0, -30.0)  # ITA degrees bounding types I | II | ... | VI


def ita_degrees(albedo: np.ndarray) -> np.ndarray:
    """(N,) individual typology angle atan((L* - 50) / b*) in degrees of (N, 3) linear-sRGB albedos (D65)."""
    rgb = np.atleast_2d(np.asarray(albedo, np.float64))
    xyz = portable.matmul(rgb, np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]).T)
    xyz /= np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > (6 / 29) ** 3, portable.exp(portable.log(np.maximum(xyz, 1e-300)) / 3), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    lightness, b = 116 * f[:, 1] - 16, 200 * (f[:, 1] - f[:, 2])
    return np.degrees(portable.atan2(lightness - 50, b))


def fitzpatrick_type(albedo: np.ndarray) -> np.ndarray:
    """(N,) Fitzpatrick type 1-6 from the ITA of (N, 3) linear albedos (Chardon et al. 1991 bands)."""
    ita = ita_degrees(albedo)
    return 1 + np.sum(ita[:, None] < np.asarray(FITZPATRICK_ITA)[None, :], axis=1)
