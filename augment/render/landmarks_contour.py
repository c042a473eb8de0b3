"""The 2D annotation convention for the jaw contour: landmark marching (Zhu et al., CVPR 2015).

iBUG/300-W annotators click jaw points 0–16 on the *visible outline* of the face, not on fixed spots
of the skin: as the head turns, the points on the side turned away slide onto the cheek's outline.
Fixed vertices cannot do that, so each contour landmark gets a *line* across the skin, made once per
rig from the rest mesh, and each frame takes the line's outermost front-facing point.

The line of landmark j is a planar slice of the skin mesh through the landmark: the plane holds the
face's forward axis (+z) and the contour's outward 2D normal at j (the rest face's 17 points seen from
the front), so side points get horizontal lines and the chin a vertical one. It runs from three
quarters of the way towards the face centre (the centroid of the 68 rest landmarks) out to where the
rest skin turns away from the front (normal z < 0), which is the face's outline in a frontal view.
Each line point lies on a mesh edge with a fixed weight, so the same line follows every identity and
expression; each segment between two line points lies in one triangle.

Per frame a segment is front-facing when its triangle faces the camera centre. The contour point is
the outer end of the outermost front-facing segment: where the next segment faces away, that point
lies on a silhouette edge of the mesh as rendered; where the whole line faces the camera (the side
turned towards it) it is the line's outer end, the face's frontal outline; where no segment faces
the camera the fixed vertex is kept (and is hidden).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .. import portable as P

from ..rig.model import PART_ID, FaceRig

CONTOUR = tuple(range(8)) + tuple(range(9, 17))
"""iBUG indices that follow the outline: the jaw contour but the chin (8), which stays the fixed vertex."""
KEPT, ON_SILHOUETTE = 0, 1
"""``march`` codes: the fixed vertex kept; the point on a silhouette edge."""
INNER_REACH = 1.0
"""How far each line runs inwards, as a fraction of the landmark's distance to the face centre along
its outward direction."""
TURN_BACK_M = 0.001
"""A line ends at its outermost point (seen from the front) once it has turned back inwards by this
much: there the slice leaves the face for the neck or the back of the jaw."""


@dataclass(frozen=True)
class ContourLines:
    """Points of every contour line: point i = (1 - w[i]) * vertex a[i] + w[i] * vertex b[i]."""

    a: np.ndarray
    """(N,) int64 first vertex of the edge each line point lies on."""
    b: np.ndarray
    """(N,) int64 second vertex of that edge."""
    w: np.ndarray
    """(N,) float64 position along the edge (0 at a, 1 at b)."""
    triangle: np.ndarray
    """(N,) int64 triangle holding the segment from point i to point i + 1 (-1 after a line's last point)."""
    offsets: np.ndarray
    """(len(CONTOUR) + 1,) line j is points offsets[j]:offsets[j + 1], ordered inner end → outer end."""


def outward_directions(rest_landmarks: np.ndarray) -> np.ndarray:
    """(len(CONTOUR), 3) unit outward directions of the lines: horizontal, away from the face's
    midline (the x of the centroid of the (68, 3) rest landmarks)."""
    side = np.sign(rest_landmarks[list(CONTOUR), 0] - P.mean_axis(rest_landmarks[:, 0]))
    return np.stack([side, np.zeros_like(side), np.zeros_like(side)], 1)


def _slice_graph(vertices: np.ndarray, triangles: np.ndarray, signed: np.ndarray
                 ) -> tuple[dict[int, list[tuple[int, int]]], dict[int, tuple[int, int, float]]]:
    """Edges of (F, 3) ``triangles`` crossed by the plane with (V,) ``signed`` distances: adjacency
    {edge key: [(neighbour key, triangle)]} and {edge key: (a, b, w)} of each crossing point."""
    pos = signed >= 0
    corners = pos[triangles]
    crossing = np.flatnonzero(corners.any(axis=1) & ~corners.all(axis=1))
    n = len(vertices)
    adjacency: dict[int, list[tuple[int, int]]] = {}
    points: dict[int, tuple[int, int, float]] = {}
    for f in crossing:
        keys = []
        for k in range(3):
            a, b = int(triangles[f, k]), int(triangles[f, (k + 1) % 3])
            if pos[a] == pos[b]:
                continue
            a, b = min(a, b), max(a, b)
            key = a * n + b
            points[key] = (a, b, float(signed[a] / (signed[a] - signed[b])))
            keys.append(key)
        adjacency.setdefault(keys[0], []).append((keys[1], int(f)))
        adjacency.setdefault(keys[1], []).append((keys[0], int(f)))
    return adjacency, points


def _walk(adjacency: dict[int, list[tuple[int, int]]], start: int, first: tuple[int, int]) -> list[tuple[int, int]]:
    """[(node, triangle into it)] from ``start`` through ``first`` until the slice ends or closes."""
    path, seen, step = [], {start}, first
    while step[0] not in seen:
        path.append(step)
        seen.add(step[0])
        nxt = [s for s in adjacency[step[0]] if s[0] not in seen]
        if not nxt:
            break
        step = nxt[0]
    return path


def _line(vertices: np.ndarray, triangles: np.ndarray, normals: np.ndarray, landmark: np.ndarray,
          outward: np.ndarray, reach: float) -> tuple[list[tuple[int, int, float]], list[int]]:
    """One landmark's line: [(a, b, w)] points and the triangle of each segment, inner end first."""
    plane = np.cross(outward, [0.0, 0.0, 1.0])
    adjacency, points = _slice_graph(vertices, triangles, P.matmul(vertices - landmark, plane))
    at = {k: (1 - w) * vertices[a] + w * vertices[b] for k, (a, b, w) in points.items()}
    start = min(at, key=lambda k: float(P.norm(at[k] - landmark)))
    inner: list[tuple[int, int]] = []
    outer: list[tuple[int, int]] = []
    for way in (_walk(adjacency, start, s) for s in adjacency[start][:2]):
        probe = at[way[min(len(way), 4) - 1][0]] - at[start]  # a few edges along, past mesh jitter
        if P.matmul(probe, outward) < 0 and not inner:
            inner = way
        elif not outer:
            outer = way
    nodes, tris = [start], []
    for node, tri in inner:  # inwards until the reach is used up
        if P.matmul(at[node] - landmark, outward) < -reach:
            break
        nodes.insert(0, node)
        tris.insert(0, tri)
    best, keep = float(P.matmul(at[start] - landmark, outward)), len(nodes)
    for node, tri in outer:  # outwards to the slice's outermost point seen from the front
        reach_out = float(P.matmul(at[node] - landmark, outward))
        if reach_out < best - TURN_BACK_M or normals[tri, 2] < 0:
            break
        nodes.append(node)
        tris.append(tri)
        if reach_out > best:
            best, keep = reach_out, len(nodes)
    return [points[k] for k in nodes[:keep]], tris[:keep - 1]


@functools.lru_cache(maxsize=4)
def contour_lines(rig: FaceRig) -> ContourLines:
    """The contour lines of ``rig``'s rest (canonical) skin mesh (memoised per rig object)."""
    v = rig.canonical.astype(np.float64)
    face = np.zeros(rig.n_vertices, bool)
    face[rig.face_region()] = True
    skin = np.flatnonzero((rig.triangle_parts == PART_ID["skin"]) & face[rig.triangles].all(axis=1))
    tris = rig.triangles[skin].astype(np.int64)
    fn = np.cross(v[tris[:, 1]] - v[tris[:, 0]], v[tris[:, 2]] - v[tris[:, 0]])
    fn /= np.maximum(P.norm(fn, axis=1)[:, None], 1e-20)
    rest = v[rig.landmarks]
    outward = outward_directions(rest)
    centre = P.mean_axis(rest, axis=0)
    a, b, w, tri, offsets = [], [], [], [], [0]
    for j, lm in enumerate(CONTOUR):
        reach = INNER_REACH * float(P.matmul(rest[lm] - centre, outward[j]))
        pts, segs = _line(v, tris, fn, rest[lm], outward[j], reach)
        a += [p[0] for p in pts]
        b += [p[1] for p in pts]
        w += [p[2] for p in pts]
        tri += [int(skin[s]) for s in segs] + [-1]
        offsets.append(len(a))
    return ContourLines(np.array(a, np.int64), np.array(b, np.int64), np.array(w), np.array(tri, np.int64),
                        np.array(offsets, np.int64))


def march(lines: ContourLines, world: np.ndarray, triangles: np.ndarray, landmarks: np.ndarray,
          camera_centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Contour points for one frame: ((C, 3) world points, (C,) int8 ``KEPT`` (the fixed vertex: the
    line faces the camera to its outer end, or not at all) or ``ON_SILHOUETTE``).

    world: (V, 3) posed vertices; triangles: (F, 3) rig triangles; landmarks: (68,) fixed vertex
    indices; camera_centre: (3,) world position of the centre of projection.
    """
    world = np.asarray(world, np.float64)
    pts = (1 - lines.w)[:, None] * world[lines.a] + lines.w[:, None] * world[lines.b]
    seg = np.maximum(lines.triangle, 0)
    c0, c1, c2 = (world[triangles[seg, k]] for k in range(3))
    n, to_camera = np.cross(c1 - c0, c2 - c0), camera_centre - c0
    facing = (P.sum_axis(n * to_camera, axis=1) > 0) & (lines.triangle >= 0)
    out = world[landmarks[list(CONTOUR)]].copy()
    how = np.zeros(len(CONTOUR), np.int8)
    for j in range(len(CONTOUR)):
        lo, hi = lines.offsets[j], lines.offsets[j + 1]
        front = facing[lo:hi - 1]
        if not front.any() or front[-1]:
            continue  # the line never leaves the camera's view (or never enters it): keep the vertex
        turns = np.flatnonzero(front[:-1] & ~front[1:])
        out[j] = pts[lo + int(turns[-1]) + 1]  # the outermost edge where the surface turns away
        how[j] = ON_SILHOUETTE
    return out, how
