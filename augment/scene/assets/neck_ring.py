"""Where a rig's neck ends: a ring of points on the rig surface, each bound to a rig triangle.

A rig with an open neck (ICT: the head mesh stops at the base of the neck) has a boundary loop
below the chin; the ring is that loop. A closed head (the built-in one ends in a rounded cap) is
cut by a horizontal plane just above the cap instead. Either way the candidate curve is a set of
segments on rig triangles (end points as barycentric weights), and ring point k is where a ray from
the neck's axis at angle theta_k (0 = +z, the front; positive towards +x) meets the curve farthest
out, seen from above (in the x-z plane). Everything is in rig space (metres, +y up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import portable
from ...errors import AugmentError
from ...rig.model import PART_ID, FaceRig

CAP_HEIGHT = 0.3
"""Closed heads: the cutting plane sits this fraction of the way from the mesh's lowest point up to the chin."""


@dataclass(frozen=True)
class NeckRing:
    """K points round the bottom of a rig's neck."""

    points: np.ndarray
    """(K, 3) float64 rest positions, rig space."""
    triangle: np.ndarray
    """(K,) int64 rig triangle each point lies on."""
    barycentric: np.ndarray
    """(K, 3) float64 weights of the point on that triangle."""
    theta: np.ndarray
    """(K,) float64 angle of each column about the neck axis (radians, 0 = front, +x positive)."""
    centre: np.ndarray
    """(3,) float64 neck axis point: x, z of the ring's centre, y of its mean height."""


def _segments_on_boundary(rig: FaceRig, rest: np.ndarray, below_y: float
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Boundary edges of the lowest open loop under ``below_y`` as (tri (S,), bary_a (S, 3), bary_b (S, 3))."""
    tris = np.asarray(rig.triangles, np.int64)
    corners = [(0, 1), (1, 2), (2, 0)]
    edges = np.concatenate([tris[:, [a, b]] for a, b in corners])
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    open_edge = counts[inverse.ravel()] == 1
    if not open_edge.any():
        return None
    parent = np.arange(len(rest))

    def root(v: int) -> int:
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for a, b in edges[open_edge]:
        parent[root(int(a))] = root(int(b))
    loop_of = np.array([root(int(a)) for a in edges[open_edge, 0]])
    best, best_y = None, below_y
    for loop in np.unique(loop_of):
        ids = np.flatnonzero(open_edge)[loop_of == loop]
        y = float(rest[edges[ids, 0], 1].mean())
        if len(ids) >= 16 and y < best_y:
            best, best_y = ids, y
    if best is None:
        return None
    tri, corner = best % len(tris), best // len(tris)
    eye = np.eye(3)
    return tri, eye[[corners[c][0] for c in corner]], eye[[corners[c][1] for c in corner]]


def _segments_on_plane(rig: FaceRig, rest: np.ndarray, y0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the plane y = ``y0`` cuts the skin triangles, as (tri (S,), bary_a (S, 3), bary_b (S, 3))."""
    tri = np.flatnonzero(rig.triangle_parts == PART_ID["skin"])
    y = rest[np.asarray(rig.triangles)[tri], 1] - y0          # (T, 3)
    ends = []
    for i, j in ((0, 1), (1, 2), (2, 0)):
        cross = (y[:, i] < 0) != (y[:, j] < 0)
        t = np.where(cross, y[:, i] / np.where(cross, y[:, i] - y[:, j], 1.0), 0.0)
        bary = np.zeros((len(tri), 3))
        bary[:, i], bary[:, j] = 1 - t, t
        ends.append((cross, bary))
    two = np.sum([c for c, _ in ends], axis=0) == 2
    first = np.where(ends[0][0][:, None], ends[0][1], ends[1][1])
    second = np.where(ends[2][0][:, None], ends[2][1], ends[1][1])
    return tri[two], first[two], second[two]


def neck_ring(rig: FaceRig, rest: np.ndarray, columns: int = 48) -> NeckRing:
    """The ring of ``columns`` points at the bottom of the neck of ``rig`` with rest vertices (V, 3)."""
    rest = np.asarray(rest, np.float64)
    chin_y = float(rest[rig.landmarks[8], 1])
    segs = _segments_on_boundary(rig, rest, chin_y - 0.03)
    if segs is None:
        low = float(rest[rig.vertex_parts == PART_ID["skin"], 1].min())
        segs = _segments_on_plane(rig, rest, low + CAP_HEIGHT * (chin_y - low))
    tri, ba, bb = segs
    c = rest[np.asarray(rig.triangles)[tri]]                               # (S, 3, 3)
    pa = portable.sum_axis(ba[..., None] * c, axis=1)  # barycentric, summed in a fixed order
    pb = portable.sum_axis(bb[..., None] * c, axis=1)
    centre = np.array([0.5 * (pa[:, 0].min() + pa[:, 0].max()), pa[:, 1].mean(), 0.5 * (pa[:, 2].min() + pa[:, 2].max())])
    theta = np.arange(columns) * (2 * np.pi / columns)
    d = np.stack([portable.sin(theta), portable.cos(theta)], axis=1)      # (K, 2) x, z
    a = pa[:, [0, 2]] - centre[[0, 2]]
    e = pb[:, [0, 2]] - pa[:, [0, 2]]
    denom = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]  # (K, S)
    safe = np.where(np.abs(denom) < 1e-15, 1e-15, denom)
    t = (a[None, :, 0] * e[None, :, 1] - a[None, :, 1] * e[None, :, 0]) / safe
    u = (a[None, :, 0] * d[:, None, 1] - a[None, :, 1] * d[:, None, 0]) / safe
    ok = (np.abs(denom) >= 1e-15) & (u >= 0) & (u <= 1) & (t > 0)
    if not ok.any(axis=1).all():
        raise AugmentError(f"rig {rig.name!r}: no neck ring found (a ray from the neck axis meets no neck edge)")
    pick = np.argmax(np.where(ok, t, -np.inf), axis=1)
    uk = u[np.arange(columns), pick][:, None]
    bary = (1 - uk) * ba[pick] + uk * bb[pick]
    points = portable.sum_axis(bary[..., None] * c[pick], axis=1)
    return NeckRing(points, tri[pick].astype(np.int64), bary, theta, centre)
