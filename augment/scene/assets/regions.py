"""Face regions from a rig's landmarks and parts, evaluated at any rest-space points (pure numpy).

The appearance generators evaluate these at vertices (eyes, mouth) or at texel positions (skin maps),
so every rig gets the same regions whatever its UV layout. Points are (N, 3) rig-space metres of the
rest face (identity applied, neutral expression); ``lm`` is its (68, 3) landmarks.
"""

from __future__ import annotations

import numpy as np
from matplotlib.path import Path as PolyPath

from ... import portable
from ...rig.model import PART_ID, FaceRig

IRIS_RADIUS_M = 0.0058  # human iris radius (~11.6 mm diameter)
OUTER_LIP = list(range(48, 60))  # iBUG outer lip contour


def smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def value_noise(points: np.ndarray, rng: np.random.Generator, scale_m: float, octaves: int = 3,
                waves: int = 6) -> np.ndarray:
    """(N,) float32 smooth noise in about [-1, 1]: sums of random 3D sinusoids with wavelength ~``scale_m``.

    Elementwise float32 arithmetic in a fixed order and ``portable.sin_approx``: no BLAS product or
    SIMD sine, whose last bits differ between CPUs, so textures are the same bits on every machine."""
    p = np.asarray(points, np.float32)
    out = np.zeros(len(p), np.float32)
    amp, total = 1.0, 0.0
    for o in range(octaves):
        k = rng.normal(size=(waves, 3))
        k = (k * ((2 * np.pi / (scale_m / 2**o)) / portable.norm(k, axis=1)[:, None])).astype(np.float32)
        phase = rng.uniform(0, 2 * np.pi, size=waves).astype(np.float32)
        octave = np.zeros(len(p), np.float32)
        for w in range(waves):
            octave += portable.sin_approx(p[:, 0] * k[w, 0] + p[:, 1] * k[w, 1] + p[:, 2] * k[w, 2] + phase[w])
        out += np.float32(amp * np.sqrt(2) / waves) * octave
        total += amp
        amp *= 0.5
    return out / np.float32(total)


def interocular(lm: np.ndarray) -> float:
    """Distance between the eye centres (m), 0.06 when degenerate."""
    return float(portable.norm(lm[36:42].mean(0) - lm[42:48].mean(0))) or 0.06


def eye_frames(rest: np.ndarray, rig: FaceRig) -> list[tuple[np.ndarray, float, np.ndarray]]:
    """[(centre (3,), shell radius, mask of eye vertices (V,))] per eye, split by the sign of x."""
    eye_parts = np.isin(rig.vertex_parts, [PART_ID["sclera"], PART_ID["iris"], PART_ID["pupil"]])
    sclera = rig.vertex_parts == PART_ID["sclera"]
    frames = []
    for side in (1.0, -1.0):
        shell = sclera & (np.sign(rest[:, 0]) == side)
        if shell.sum() < 4:
            continue
        centre = 0.5 * (rest[shell].min(axis=0) + rest[shell].max(axis=0))
        radius = float(np.median(portable.norm(rest[shell] - centre, axis=1)))
        frames.append((centre, radius, eye_parts & (np.sign(rest[:, 0]) == side)))
    return frames


