"""Assembly of the built-in head: the skin grid plus the inner pieces in one indexed mesh.

Pieces that hang off skin vertices (eyelid rims, lashes, mouth cavity) are rebuilt from the skin for
any eyelid pose, so eyelid shapes are exact differences of two assembled meshes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .builtin_face import lip_mask, skin_points
from .builtin_parts import (Piece, eye_loop, eyeball, gum_band, lashes, lid_rim, mouth_cavity, mouth_loop,
                            orient, teeth_row, tongue)
from .builtin_skin import EYE_CENTRE, MOUTH_Y, LidPose, SkinGrid, grid_params, grid_polygons, make_grid
from .model import PART_ID

MIRROR = np.array([-1.0, 1.0, 1.0])


@dataclass
class HeadMesh:
    """The assembled neutral head and where each piece lives in it."""

    grid: SkinGrid
    vertices: np.ndarray           # (V, 3)
    triangles: np.ndarray          # (F, 3)
    triangle_parts: np.ndarray     # (F,) uint8
    triangle_uvs: np.ndarray       # (F, 3, 2)
    polygon_offsets: np.ndarray    # (P + 1,)
    polygon_vertices: np.ndarray   # (N,)
    vertex_parts: np.ndarray       # (V,) uint8
    ranges: dict[str, np.ndarray] = field(default_factory=dict)   # piece name -> global vertex indices
    loops: dict[str, np.ndarray] = field(default_factory=dict)    # skin loops round the slits
    landmarks_at: dict[str, float] = field(default_factory=dict)  # reference heights and depths


def _skin_uvs(grid: SkinGrid, tris: np.ndarray) -> np.ndarray:
    theta, phi, _ = grid_params(grid)
    u = (theta + np.pi) / (2 * np.pi)
    v = (phi + np.pi / 2) / np.pi
    uv = np.stack([u[tris], v[tris]], -1)
    # corners past the back seam (θ = π) wrap to u = 1
    wrap = (uv[..., 0].max(1, keepdims=True) > 0.75) & (uv[..., 0] < 0.25)
    uv[..., 0] = np.where(wrap, uv[..., 0] + 1.0, uv[..., 0])
    return uv.astype(np.float32)


def _eye_pieces(skin: np.ndarray, grid: SkinGrid) -> dict[str, Piece]:
    out = {}
    for side, tag in ((1.0, "L"), (-1.0, "R")):
        c = EYE_CENTRE * np.array([side, 1.0, 1.0])
        ball = eyeball(c)
        if side < 0:   # mirror the left construction so the two eyes are exact mirror images
            left = eyeball(EYE_CENTRE)
            ball = Piece(left.vertices * MIRROR, left.triangles[:, [0, 2, 1]], left.parts, left.uvs[:, [0, 2, 1]])
        out[f"eye_{tag}"] = ball
        loop = eye_loop(grid, side)
        out[f"rim_{tag}"] = lid_rim(skin, loop, c)
        upper = loop[: len(loop) // 2]
        out[f"lashes_{tag}"] = lashes(skin, upper, c)
    return out


def rebuild_dependents(mesh: HeadMesh, skin: np.ndarray) -> np.ndarray:
    """(V, 3) full vertex array for new skin points: rims and lashes follow, other pieces stay."""
    v = mesh.vertices.copy()
    n_skin = mesh.grid.n_vertices
    v[:n_skin] = skin
    for side, tag in ((1.0, "L"), (-1.0, "R")):
        c = EYE_CENTRE * np.array([side, 1.0, 1.0])
        loop = mesh.loops[f"eye_{tag}"]
        v[mesh.ranges[f"rim_{tag}"]] = lid_rim(skin, loop, c).vertices
        v[mesh.ranges[f"lashes_{tag}"]] = lashes(skin, loop[: len(loop) // 2], c).vertices
    return v


def posed_head(mesh: HeadMesh, pose: LidPose) -> np.ndarray:
    """(V, 3) vertices with the eyelids in ``pose``."""
    return rebuild_dependents(mesh, skin_points(mesh.grid, pose, neutral=mesh.vertices[: mesh.grid.n_vertices]))


def _mouth_pieces(skin: np.ndarray, grid: SkinGrid) -> tuple[dict[str, Piece], dict[str, float]]:
    loop = mouth_loop(grid)
    mid = grid.index(grid.mouth_seam, grid.theta.size // 2)
    lip_z = float(skin[mid, 2])
    front = lip_z - 0.0105
    ref = {"lip_z": lip_z, "teeth_front_z": front}
    pieces = {
        "cavity": mouth_cavity(skin, loop, lip_z - 0.002, MOUTH_Y - 0.002),
        "teeth_upper": teeth_row(front, MOUTH_Y - 0.0030, upper=True),
        "teeth_lower": teeth_row(front - 0.0035, MOUTH_Y - 0.0010, upper=False),
        "gums_upper": gum_band(front, MOUTH_Y - 0.0030, 0.0085, upper=True),
        "gums_lower": gum_band(front - 0.0035, MOUTH_Y - 0.0010, 0.0078, upper=False),
        "tongue": tongue(np.array([0.0, MOUTH_Y - 0.0115, front - 0.030]), np.array([0.0205, 0.0085, 0.028])),
    }
    return pieces, ref


def build_head() -> HeadMesh:
    """Assemble the neutral head (deterministic; no randomness)."""
    grid = make_grid()
    skin = skin_points(grid)
    quads, pole_tris = grid_polygons(grid)
    skin_tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]], pole_tris])
    pieces = _eye_pieces(skin, grid)
    mouth, ref = _mouth_pieces(skin, grid)
    pieces.update(mouth)

    verts = [skin]
    tris = [skin_tris]
    uvs = [_skin_uvs(grid, skin_tris)]
    theta, phi, rows = grid_params(grid)
    above = rows <= grid.mouth_seam
    lips = lip_mask(skin[:, 0], skin[:, 1], above)
    # a quad is red when 3 of its 4 corners are, so both of its triangles agree
    quad_lips = lips[quads].sum(1) >= 3
    tri_lips = np.concatenate([quad_lips, quad_lips, lips[pole_tris].all(1)])
    parts = [np.where(tri_lips, PART_ID["lips"], PART_ID["skin"]).astype(np.uint8)]
    polys = [list(q) for q in quads] + [list(t) for t in pole_tris]
    ranges: dict[str, np.ndarray] = {"skin": np.arange(len(skin))}
    for name, piece in pieces.items():
        offset = sum(len(x) for x in verts)
        g = _piece_triangles(name, piece, offset, grid, np.concatenate(verts + [piece.vertices]))
        ranges[name] = offset + np.arange(len(piece.vertices))
        verts.append(piece.vertices)
        tris.append(g)
        parts.append(np.array([PART_ID[p] for p in piece.parts], np.uint8) if len(piece.parts) == len(g)
                     else np.full(len(g), PART_ID[piece.parts[0]], np.uint8))
        if len(piece.uvs) == len(g):
            uvs.append(piece.uvs)
        elif piece.vertex_uvs is not None:
            uvs.append(piece.vertex_uvs[g - offset])
        else:
            uvs.append(_generic_uvs(np.concatenate(verts), g))
        polys += [list(t) for t in g]
    v = np.concatenate(verts)
    t = np.concatenate(tris)
    tp = np.concatenate(parts)
    vp = np.zeros(len(v), np.uint8)
    vp[t[:, 0]] = tp
    vp[t[:, 1]] = tp
    vp[t[:, 2]] = tp
    vp[: len(skin)] = np.where(lips, PART_ID["lips"], PART_ID["skin"])
    loops = {"mouth": mouth_loop(grid), "eye_L": eye_loop(grid, 1.0), "eye_R": eye_loop(grid, -1.0)}
    offs = np.concatenate([[0], np.cumsum([len(p) for p in polys])]).astype(np.int32)
    return HeadMesh(grid, v.astype(np.float64), t.astype(np.int32), tp, np.concatenate(uvs).astype(np.float32),
                    offs, np.concatenate(polys).astype(np.int32), vp, ranges, loops, ref)


def _piece_triangles(name: str, piece: Piece, offset: int, grid: SkinGrid, vertices: np.ndarray) -> np.ndarray:
    """(t, 3) global triangles of ``piece`` placed at ``offset``; hanging pieces index skin loops by -1 - k."""
    local = piece.triangles
    if local.shape[1] == 4:
        local = np.concatenate([local[:, [0, 1, 2]], local[:, [0, 2, 3]]])
    if not name.startswith(("rim_", "lashes_", "cavity")):
        return local + offset
    if name.startswith("lashes_"):
        g = local + offset
    else:
        loop = mouth_loop(grid) if name == "cavity" else eye_loop(grid, 1.0 if name.endswith("L") else -1.0)
        g = np.where(local < 0, loop[np.clip(-1 - local, 0, None)], local + offset)
    return orient(vertices, g, _facing(name, vertices[g].mean(1)))


def _facing(name: str, centroids: np.ndarray) -> np.ndarray:
    """(t, 3) directions the triangles of a hanging piece should face."""
    if name == "cavity":   # into the cavity: towards the axis through the mouth
        return np.array([0.0, MOUTH_Y, 0.0]) * np.array([0, 1, 0]) - centroids * np.array([1, 1, 0])
    if name.startswith("rim_"):  # towards the eye's gaze axis, i.e. over the eyeball
        c = EYE_CENTRE * (MIRROR if name.endswith("R") else 1.0)
        return (c - centroids) * np.array([1, 1, 0])
    return np.broadcast_to(np.array([0.0, 0.2, 1.0]), centroids.shape)   # lashes face forward


def _generic_uvs(vertices: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Front-projected UVs for pieces without their own parametrisation."""
    v = vertices[:, :2]
    uv = (v - np.array([-0.1, -0.2])) / 0.32
    return uv[tris].astype(np.float32)
