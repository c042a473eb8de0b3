"""Procedural per-vertex appearance (pure numpy): skin regions, iris/pupil, cornea window.

Everything is computed once per sequence on the rest mesh (identity applied, neutral expression) in
rig coordinates, so colours ride along with the vertices when they move. Regions come from the rig's
68 landmarks and part labels, not from a texture layout, so any rig (ICT with its UDIM tiles, the
built-in head) gets the same treatment.

Eyes: an eyeball's shell is the ``sclera`` part; inside an angular disc around the eye's forward axis
(+z) the shell is a transparent cornea (``cornea`` weight 1) through which the ``iris`` part shows.
Iris colour is made by angle from that axis: pupil (dark) inside ``pupil_fraction`` of the iris
radius, then iris with radial and angular variation and a darker limbal ring.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from matplotlib.path import Path as PolyPath

from ..rig.model import PART_ID, FaceRig
from ..scene.model import Material, Scene

LUMA = np.array([0.2126, 0.7152, 0.0722])  # linear sRGB luminance weights
IRIS_RADIUS_M = 0.0058  # human iris radius (~11.6 mm diameter)
OUTER_LIP = list(range(48, 60))  # iBUG outer lip contour


def smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def value_noise(points: np.ndarray, rng: np.random.Generator, scale_m: float, octaves: int = 3) -> np.ndarray:
    """(N,) smooth noise in about [-1, 1]: sums of random 3D sinusoids with wavelength ~``scale_m``."""
    out = np.zeros(len(points))
    amp, total = 1.0, 0.0
    for o in range(octaves):
        k = rng.normal(size=(6, 3))
        k *= (2 * np.pi / (scale_m / 2**o)) / np.linalg.norm(k, axis=1, keepdims=True)
        phase = rng.uniform(0, 2 * np.pi, size=6)
        out += amp * np.sin(points @ k.T + phase).mean(axis=1) * np.sqrt(2)
        total += amp
        amp *= 0.5
    return out / total


def _eye_frames(rest: np.ndarray, rig: FaceRig) -> list[tuple[np.ndarray, float, np.ndarray]]:
    """[(centre (3,), shell radius, mask of eye vertices (V,))] per eye, split by the sign of x."""
    eye_parts = np.isin(rig.vertex_parts, [PART_ID["sclera"], PART_ID["iris"], PART_ID["pupil"]])
    sclera = rig.vertex_parts == PART_ID["sclera"]
    frames = []
    for side in (1.0, -1.0):
        shell = sclera & (np.sign(rest[:, 0]) == side)
        if shell.sum() < 4:
            continue
        centre = 0.5 * (rest[shell].min(axis=0) + rest[shell].max(axis=0))
        radius = float(np.median(np.linalg.norm(rest[shell] - centre, axis=1)))
        frames.append((centre, radius, eye_parts & (np.sign(rest[:, 0]) == side)))
    return frames


def eye_angles(rest: np.ndarray, rig: FaceRig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per vertex: angle from its eye's +z axis (rad), azimuth about it (rad), iris angular radius (rad).

    Non-eye vertices get angle pi (far from any iris)."""
    theta = np.full(len(rest), np.pi)
    phi = np.zeros(len(rest))
    iris = np.full(len(rest), 0.4)
    for centre, radius, mask in _eye_frames(rest, rig):
        d = rest[mask] - centre
        r = np.linalg.norm(d, axis=1) + 1e-12
        theta[mask] = np.arccos(np.clip(d[:, 2] / r, -1, 1))
        phi[mask] = np.arctan2(d[:, 1], d[:, 0])
        iris[mask] = np.arcsin(min(1.0, IRIS_RADIUS_M / radius))
    return theta, phi, iris


def _lip_weight(rest: np.ndarray, rig: FaceRig, skin: np.ndarray) -> np.ndarray:
    """(V,) 0..1 weight of 'red of the lips' for skin vertices inside the outer lip contour."""
    lm = rest[rig.landmarks[OUTER_LIP]]
    poly = PolyPath(lm[:, :2])
    front = rest[:, 2] > lm[:, 2].min() - 0.012
    cand = skin & front
    inside = np.zeros(len(rest), dtype=bool)
    inside[cand] = poly.contains_points(rest[cand, :2])
    a, b = lm[:, :2], np.roll(lm[:, :2], -1, axis=0)
    p = rest[cand, :2][:, None, :]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(-1) / (ab * ab).sum(-1), 0, 1)
    dist = np.linalg.norm(p - (a + t[..., None] * ab), axis=-1).min(axis=1)
    w = np.zeros(len(rest))
    signed = np.where(inside[cand], dist, -dist)
    w[cand] = smoothstep(-0.0008, 0.0015, signed)
    return w


