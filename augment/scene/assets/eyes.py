"""Per-identity iris colour and a procedural iris texture in the eye's UV space (pure numpy).

Colour classes follow worldwide prevalence estimates (WorldAtlas' summary, repeated by the American
Academy of Ophthalmology's public pages): brown 70-79 %, blue 8-10 %, hazel ~5 %, amber ~5 %,
grey ~3 %, green ~2 %; ``IRIS_POPULATION`` takes mid values normalised to 1. Each class has a
ciliary-zone (outer) and a pupillary-zone (collarette, inner) linear albedo; a drawn identity scales
both by a log-normal lightness and jitters the hue a little.

The texture is evaluated at each texel's rest position (like the skin maps), in the iris ring's own
frame: ``rel`` is the distance from the ring's axis over its outer radius (1 at the limbus) and
``phi`` the azimuth (mirrored on the left eye so both irises are nasal/temporal alike). Layers:
radial fibres, dark crypts between the collarette and the mid-periphery, a wavy collarette ridge, the
pupillary ruff, a dark limbal ring and the pupil (``Material.pupil_fraction`` of the iris radius).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import portable
from ...rig.ict_parts import eye_axis, uv_islands
from ...rig.model import PART_ID, FaceRig
from ..model import Material
from .regions import smoothstep
from .uvraster import dilate, rasterize_uv

IRIS_TEXELS = 512  # texels per UV tile side
IRIS_POPULATION: dict[str, tuple[float, tuple[float, float, float], tuple[float, float, float]]] = {
    # name: (share, ciliary-zone albedo, collarette albedo), linear RGB
    "brown": (0.76, (0.105, 0.058, 0.028), (0.070, 0.036, 0.016)),
    "blue": (0.09, (0.20, 0.29, 0.40), (0.17, 0.21, 0.25)),
    "hazel": (0.05, (0.15, 0.13, 0.055), (0.20, 0.11, 0.040)),
    "amber": (0.05, (0.28, 0.165, 0.050), (0.24, 0.13, 0.040)),
    "grey": (0.03, (0.28, 0.30, 0.32), (0.22, 0.23, 0.24)),
    "green": (0.02, (0.11, 0.18, 0.085), (0.19, 0.125, 0.045)),
}


def sample_iris(rng: np.random.Generator) -> tuple[str, np.ndarray, np.ndarray]:
    """(class name, (3,) ciliary albedo, (3,) collarette albedo) of one identity."""
    names = list(IRIS_POPULATION)
    shares = np.array([IRIS_POPULATION[n][0] for n in names])
    name = names[int(rng.choice(len(names), p=shares / shares.sum()))]
    _, outer, inner = IRIS_POPULATION[name]
    light = float(portable.exp(rng.normal(0.0, 0.25)))
    hue = portable.exp(rng.normal(0.0, 0.06, 3))
    return name, np.clip(np.multiply(outer, light * hue), 0, 1), np.clip(np.multiply(inner, light * hue), 0, 1)


def iris_frames(rest: np.ndarray, rig: FaceRig) -> list[tuple[float, np.ndarray, np.ndarray, float]]:
    """[(side, centre (3,), forward axis (3,), limbus radius m)] per eye, from each side's largest UV
    island of ``iris`` triangles (the visible ring; ICT has more islands inside the eyeball)."""
    out = []
    tris = np.flatnonzero(rig.triangle_parts == PART_ID["iris"])
    for side in (-1.0, 1.0):
        own = tris[np.sign(rest[rig.triangles[tris]].mean(axis=1)[:, 0]) == side]
        if len(own) < 3:
            continue
        island = uv_islands(rig.triangles[own], rig.triangle_uvs[own])
        ring = np.unique(rig.triangles[own[island == np.bincount(island).argmax()]])
        centre, axis, _, r_out = eye_axis(rest[ring].astype(np.float64))
        out.append((side, centre, axis, r_out))
    return out


def iris_coordinates(points: np.ndarray, frames: list) -> tuple[np.ndarray, np.ndarray]:
    """((N,) rel: distance from the nearest eye's axis over its limbus radius, (N,) azimuth phi)."""
    rel = np.full(len(points), 9.0)
    phi = np.zeros(len(points))
    for side, centre, axis, r_out in frames:
        mine = np.sign(points[:, 0]) == side
        d = points[mine] - centre
        e1 = np.cross([0.0, 1.0, 0.0], axis)
        e1 /= portable.norm(e1)
        e2 = np.cross(axis, e1)
        x, y = portable.matmul(d, e1), portable.matmul(d, e2)
        rel[mine] = np.sqrt(x * x + y * y) / r_out
        phi[mine] = portable.atan2(y, side * x)
    return rel, phi


def cornea_weight(points: np.ndarray, frames: list) -> np.ndarray:
    """(N,) 0..1: how much of the eye shell at ``points`` is clear cornea, the shell in front of the iris
    ring inside its limbus (``frames`` from ``iris_frames``), fading out over the last tenth."""
    rel, _ = iris_coordinates(points, frames)
    front = np.zeros(len(points), bool)
    for side, centre, axis, _ in frames:
        mine = np.sign(points[:, 0]) == side
        front[mine] = portable.matmul(points[mine] - centre, axis) > -5e-4
    return np.where(front, smoothstep(1.02, 0.92, rel), 0.0)


def _fibres(rel: np.ndarray, phi: np.ndarray, rng: np.random.Generator, count: int = 5) -> np.ndarray:
    """(N,) about [-1, 1]: radial stroma fibres, sinusoids in phi whose phase wanders with radius."""
    out = np.zeros(len(rel))
    for _ in range(count):
        k = int(rng.integers(30, 90))
        warp = rng.uniform(0.5, 2.0) * portable.sin_approx(rng.integers(2, 6) * phi + 6 * rel + rng.uniform(0, 6.3))
        out += portable.sin_approx(k * phi + warp + rng.uniform(0, 2 * np.pi))
    return out / np.sqrt(count)


def _crypts(rel: np.ndarray, phi: np.ndarray, rng: np.random.Generator, r0: float, r1: float) -> np.ndarray:
    """(N,) 0..1 coverage of Fuchs' crypts: dark lens-shaped lacunae, elongated radially, in [r0, r1]."""
    out = np.zeros(len(rel))
    for _ in range(int(rng.integers(6, 16))):
        c_rel, c_phi = rng.uniform(r0, r1), rng.uniform(-np.pi, np.pi)
        size = rng.uniform(0.03, 0.07)
        dphi = (np.mod(phi - c_phi + np.pi, 2 * np.pi) - np.pi) * np.maximum(rel, 0.2)  # wrapped to [-pi, pi)
        d = np.sqrt(((rel - c_rel) / (2.2 * size)) ** 2 + (dphi / size) ** 2)
        out = np.maximum(out, smoothstep(1.0, 0.4, d))
    return out


def iris_albedo(rel: np.ndarray, phi: np.ndarray, mat: Material, rng: np.random.Generator) -> np.ndarray:
    """(N, 3) linear iris albedo at iris coordinates (``iris_coordinates``)."""
    pupil = mat.pupil_fraction
    span = 1.0 - pupil
    collar = pupil + span * (rng.uniform(0.28, 0.42) + 0.04 * portable.sin(rng.integers(5, 11) * phi + rng.uniform(0, 6.3)))
    inner_w = smoothstep(collar + 0.03, collar - 0.03, rel)[:, None]
    base = np.asarray(mat.iris_color) * (1 - inner_w) + np.asarray(mat.iris_collarette) * inner_w
    fib = _fibres(rel, phi, rng)
    tex = base * (1 + mat.iris_variation * 0.55 * fib)[:, None]
    ridge = portable.exp(np.maximum(-((rel - collar) / (0.03 * span + 1e-6)) ** 2, -700.0))
    tex *= (1 + 0.5 * mat.iris_variation * ridge)[:, None]
    tex *= (1 - 0.55 * _crypts(rel, phi, rng, collar + 0.02, collar + 0.45 * span))[:, None]
    limbal = rng.uniform(0.45, 0.8)
    tex *= (1 - limbal * smoothstep(0.82, 1.0, rel))[:, None]
    ruff = smoothstep(pupil + 0.06, pupil + 0.01, rel)[:, None]
    tex = tex * (1 - 0.6 * ruff)
    dark = smoothstep(pupil + 0.008, pupil - 0.008, rel)[:, None]
    return np.clip(tex * (1 - dark) + 0.004 * dark, 0.0, 1.0)


@dataclass(frozen=True)
class IrisMap:
    """The iris texture of one identity in the UV space of the rig's ``iris`` part."""

    albedo: np.ndarray
    """(H, W, 3) float32 linear albedo; rows run along +v from ``origin[1]``."""
    origin: tuple[int, int]
    """(u0, v0) UV corner of the atlas."""
    tiles: tuple[int, int]
    """(tiles_u, tiles_v) UV tiles the atlas spans."""


def iris_map(rig: FaceRig, rest: np.ndarray, mat: Material, rng: np.random.Generator,
             texels: int = IRIS_TEXELS) -> IrisMap | None:
    """The identity's iris texture from (V, 3) rest vertices (m), or None without an iris part."""
    tris = np.flatnonzero(rig.triangle_parts == PART_ID["iris"])
    frames = iris_frames(rest, rig)
    if len(tris) == 0 or not frames:
        return None
    atlas = rasterize_uv(rig.triangle_uvs[tris], texels)
    p = atlas.interpolate(rest[rig.triangles[tris]].astype(np.float64))
    rel, phi = iris_coordinates(p, frames)
    col = iris_albedo(rel, phi, mat, rng)
    img = np.zeros((*atlas.covered.shape, 3), np.float32)
    img[atlas.covered] = col
    return IrisMap(dilate(img, atlas.covered), atlas.origin, atlas.tiles)