def eye_angles(rest: np.ndarray, rig: FaceRig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per vertex: angle from its eye's +z axis (rad), azimuth about it (rad), iris angular radius (rad).

    Non-eye vertices get angle pi (far from any iris)."""
    theta = np.full(len(rest), np.pi)
    phi = np.zeros(len(rest))
    iris = np.full(len(rest), 0.4)
    for centre, radius, mask in eye_frames(rest, rig):
        d = rest[mask].astype(np.float64) - centre
        r = portable.norm(d, axis=1) + 1e-12
        cos_t = np.clip(d[:, 2] / r, -1, 1)  # arccos as atan2: the same bits on every CPU (portable)
        theta[mask] = portable.atan2(np.sqrt((1.0 - cos_t) * (1.0 + cos_t)), cos_t)
        phi[mask] = portable.atan2(d[:, 1], d[:, 0])
        iris[mask] = portable.asin(np.array(min(1.0, IRIS_RADIUS_M / radius)))
    return theta, phi, iris


def lip_weight(points: np.ndarray, lm: np.ndarray) -> np.ndarray:
    """(N,) 0..1 weight of 'red of the lips' for points inside the outer lip contour (xy plane)."""
    lip = lm[OUTER_LIP]
    front = points[:, 2] > lip[:, 2].min() - 0.012
    w = np.zeros(len(points), np.float32)
    idx = np.flatnonzero(front)
    if len(idx) == 0:
        return w
    inside = PolyPath(lip[:, :2]).contains_points(points[idx, :2])
    dist, _ = polyline_distance(points[idx, :2], np.concatenate([lip[:, :2], lip[:1, :2]]))
    w[idx] = smoothstep(-0.0008, 0.0015, np.where(inside, dist, -dist))
    return w


def polyline_distance(points: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((N,) distance from 2D points to a 2D polyline (M, 2), (N,) arc position 0..1 of the nearest point)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    best = np.full(len(points), np.inf)
    pos = np.zeros(len(points))
    for i in range(len(ab)):  # one segment at a time keeps memory at O(N) for texel-sized inputs
        t = np.clip(portable.matmul(points - a[i], ab[i]) / max(float(portable.matmul(ab[i], ab[i])), 1e-12), 0, 1)
        d = portable.norm(points - (a[i] + t[:, None] * ab[i]), axis=1)
        better = d < best
        best[better], pos[better] = d[better], (i + t[better]) / len(ab)
    return best, pos


def brow_weight(points: np.ndarray, lm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((N,) eyebrow coverage 0..1, (N,) position along the brow 0 inner .. 1 tail) on front-facing
    points: a band along landmarks 17–21 / 22–26 (xy plane), thick inside and thin at the tail."""
    front = points[:, 2] > lm[17:27, 2].min() - 0.005  # the brow's skin, not the eye socket below it
    w = np.zeros(len(points), np.float32)
    along = np.zeros(len(points), np.float32)
    idx = np.flatnonzero(front)
    iod = interocular(lm)
    for brow, inner_first in ((lm[17:22], False), (lm[22:27], True)):
        dist, s = polyline_distance(points[idx, :2], brow[:, :2])
        pos = s if inner_first else 1.0 - s  # 0 at the inner end (towards the nose)
        half = iod * (0.11 - 0.065 * pos)   # ~7 mm half-width inside, ~3 mm at the tail
        cover = smoothstep(half, 0.6 * half, dist)
        take = cover > w[idx]
        w[idx[take]], along[idx[take]] = cover[take], pos[take]
    return w, along


def gaussian_blobs(points: np.ndarray, centres: np.ndarray, sigma: float) -> np.ndarray:
    """(N,) sum of isotropic Gaussians of ``sigma`` metres at (K, 3) ``centres``."""
    out = np.zeros(len(points), np.float32)
    p = np.asarray(points, np.float64)
    for c in centres:
        d2 = (p[:, 0] - c[0]) ** 2 + (p[:, 1] - c[1]) ** 2 + (p[:, 2] - c[2]) ** 2
        out += portable.exp(np.maximum(-d2 / (2 * sigma**2), -700.0)).astype(np.float32)
    return out


def lid_margin_weight(points: np.ndarray, lm: np.ndarray, half_width_m: float = 8e-4) -> np.ndarray:
    """(N,) 0..1 weight of the wet lid margin: a band ``half_width_m`` either side of each eye's lid
    contour (iBUG 36-41, 42-47, xy plane) on front-facing points near it (the socket behind is hidden)."""
    w = np.zeros(len(points), np.float32)
    for eye in (lm[36:42], lm[42:48]):
        near = points[:, 2] > eye[:, 2].min() - 0.006
        idx = np.flatnonzero(near)
        dist, _ = polyline_distance(points[idx, :2], np.concatenate([eye[:, :2], eye[:1, :2]]))
        w[idx] = np.maximum(w[idx], smoothstep(half_width_m, 0.5 * half_width_m, dist))
    return w