def _polyline_distance(points: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((N,) distance from 2D points to a 2D polyline (M, 2), (N,) arc position 0..1 of the nearest point)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(((points[:, None, :] - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0, 1)
    d = np.linalg.norm(points[:, None, :] - (a + t[..., None] * ab), axis=-1)
    seg = d.argmin(axis=1)
    return d.min(axis=1), (seg + t[np.arange(len(points)), seg]) / len(ab)


def _brow_weight(rest: np.ndarray, rig: FaceRig, skin: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(V,) eyebrow coverage on front-facing skin: a band along landmarks 17–21 / 22–26 (projected on
    the xy plane), thick at the inner end and thin at the tail, with hair-like noise."""
    lm = rest[rig.landmarks]
    front = skin & (rest[:, 2] > lm[17:27, 2].min() - 0.01)
    w = np.zeros(len(rest))
    idx = np.flatnonzero(front)
    iod = float(np.linalg.norm(lm[36:42].mean(0) - lm[42:48].mean(0))) or 0.06
    for brow, inner_first in ((lm[17:22], False), (lm[22:27], True)):
        dist, s = _polyline_distance(rest[idx, :2], brow[:, :2])
        pos = s if inner_first else 1.0 - s  # 0 at the inner end (towards the nose)
        half = iod * (0.11 - 0.065 * pos)   # ~7 mm half-width inside, ~3 mm at the tail
        w[idx] = np.maximum(w[idx], smoothstep(half, 0.6 * half, dist))
    hair = 0.75 + 0.25 * value_noise(rest, rng, 0.004, octaves=1)
    return np.clip(w * hair, 0.0, 1.0)


def vertex_appearance(rig: FaceRig, rest: np.ndarray, material: Material, rng: np.random.Generator
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """((V, 3) linear albedo, (V,) cornea transparency, (V,) skin roughness) for the rest mesh ``rest``
    (V, 3) metres. Roughness rises to 0.95 on the brows (hair is not shiny) and falls on the lips."""
    parts = rig.vertex_parts
    color = np.zeros((len(rest), 3))
    skin = parts == PART_ID["skin"]
    lm = rest[rig.landmarks]
    iod = float(np.linalg.norm(lm[36:42].mean(0) - lm[42:48].mean(0))) or 0.06

    base = np.asarray(material.skin_tone) * (1.0 + material.mottling * value_noise(rest, rng, 0.03))[:, None]
    cheeks = np.zeros(len(rest))
    for jaw, nose, eye in ((1, 31, slice(36, 42)), (15, 35, slice(42, 48))):
        c = (lm[jaw] + lm[nose] + lm[eye].mean(0)) / 3.0
        cheeks += np.exp(-np.sum((rest - c) ** 2, axis=1) / (2 * (0.3 * iod) ** 2))
    cheeks *= material.cheek_strength * (rest[:, 2] > lm[:, 2].min() - 0.02)
    base = base * (1 - cheeks[:, None]) + np.asarray(material.cheek_tint) * cheeks[:, None]
    lips_part = parts == PART_ID["lips"]
    lip_w = np.zeros(len(rest)) if lips_part.any() else _lip_weight(rest, rig, skin)
    base = base * (1 - lip_w[:, None]) + np.asarray(material.lip_tint) * lip_w[:, None]
    brow = material.brow_density * _brow_weight(rest, rig, skin, rng)
    base = base * (1 - brow[:, None]) + np.asarray(material.brow_color) * brow[:, None]
    color[skin] = base[skin]
    color[lips_part] = np.asarray(material.lip_tint) * (1.0 + 0.5 * material.mottling * value_noise(
        rest[lips_part], rng, 0.01))[:, None]

    theta, phi, iris_r = eye_angles(rest, rig)
    rel = theta / iris_r  # 0 at the pupil centre, 1 at the limbus
    stria = 0.5 + 0.5 * np.sin(23 * phi + 4 * rng.uniform() + 3 * np.sin(7 * phi))
    iris_col = np.asarray(material.iris_color)[None, :] * (
        1 + material.iris_variation * (stria[:, None] - 0.5) + 0.6 * material.iris_variation * (0.6 - rel)[:, None])
    iris_col *= (1 - 0.6 * smoothstep(0.8, 1.0, rel))[:, None]  # limbal ring
    pupil = smoothstep(material.pupil_fraction + 0.05, material.pupil_fraction - 0.05, rel)
    sclera_col = np.asarray(material.sclera_color) * (1 - 0.15 * smoothstep(1.5, 3.0, rel))[:, None]
    iris_mask = rel < 1.05
    eye_col = np.where(iris_mask[:, None], iris_col * (1 - pupil[:, None]) + 0.005 * pupil[:, None], sclera_col)
    for part in ("sclera", "iris"):
        m = parts == PART_ID[part]
        color[m] = eye_col[m] if part == "iris" else sclera_col[m]
    color[parts == PART_ID["pupil"]] = 0.005
    flat = {"teeth": material.teeth_color, "gums_tongue": material.gums_color,
            "mouth_interior": material.mouth_color, "eyelashes": material.eyelash_color,
            "other": material.skin_tone, "eye_overlay": (0.0, 0.0, 0.0)}
    for part, col in flat.items():
        color[parts == PART_ID[part]] = col
    cornea = np.where(parts == PART_ID["sclera"], smoothstep(1.08, 0.98, rel), 0.0)
    rough = material.skin_roughness * (1 - brow) + 0.95 * brow
    rough = rough * (1 - lip_w) + 0.3 * lip_w
    rough = np.where(lips_part, 0.3, rough)
    return (np.clip(color, 0.0, 1.0).astype(np.float32), cornea.astype(np.float32),
            np.clip(rough, 0.05, 1.0).astype(np.float32))


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(V, 3) unit area-weighted vertex normals of a triangle mesh (zero-area corners ignored)."""
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    fn = np.cross(b - a, c - a)
    n = np.zeros_like(vertices, dtype=np.float64)
    for i in range(3):
        idx = triangles[:, i]
        for k in range(3):
            n[:, k] += np.bincount(idx, weights=fn[:, k], minlength=len(vertices))
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return (n / np.where(length < 1e-20, 1.0, length)).astype(np.float32)


LASH_MASK_WIDTH = 2048   # texels across one UV tile of the eyelash strand mask
LASH_STRANDS = 160       # strands across one UV tile (u runs along the eyelid)


@lru_cache(maxsize=1)
def lash_mask() -> np.ndarray:
    """(2, LASH_MASK_WIDTH) 0/1 eyelash strand opacity: row 0 for v >= 0.5 (ICT's upper lashes, dense),
    row 1 for v < 0.5 (lower lashes: sparse and thin).

    The RGB pass uses it as a nearest-filtered, repeating opacity texture on the eyelash cards and
    the label pass looks up the same texels (``lash_opacity``), so both agree on which lash pixels
    are solid."""
    u = (np.arange(LASH_MASK_WIDTH) + 0.5) / LASH_MASK_WIDTH
    phase = (u * LASH_STRANDS + 0.25 * np.sin(u * 2 * np.pi * 7.0)) % 1.0
    upper = phase < 0.4
    lower = (phase < 0.2) & (np.floor(u * LASH_STRANDS) % 3 == 0)
    mask = np.stack([upper, lower]).astype(np.float32)
    mask.setflags(write=False)  # cached: shared by every caller
    return mask


def lash_opacity(uv: np.ndarray) -> np.ndarray:
    """(N,) opacity of the eyelash mask at (N, 2) texture coordinates (tiles repeat)."""
    col = np.floor(np.mod(uv[:, 0], 1.0) * LASH_MASK_WIDTH).astype(np.int64) % LASH_MASK_WIDTH
    row = (np.mod(uv[:, 1], 1.0) < 0.5).astype(np.int64)
    return lash_mask()[row, col]


def white_balance_gains(scene: Scene, tints: list[np.ndarray]) -> np.ndarray:
    """(3,) RGB gains of the camera's white balance: ``scene.white_balance`` of the way from none to
    neutralising the power-weighted mean light colour (as a camera's auto white balance does)."""
    mean = np.sum(tints, axis=0)
    mean = mean / max(float(mean @ LUMA), 1e-9)
    gains = 1.0 / np.maximum(mean, 1e-3)
    gains = gains / float(gains @ LUMA)
    return (1.0 + scene.white_balance * (gains - 1.0)).astype(np.float32)
