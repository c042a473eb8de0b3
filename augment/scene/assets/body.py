"""A neck, shoulders and upper torso in a garment below the head, as two attached meshes.

The body is one surface swept round the neck axis: column k starts at ring point k of the rig's own
neck (``neck_ring``, a point on a rig triangle) and runs down the neck to a collar ring, over the
shoulder and down the torso. Parameter ``s`` along a column: -1 at the ring, 0 at the collar ring,
0..1 the shoulder (a quarter ellipse out to the torso's width), 1..2 straight down to below any
template's framing. Every vertex is skinned to its column's ring triangle with a world weight
(``AttachedMesh.skin_world_weight``) rising from 0 at the ring to 1 at the collar: the neck's top
rides on the head, the torso stays where it is in the world, and the sheet between bends with yaw,
pitch and roll without tearing. A short tuck row above the ring, just inside the skin, overlaps the
rig so no crack opens between head and neck.

Two meshes come out: ``body_skin`` (class 20; the face's drawn skin tone, roughness and specular,
which the median skin-map texel keeps, ``scene.assets.skin``) from the tuck row to a little below the
neckline, and ``garment`` (class 19) from the neckline down, standing off the skin by the fabric's
thickness, with a rim that dips under the skin at its edge. Proportions scale with the jaw width.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ... import portable
from ...rig.model import FaceRig
from ..attached import AttachedMaterial, AttachedMesh, bind_points, triangle_frames
from ..model import Material, Scene
from .garments import BodyRanges, fabric_texture, neckline, pick, thickness
from .neck_ring import NeckRing, neck_ring

COLUMNS = 48
SKIN_CLASS, CLOTHING_CLASS = 20, 19
BOTTOM_BELOW_FACE_M = 0.42
"""The torso ends this far below the face centre (lower than the widest, most downward template view)."""
TUCK = (0.005, 0.003)
"""The tuck row: metres up the rig's surface from the ring and into it (hidden under the rig's skin)."""


def _smoothstep(x: np.ndarray) -> np.ndarray:
    t = np.clip(x, 0.0, 1.0)
    return t * t * (3 - 2 * t)


@dataclasses.dataclass(frozen=True)
class _Frame:
    """Per-column constants of the swept surface (all (K,) unless noted)."""

    ring: NeckRing
    tuck: np.ndarray      # (K, 3) tuck-row points
    r_ring: np.ndarray
    r_col: np.ndarray
    y_col: np.ndarray
    r_torso: np.ndarray
    y_shoulder: np.ndarray
    y_bottom: float


def _tuck_points(rig: FaceRig, rest: np.ndarray, ring: NeckRing) -> np.ndarray:
    """(K, 3) points a little up the rig's surface from each ring point and just under it."""
    _, _, _, n = triangle_frames(rest, rig.triangles, ring.triangle)
    radial = np.stack([portable.sin(ring.theta), np.zeros_like(ring.theta), portable.cos(ring.theta)], axis=1)
    n = n * np.where(np.sum(n * (radial + [0.0, 1.0, 0.0]), axis=1) < 0, -1.0, 1.0)[:, None]
    up = 0.5 * np.array([0.0, 1.0, 0.0]) - radial
    up -= np.sum(up * n, axis=1, keepdims=True) * n
    up /= np.maximum(portable.norm(up, axis=1), 1e-12)[:, None]
    return ring.points + TUCK[0] * up - TUCK[1] * n


def _frame(rig: FaceRig, rest: np.ndarray, anchor_y: float, ranges: BodyRanges, rng: np.random.Generator) -> _Frame:
    """Draw this identity's proportions (scaled to its jaw width) and lay out the columns."""
    ring = neck_ring(rig, rest, COLUMNS)
    lm = rest[rig.landmarks]
    jaw = float(portable.norm(lm[16] - lm[0]))
    half_w = 0.5 * jaw * rng.uniform(*ranges.shoulder_width)
    depth_f, depth_b = jaw * rng.uniform(0.6, 0.78), jaw * rng.uniform(0.5, 0.66)
    neck_len = jaw * rng.uniform(*ranges.neck_length)
    drop = jaw * rng.uniform(0.22, 0.4)
    flare = rng.uniform(1.06, 1.16)
    th = ring.theta
    s, c = portable.sin(th), portable.cos(th)
    rel = ring.points - ring.centre
    r_ring = rel[:, 0] * s + rel[:, 2] * c
    r_col = flare * r_ring
    y_col = np.minimum(ring.points[:, 1] - 0.012, lm[8, 1] - neck_len - 0.015 * c)
    depth = np.where(c > 0, depth_f, depth_b)
    n = 2.6  # a rounded box: flat chest and back, round shoulders
    r_torso = portable.power(portable.power(np.abs(s / half_w), n) + portable.power(np.abs(c / depth), n), -1 / n)
    r_torso = np.maximum(r_torso, r_col + 0.01)
    y_sh = y_col - (0.02 + drop * s * s)
    return _Frame(ring, _tuck_points(rig, rest, ring), r_ring, r_col, y_col, r_torso, y_sh,
                  anchor_y - BOTTOM_BELOW_FACE_M)


