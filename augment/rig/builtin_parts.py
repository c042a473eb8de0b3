"""Inner parts of the built-in head: eyeballs, eyelid rims, eyelashes, mouth cavity, teeth, gums, tongue.

Each builder returns a :class:`Piece`: vertices (n, 3), triangles (t, 3) local to the piece, a part
name per triangle and UVs per corner. Pieces whose vertices follow skin vertices (eyelid rims, lashes,
the mouth cavity) take the skin points they hang off, so a rebuilt skin (a blink) rebuilds them too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .builtin_skin import EYE_RADIUS, SkinGrid


@dataclass
class Piece:
    vertices: np.ndarray    # (n, 3) metres
    triangles: np.ndarray   # (t, 3) local indices
    parts: list[str]        # (t,) part names
    uvs: np.ndarray         # (t, 3, 2)
    vertex_uvs: np.ndarray | None = None  # (n, 2) per-vertex UVs, used when ``uvs`` is empty


def orient(vertices: np.ndarray, triangles: np.ndarray, towards: np.ndarray) -> np.ndarray:
    """Flip triangles so that their normal has a positive dot with ``towards`` (t, 3) or (3,)."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    flip = (n * towards).sum(-1) < 0
    out = triangles.copy()
    out[flip] = out[flip][:, [0, 2, 1]]
    return out


def _strip(rings: np.ndarray, closed: bool) -> np.ndarray:
    """Quads (q, 4) joining consecutive rings of an (R, N) index array (loops when ``closed``)."""
    r, n = rings.shape
    j = np.arange(n if closed else n - 1)
    k = (j + 1) % n
    q = [np.stack([rings[i, j], rings[i + 1, j], rings[i + 1, k], rings[i, k]], 1) for i in range(r - 1)]
    return np.concatenate(q)


def _quads_to_tris(q: np.ndarray) -> np.ndarray:
    return np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])


def _planar_uvs(vertices: np.ndarray, tris: np.ndarray, axes=(0, 1)) -> np.ndarray:
    v = vertices[:, list(axes)]
    lo, hi = v.min(0), v.max(0)
    uv = (v - lo) / np.maximum(hi - lo, 1e-9)
    return uv[tris].astype(np.float32)


# ---- eyes ------------------------------------------------------------------------------------------
def eyeball(centre: np.ndarray, segments: int = 20) -> Piece:
    """Sclera sphere, iris cap and pupil cap looking down +z, centred at ``centre``."""
    r = EYE_RADIUS
    a_pupil, a_iris = np.arcsin(0.0021 / r), np.arcsin(0.0062 / r)
    layers = [  # (polar angles of rings, radius, part, starts at the front pole)
        (np.linspace(0.0, a_pupil, 3)[1:], r + 0.00032, "pupil", True),
        (np.linspace(a_pupil * 0.85, a_iris, 4), r + 0.00016, "iris", False),
        (np.concatenate([np.linspace(a_iris * 0.9, 1.4, 4), np.linspace(1.75, 2.9, 4)]), r, "sclera", False),
    ]
    verts, tris, parts = [], [], []
    phi = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    for polar, radius, part, front_pole in layers:
        base = sum(len(v) for v in verts)
        pts = []
        if front_pole:
            pts.append(np.array([[0.0, 0.0, radius]]))
        for a in polar:
            pts.append(radius * np.stack([np.sin(a) * np.cos(phi), np.sin(a) * np.sin(phi), np.full_like(phi, np.cos(a))], 1))
        if part == "sclera":
            pts.append(np.array([[0.0, 0.0, -radius]]))
        pts = np.concatenate(pts)
        off = 1 if front_pole else 0
        rings = off + np.arange(len(polar) * segments).reshape(len(polar), segments)
        t = _quads_to_tris(_strip(rings, closed=True))
        if front_pole:
            j = np.arange(segments)
            t = np.concatenate([np.stack([np.zeros(segments, int), rings[0, j], rings[0, (j + 1) % segments]], 1), t])
        if part == "sclera":
            j = np.arange(segments)
            last = len(pts) - 1
            t = np.concatenate([t, np.stack([np.full(segments, last), rings[-1, j], rings[-1, (j + 1) % segments]], 1)])
        verts.append(pts)
        tris.append(t + base)
        parts += [part] * len(t)
    v = np.concatenate(verts)
    t = np.concatenate(tris)
    t = orient(v, t, (v[t].mean(1)))
    polar = np.arccos(np.clip(v[:, 2] / np.linalg.norm(v, axis=1), -1, 1))
    uv = np.stack([np.arctan2(v[:, 1], v[:, 0]) / (2 * np.pi) + 0.5, polar / np.pi], 1)
    return Piece(v + centre, t, parts, uv[t].astype(np.float32))


