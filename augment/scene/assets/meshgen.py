"""Procedural triangle meshes for accessories: tube sweeps, superquadrics, fans, grids (pure numpy).

Every function returns ((n, 3) float64 vertices, (f, 3) uint32 faces) and uses only elementwise
arithmetic and ``augment.portable``'s functions, so the same inputs give the same bits everywhere.
"""

from __future__ import annotations

import numpy as np

from ... import portable
from ..attached import cross_rows, unit_rows

Mesh = tuple[np.ndarray, np.ndarray]


def circle(n: int) -> np.ndarray:
    """(n, 2) unit circle, counter-clockwise from +x."""
    a = 2.0 * np.pi * np.arange(n) / n
    return np.stack([portable.cos(a), portable.sin(a)], axis=1)


def spow(x: np.ndarray, e: float) -> np.ndarray:
    """sign(x) * |x| ** e, through the portable exp/log (0 stays 0)."""
    ax = np.abs(x)
    safe = np.where(ax > 1e-300, ax, 1.0)
    return np.where(ax > 1e-300, np.sign(x) * portable.exp(e * portable.log(safe)), 0.0)


def superellipse(n: int, half_w: float, half_h: float, exponent: float) -> np.ndarray:
    """(n, 2) closed outline |x/w|^e + |y/h|^e = 1 (2: ellipse, large: rounded rectangle)."""
    c = circle(n)
    return np.stack([half_w * spow(c[:, 0], 2.0 / exponent), half_h * spow(c[:, 1], 2.0 / exponent)], axis=1)


def merge(*meshes: Mesh) -> Mesh:
    """One mesh of several."""
    verts, faces, base = [], [], 0
    for v, f in meshes:
        verts.append(v)
        faces.append(f.astype(np.int64) + base)
        base += len(v)
    return np.concatenate(verts), np.concatenate(faces).astype(np.uint32)


def _ring_faces(rings: int, k: int, closed_path: bool) -> np.ndarray:
    """Quads (as two triangles) between consecutive rings of ``k`` vertices."""
    i = np.arange(rings if closed_path else rings - 1)[:, None]
    j = np.arange(k)[None, :]
    a, b = i * k + j, i * k + (j + 1) % k
    c, d = ((i + 1) % rings) * k + (j + 1) % k, ((i + 1) % rings) * k + j
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])


def sweep(path: np.ndarray, profile: np.ndarray, ref: np.ndarray, closed: bool = False) -> Mesh:
    """A tube: the closed 2D ``profile`` (k, 2) swept along ``path`` (m, 3); the profile's x axis is
    ``ref`` (3,) made perpendicular to the path's tangent. Open paths get flat end caps."""
    p = np.asarray(path, np.float64)
    nxt = np.roll(p, -1, 0) if closed else np.concatenate([p[1:], 2 * p[-1:] - p[-2:-1]])
    prv = np.roll(p, 1, 0) if closed else np.concatenate([2 * p[:1] - p[1:2], p[:-1]])
    tangent = unit_rows(nxt - prv)
    r = np.broadcast_to(np.asarray(ref, np.float64), p.shape)
    along = r[:, 0:1] * tangent[:, 0:1] + r[:, 1:2] * tangent[:, 1:2] + r[:, 2:3] * tangent[:, 2:3]
    nx = unit_rows(r - along * tangent)
    ny = cross_rows(tangent, nx)
    k = len(profile)
    verts = (p[:, None, :] + profile[None, :, 0:1] * nx[:, None, :] + profile[None, :, 1:2] * ny[:, None, :]).reshape(-1, 3)
    faces = _ring_faces(len(p), k, closed)
    if not closed:
        m = len(verts)
        verts = np.concatenate([verts, p[:1], p[-1:]])
        j = np.arange(k)
        first = np.stack([np.full(k, m), (j + 1) % k, j], 1)
        last = (len(p) - 1) * k
        faces = np.concatenate([faces, first, np.stack([np.full(k, m + 1), last + j, last + (j + 1) % k], 1)])
    return verts, faces.astype(np.uint32)


def fan(outline: np.ndarray) -> Mesh:
    """A flat disc: the closed outline (n, 3) and its centroid, counter-clockwise as given."""
    n = len(outline)
    centre = portable.mean_axis(outline, axis=0)[None, :]
    j = np.arange(n)
    faces = np.stack([np.full(n, n), j, (j + 1) % n], 1)
    return np.concatenate([outline, centre]), faces.astype(np.uint32)


def superquadric(radii: tuple[float, float, float], exponent: float = 1.0, n_u: int = 24, n_v: int = 12) -> Mesh:
    """A closed superquadric about the origin (exponent 1: ellipsoid; small: rounded box)."""
    u = 2.0 * np.pi * np.arange(n_u) / n_u
    v = np.pi * (np.arange(1, n_v) / n_v - 0.5)
    cu, su, cv, sv = portable.cos(u), portable.sin(u), portable.cos(v), portable.sin(v)
    e = exponent
    x = radii[0] * spow(cv[:, None], e) * spow(cu[None, :], e)
    y = radii[1] * spow(cv[:, None], e) * spow(su[None, :], e)
    z = radii[2] * np.broadcast_to(spow(sv[:, None], e), x.shape)
    body = np.stack([x, y, z], -1).reshape(-1, 3)
    rings = n_v - 1
    faces = [_ring_faces(rings, n_u, False)]
    m = len(body)
    j = np.arange(n_u)
    faces.append(np.stack([np.full(n_u, m), (j + 1) % n_u, j], 1))            # bottom pole (z = -r)
    top = (rings - 1) * n_u
    faces.append(np.stack([np.full(n_u, m + 1), top + j, top + (j + 1) % n_u], 1))
    verts = np.concatenate([body, [[0.0, 0.0, -radii[2]], [0.0, 0.0, radii[2]]]])
    return verts, np.concatenate(faces).astype(np.uint32)


def place(mesh: Mesh, rotation: np.ndarray, translation: np.ndarray) -> Mesh:
    """``mesh`` turned by (3, 3) ``rotation`` and moved by (3,) ``translation``."""
    v, f = mesh
    return portable.matmul(v, np.asarray(rotation, np.float64).T) + np.asarray(translation, np.float64), f


def grid_faces(rows: int, cols: int) -> np.ndarray:
    """(2 (rows-1)(cols-1), 3) uint32 triangles of a row-major (rows, cols) vertex grid."""
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(cols - 1), indexing="ij")
    a = (i * cols + j).ravel()
    b, c, d = a + 1, a + cols + 1, a + cols
    return np.concatenate([np.stack([a, c, b], 1), np.stack([a, d, c], 1)]).astype(np.uint32)


def frame_towards(direction: np.ndarray, roll: float) -> np.ndarray:
    """(3, 3) rotation whose third column is the unit ``direction`` (3,), turned ``roll`` radians about it."""
    z = unit_rows(np.asarray(direction, np.float64)[None, :])[0]
    helper = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = unit_rows(cross_rows(helper[None, :], z[None, :]))[0]
    y = cross_rows(z[None, :], x[None, :])[0]
    c, s = float(portable.cos(np.float64(roll))), float(portable.sin(np.float64(roll)))
    return np.stack([c * x + s * y, -s * x + c * y, z], axis=1)