def _surface(f: _Frame, s: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """(K', R, 3) rest points at body parameters ``s`` (K', R) of columns ``cols`` (K',)."""
    g = lambda a: a[cols][:, None]  # noqa: E731
    a = np.clip(s + 1.0, 0.0, 1.0)
    r_neck = g(f.r_ring) + (g(f.r_col) - g(f.r_ring)) * a * a
    y_neck = g(f.ring.points[:, 1]) + (g(f.y_col) - g(f.ring.points[:, 1])) * a
    phi = np.clip(s, 0.0, 1.0) * (np.pi / 2)
    r_sh = g(f.r_col) + (g(f.r_torso) - g(f.r_col)) * portable.sin(phi)
    y_sh = g(f.y_shoulder) + (g(f.y_col) - g(f.y_shoulder)) * portable.cos(phi)
    b = np.clip(s - 1.0, 0.0, 1.0)
    r_dn = g(f.r_torso) * (1 - 0.04 * b)
    y_dn = g(f.y_shoulder) + (f.y_bottom - g(f.y_shoulder)) * b
    r = np.where(s < 0, r_neck, np.where(s < 1, r_sh, r_dn))
    y = np.where(s < 0, y_neck, np.where(s < 1, y_sh, y_dn))
    th = f.ring.theta[cols][:, None]
    p = np.stack([f.ring.centre[0] + r * portable.sin(th), y, f.ring.centre[2] + r * portable.cos(th)], axis=-1)
    return np.where((s < -1.0)[..., None], f.tuck[cols][:, None], p)


def _grid_faces(k: int, rows: int) -> np.ndarray:
    """(2 (k - 1) (rows - 1), 3) uint32 triangles of a (k, rows) vertex grid, outward for the sweep."""
    i, j = np.meshgrid(np.arange(k - 1), np.arange(rows - 1), indexing="ij")
    a, b = i * rows + j, (i + 1) * rows + j
    quads = np.stack([a, a + 1, b + 1, b], axis=-1).reshape(-1, 4)
    return np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]).astype(np.uint32)


def _normals(p: np.ndarray) -> np.ndarray:
    """(K + 1, R, 3) outward unit normals of a swept grid whose last column repeats the first."""
    core = p[:-1]
    d_th = np.roll(core, -1, axis=0) - np.roll(core, 1, axis=0)
    d_s = np.gradient(core, axis=1)
    n = np.cross(d_s, d_th)
    n /= np.maximum(portable.norm(n, axis=-1), 1e-12)[..., None]
    return np.concatenate([n, n[:1]])


def _mesh(name: str, f: _Frame, s: np.ndarray, rig: FaceRig, rest: np.ndarray, material: AttachedMaterial,
          seg_class: int, stand_off: np.ndarray | None = None, **extra: Any) -> AttachedMesh:
    """A skinned grid over body parameters ``s`` (K + 1, R); ``stand_off`` (K + 1, R) metres along the normal."""
    cols = np.arange(COLUMNS + 1) % COLUMNS
    p = _surface(f, s, cols)
    if stand_off is not None:
        p = p + stand_off[..., None] * _normals(p)
    rows = s.shape[1]
    v = p.reshape(-1, 3)
    tri = np.repeat(f.ring.triangle[cols], rows)
    bary = np.repeat(f.ring.barycentric[cols], rows, axis=0)
    return AttachedMesh(name, v, _grid_faces(COLUMNS + 1, rows), material, seg_class, follow="skinned",
                        skin_triangle=tri, skin_barycentric=bary,
                        skin_offset=bind_points(v, rest, rig.triangles, tri, bary),
                        skin_world_weight=_smoothstep(s.ravel() + 1.0), **extra)