def eye_loop(grid: SkinGrid, side: float) -> np.ndarray:
    """Skin vertex indices around the eye slit on ``side``: upper lid medial→lateral, lower lid back."""
    a, b = grid.eye_cols
    cols = np.arange(a, b + 1)
    if side < 0:
        cols = grid.mirror_column(cols)
    up = grid.index(grid.eye_seam, cols)
    lo = grid.index(grid.eye_seam + 1, cols)
    return np.concatenate([up, lo[::-1]])


def lid_rim(skin: np.ndarray, loop: np.ndarray, centre: np.ndarray) -> Piece:
    """Two rings hanging from the eyelid margins into the eyeball, so no gap shows behind the lids.

    Vertices: (2 * n, 3); the loop itself is the skin's, so the quads index ``loop`` as -1 - k."""
    p = skin[loop]
    d = p - centre
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    ring1 = centre + d * (EYE_RADIUS - 0.0005)
    ring2 = centre + d * (EYE_RADIUS * 0.7)
    v = np.concatenate([ring1, ring2])
    n = len(loop)
    rings = np.stack([-1 - np.arange(n), np.arange(n), n + np.arange(n)])
    return Piece(v, _strip(rings, closed=True), ["skin"], np.zeros((0, 3, 2), np.float32))


def lashes(skin: np.ndarray, upper: np.ndarray, centre: np.ndarray) -> Piece:
    """A ribbon of lashes along the upper lid margin (skin vertices ``upper``, medial→lateral)."""
    p = skin[upper]
    d = p - centre
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    s = np.linspace(-1.0, 1.0, len(upper))
    length = 0.0042 * (1.0 - 0.6 * s * s) * (1.0 + 0.15 * s)
    out = 0.45 * d + np.array([0.0, 0.12, 1.0])   # mostly forward, so a frontal view sees a fringe
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    base = p + d * 0.0004
    mid = base + out * length[:, None] * 0.55 + d * length[:, None] * 0.10
    tip = base + out * length[:, None] + np.array([0.0, 0.0012, 0.0])
    v = np.concatenate([base, mid, tip])
    n = len(upper)
    q = _strip(np.arange(3 * n).reshape(3, n), closed=False)
    # u runs along the lid (about 100 strands of the renderer's lash mask), v from 0.5 (root) to 1 (tip)
    uv = np.stack([np.tile(np.linspace(0.0, 0.6, n), 3), np.repeat([0.5, 0.75, 1.0], n)], 1)
    return Piece(v, q, ["eyelashes"], np.zeros((0, 3, 2), np.float32), vertex_uvs=uv.astype(np.float32))


# ---- mouth -----------------------------------------------------------------------------------------
def mouth_loop(grid: SkinGrid) -> np.ndarray:
    """Skin vertex indices around the mouth slit: upper lip left→right corner, lower lip back."""
    a, b = grid.mouth_cols
    cols = np.arange(a, b + 1)
    up = grid.index(grid.mouth_seam, cols[::-1])
    lo = grid.index(grid.mouth_seam + 1, cols)
    return np.concatenate([up, lo])


def loop_angle(n_half: int) -> np.ndarray:
    """(2 n_half,) angle ψ round the mouth loop: 0 at the left corner, π/2 top, 3π/2 bottom.

    Corner vertices of the two lips get angles just either side of 0 / π so no two ring points meet."""
    t = (np.arange(n_half) + 0.5) / n_half * np.pi
    return np.concatenate([t, np.pi + t])