def _garment(f: _Frame, family: str, rig: FaceRig, rest: np.ndarray, ranges: BodyRanges,
             rng: np.random.Generator) -> tuple[AttachedMesh, dict[str, Any]]:
    cols = np.arange(COLUMNS + 1) % COLUMNS
    top = neckline(family, f.ring.theta)[cols][:, None]
    q = np.linspace(0.0, 1.0, 22)[None, :]
    s = np.concatenate([top - 0.03, top + (2.0 - top) * q], axis=1)
    t = thickness(family, f.ring.theta[cols], s)
    t[:, 0] = -0.001  # the rim: the fabric's edge dips under the skin
    colors = np.asarray(ranges.colors, np.float64)
    jitter = lambda c: np.clip(c * (1 + ranges.color_jitter * rng.normal(size=3)), 0.0, 1.0)  # noqa: E731
    c1, c2 = jitter(colors[rng.integers(len(colors))]), jitter(colors[rng.integers(len(colors))])
    pattern = pick(ranges.patterns, rng)
    texture = fabric_texture(pattern, c1, c2, rng)
    period = rng.uniform(0.02, 0.08)
    p = _surface(f, s, cols)
    arc = np.concatenate([np.zeros((len(cols), 1)), np.cumsum(portable.norm(np.diff(p, axis=1), axis=-1), axis=1)], 1)
    around = max(1, round(float(2 * np.pi * f.r_torso.mean() / period)))
    uv = np.stack([np.broadcast_to((np.arange(len(cols)) / COLUMNS * around)[:, None], s.shape), arc / period], -1)
    mat = AttachedMaterial(color=tuple(float(x) for x in c1), roughness=float(rng.uniform(0.7, 0.95)),
                           specular=float(rng.uniform(0.2, 0.4)), sheen=float(rng.uniform(0.2, 0.7)))
    mesh = _mesh("garment", f, s, rig, rest, mat, CLOTHING_CLASS, stand_off=t,
                 uvs=uv.reshape(-1, 2).astype(np.float32), texture=texture)
    return mesh, {"garment": family, "pattern": pattern, "color": [float(x) for x in c1],
                  "color2": [float(x) for x in c2]}


def body_attachments(rig: FaceRig, rest: np.ndarray, material: Material, ranges: BodyRanges,
                     rng: np.random.Generator) -> tuple[tuple[AttachedMesh, ...], dict[str, Any] | None]:
    """(body_skin and garment meshes, a JSON-ready record) for the identity with rest vertices (V, 3)
    (rig space), or ((), None) when the draw against ``ranges.probability`` says no body."""
    if not float(rng.uniform()) < ranges.probability:
        return (), None
    rest = np.asarray(rest, np.float64)
    anchor_y = float(rest[rig.landmarks, 1].mean())
    f = _frame(rig, rest, anchor_y, ranges, rng)
    family = pick(ranges.garments, rng)
    garment, record = _garment(f, family, rig, rest, ranges, rng)
    cols = np.arange(COLUMNS + 1) % COLUMNS
    end = neckline(family, f.ring.theta)[cols][:, None] + 0.08
    s = np.concatenate([np.full((len(cols), 1), -1.15), -1.0 + (end + 1.0) * np.linspace(0.0, 1.0, 14)[None, :]], 1)
    skin = AttachedMaterial(color=tuple(material.skin_tone), roughness=material.skin_roughness,
                            specular=material.skin_specular, sheen=0.1)
    body = _mesh("body_skin", f, s, rig, rest, skin, SKIN_CLASS)
    record["shoulder_width_m"] = float(2 * f.r_torso[COLUMNS // 4])
    return (body, garment), record


def dress_scene(scene: Scene, rig: FaceRig, rest: np.ndarray, ranges: BodyRanges, rng: np.random.Generator
                ) -> tuple[Scene, dict[str, Any] | None]:
    """``scene`` with the body appended to its attachments (unchanged, the same object, when none is drawn)."""
    meshes, record = body_attachments(rig, rest, scene.material, ranges, rng)
    if not meshes:
        return scene, None
    return dataclasses.replace(scene, attachments=scene.attachments + meshes), record