def mouth_cavity(skin: np.ndarray, loop: np.ndarray, front_z: float, centre_y: float) -> Piece:
    """A bag of rings behind the lips, closed at the back: the oral cavity (part ``mouth_interior``).

    Vertices: ring vertices then the back cap; the loop is the skin's (indexed as -1 - k)."""
    n = len(loop)
    psi = loop_angle(n // 2)
    p = skin[loop]
    depth = np.array([0.004, 0.012, 0.026, 0.042, 0.056])
    half_w = np.array([0.0, 0.021, 0.026, 0.023, 0.013])
    half_h = np.array([0.0, 0.010, 0.019, 0.018, 0.011])
    blend = np.array([0.25, 0.85, 1.0, 1.0, 1.0])
    rings = []
    for k in range(depth.size):
        lip = p + np.array([0.0, 0.0, -depth[k]])
        ell = np.stack([half_w[k] * np.cos(psi), centre_y + half_h[k] * np.sin(psi), np.full(n, front_z - depth[k])], 1)
        if k == 0:
            ell = np.stack([p[:, 0] * 1.02, p[:, 1] + 0.004 * np.sin(psi), np.full(n, 0.0)], 1)
            ell[:, 2] = p[:, 2] - depth[k]
        rings.append((1.0 - blend[k]) * lip + blend[k] * ell)
    cap = np.array([[0.0, centre_y, front_z - 0.062]])
    v = np.concatenate(rings + [cap])
    idx = np.stack([-1 - np.arange(n)] + [k * n + np.arange(n) for k in range(depth.size)])
    quads = _strip(idx, closed=True)
    last = idx[-1]
    j = np.arange(n)
    fan = np.stack([np.full(n, len(v) - 1), last[j], last[(j + 1) % n]], 1)
    return Piece(v, np.concatenate([_quads_to_tris(quads), fan]), ["mouth_interior"], np.zeros((0, 3, 2), np.float32))


def _arch(half_width: float, depth: float, widths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres (2n, 2) in (x, z-offset) and tangents of teeth of ``widths`` (n,) along a dental arch."""
    beta = np.linspace(0.0, np.pi / 2, 400)
    xz = np.stack([half_width * np.sin(beta), -depth * (1.0 - np.cos(beta)) ** 1.15], 1)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xz, axis=0), axis=1))])
    mids = (np.cumsum(widths) - widths / 2) / widths.sum() * s[-1]
    c = np.stack([np.interp(mids, s, xz[:, 0]), np.interp(mids, s, xz[:, 1])], 1)
    tan = np.stack([np.interp(mids + 1e-4, s, xz[:, 0]) - c[:, 0], np.interp(mids + 1e-4, s, xz[:, 1]) - c[:, 1]], 1)
    tan /= np.linalg.norm(tan, axis=1, keepdims=True)
    mirror = np.array([-1.0, 1.0])
    return np.concatenate([c * mirror, c]), np.concatenate([tan * np.array([1.0, -1.0]), tan])


def teeth_row(front_z: float, edge_y: float, upper: bool) -> Piece:
    """One row of 14 box teeth along an arch; crowns rise from ``edge_y`` (upper) or drop (lower)."""
    if upper:
        widths = np.array([8.6, 6.6, 7.6, 7.0, 6.6, 10.0, 9.5]) * 1e-3
        heights = np.array([10.5, 9.0, 10.5, 8.0, 7.5, 7.0, 6.5]) * 1e-3
        arch = _arch(0.0255, 0.040, widths)
    else:
        widths = np.array([5.4, 5.9, 6.8, 7.0, 7.1, 11.0, 10.5]) * 1e-3
        heights = np.array([9.0, 9.0, 10.0, 8.0, 7.5, 7.0, 6.5]) * 1e-3
        arch = _arch(0.0235, 0.039, widths)
    thick = np.array([6.5, 6.0, 7.5, 8.5, 8.5, 10.0, 10.0]) * 1e-3
    centres, tangents = arch
    widths, heights, thick = (np.concatenate([w, w]) for w in (widths, heights, thick))
    up = 1.0 if upper else -1.0
    verts, tris = [], []
    box = np.array([[0, 1, 2, 3], [4, 7, 6, 5], [0, 4, 5, 1], [1, 5, 6, 2], [2, 6, 7, 3], [3, 7, 4, 0]])
    for k in range(len(widths)):
        t = np.array([tangents[k, 0], 0.0, tangents[k, 1]])
        n = np.array([tangents[k, 1], 0.0, -tangents[k, 0]])
        n = n if n @ np.array([centres[k, 0], 0.0, 0.05 + centres[k, 1]]) > 0 else -n   # labial side out
        c = np.array([centres[k, 0], edge_y, front_z + centres[k, 1]]) - n * thick[k] / 2
        corners = []
        for level, (hw, ht) in enumerate(((0.46 * widths[k], 0.22 * thick[k]), (0.42 * widths[k], 0.5 * thick[k]))):
            y = up * heights[k] * level
            for sx, sn in ((-1, 1), (1, 1), (1, -1), (-1, -1)):
                corners.append(c + t * sx * hw + n * sn * ht + np.array([0.0, y, 0.0]))
        base = 8 * k
        verts.append(np.array(corners))
        tris.append(_quads_to_tris(box + base))
    v = np.concatenate(verts)
    t = np.concatenate(tris)
    centres3 = np.repeat(np.stack([vv.mean(0) for vv in verts]), 12, axis=0)   # 12 triangles per tooth
    t = orient(v, t, v[t].mean(1) - centres3)
    return Piece(v, t, ["teeth"], _planar_uvs(v, t, (0, 1)))


def gum_band(front_z: float, edge_y: float, crown: float, upper: bool) -> Piece:
    """A curved band of gum along the labial side of a tooth row, tucking back into the cavity wall."""
    half_width, depth = (0.0262, 0.041) if upper else (0.0242, 0.040)
    beta = np.linspace(-np.pi / 2, np.pi / 2, 25)
    x = half_width * np.sin(beta)
    z = front_z - depth * (1.0 - np.cos(beta)) ** 1.15
    out = np.stack([np.sin(beta) * depth / half_width, np.zeros_like(beta), np.cos(beta)], 1)
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    up = 1.0 if upper else -1.0
    rows = []
    for dy, dz in ((0.55 * crown, 0.0009), (crown + 0.002, 0.0012), (crown + 0.007, -0.004)):
        rows.append(np.stack([x, np.full_like(x, edge_y + up * dy), z], 1) + out * dz)
    v = np.concatenate(rows)
    n = len(beta)
    t = _quads_to_tris(_strip(np.arange(3 * n).reshape(3, n), closed=False))
    t = orient(v, t, np.concatenate([out, out, out])[t].mean(1))
    return Piece(v, t, ["gums_tongue"], _planar_uvs(v, t, (0, 1)))


def tongue(centre: np.ndarray, axes: np.ndarray, rings: int = 8, segments: int = 14) -> Piece:
    """A squashed ellipsoid lying on the floor of the mouth, flatter underneath."""
    polar = np.linspace(0.0, np.pi, rings + 2)[1:-1]
    az = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    pa, aa = np.meshgrid(polar, az, indexing="ij")
    unit = np.stack([np.sin(pa) * np.cos(aa), np.cos(pa), np.sin(pa) * np.sin(aa)], -1).reshape(-1, 3)
    unit = np.concatenate([[[0.0, 1.0, 0.0]], unit, [[0.0, -1.0, 0.0]]])
    squash = np.where(unit[:, 1:2] < 0, 0.45, 1.0) * np.array([[0.0, 1.0, 0.0]]) + np.array([[1.0, 0.0, 1.0]])
    v = centre + unit * axes * squash
    idx = 1 + np.arange(rings * segments).reshape(rings, segments)
    j = np.arange(segments)
    t = np.concatenate([
        np.stack([np.zeros(segments, int), idx[0, j], idx[0, (j + 1) % segments]], 1),
        _quads_to_tris(_strip(idx, closed=True)),
        np.stack([np.full(segments, len(v) - 1), idx[-1, j], idx[-1, (j + 1) % segments]], 1),
    ])
    t = orient(v, t, v[t].mean(1) - centre)
    return Piece(v, t, ["gums_tongue"], _planar_uvs(v, t, (0, 2)))
