"""Part labels for the ICT Face Model Light: ``usemtl`` groups, README vertex ranges, and the lips.

Pure functions over arrays; ``ict.py`` calls :func:`label_parts` once per import.
"""

from __future__ import annotations

import numpy as np

from .model import PART_ID

# usemtl material → part (README "Geometry" tables). M_BackHead holds head/neck, the mouth socket and
# the eye sockets; the mouth socket is split off by its vertex range below.
MATERIAL_PART: dict[str, str] = {
    "M_Face": "skin",
    "M_BackHead": "skin",
    "M_GumsTongue": "gums_tongue",
    "M_Teeth": "teeth",
    "M_ScleraLeft": "sclera",
    "M_ScleraRight": "sclera",
    "M_IrisLeft": "iris",
    "M_IrisRight": "iris",
    "M_LacrimalFluid": "eye_overlay",
    "M_EyeBlend": "eye_overlay",
    "M_EyeOcclusion": "eye_overlay",
    "M_EyeLashes": "eyelashes",
}
MOUTH_SOCKET = (11248, 13294)  # README "Mouth socket" vertex range [11248:13293]
FACE_MESH = (0, 9409)          # README "Face" vertex range [0:9408]
OUTER_LIP = tuple(range(48, 60))  # iBUG outer lip contour, mouth corner 48 → 54 → back


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(N,) bool: even-odd test of (N, 2) points against a closed (M, 2) polygon."""
    x, y = points[:, 0:1], points[:, 1:2]            # (N, 1)
    xa, ya = polygon[:, 0], polygon[:, 1]            # (M,)
    xb, yb = np.roll(xa, -1), np.roll(ya, -1)
    crosses = (ya > y) != (yb > y)                   # (N, M) the edge spans the point's y
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = xa + (y - ya) * (xb - xa) / (yb - ya)
    return ((crosses & (x < x_at)).sum(axis=1) % 2) == 1


def closed_catmull_rom(points: np.ndarray, samples_per_segment: int = 12) -> np.ndarray:
    """(M * s, D) points of the closed uniform Catmull-Rom curve through (M, D) points.

    The 12 lip landmarks joined by straight lines cut the Cupid's bow and the lip corners; the
    smooth curve through them follows the vermilion border much more closely.
    """
    p0, p1, p2, p3 = (np.roll(points, k, axis=0) for k in (1, 0, -1, -2))
    t = np.linspace(0.0, 1.0, samples_per_segment, endpoint=False)[None, :, None]  # (1, s, 1)
    a, b, c, d = (x[:, None, :] for x in (p0, p1, p2, p3))
    curve = 0.5 * (2 * b + (c - a) * t + (2 * a - 5 * b + 4 * c - d) * t**2 + (3 * b - a - 3 * c + d) * t**3)
    return curve.reshape(-1, points.shape[1])


def lip_polygons(vertices: np.ndarray, polygon_offsets: np.ndarray, polygon_vertices: np.ndarray,
                 candidate: np.ndarray, landmarks: np.ndarray) -> np.ndarray:
    """(P,) bool: candidate polygons whose centroid, seen from the front (x, y), lies inside the outer lip
    contour (a smooth curve through landmarks 48–59). Whole polygons, not triangles, so the two halves
    of a quad never disagree (a saw-tooth border). Inner lip surfaces that roll into the mouth project
    inside the contour too, which is what we want (they are the red of the lips).
    """
    contour = closed_catmull_rom(vertices[landmarks[list(OUTER_LIP)], :2])  # (12 * s, 2)
    sizes = np.diff(polygon_offsets)
    centroids = np.add.reduceat(vertices[polygon_vertices, :2], polygon_offsets[:-1], axis=0) / sizes[:, None]
    inside = np.zeros(sizes.shape[0], dtype=bool)
    idx = np.flatnonzero(candidate)
    inside[idx] = points_in_polygon(centroids[idx], contour)
    return inside


def uv_islands(triangles: np.ndarray, triangle_uvs: np.ndarray) -> np.ndarray:
    """(F,) island id: triangles joined through corners that share both the vertex and the UV."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    uv_key = np.round(triangle_uvs.reshape(-1, 2).astype(np.float64) * 1e6).astype(np.int64)
    corners = np.concatenate([triangles.reshape(-1, 1).astype(np.int64), uv_key], axis=1)  # (3F, 3)
    _, corner_id = np.unique(corners, axis=0, return_inverse=True)
    corner_id = corner_id.reshape(-1, 3)
    n = int(corner_id.max()) + 1 if corner_id.size else 0
    graph = coo_matrix((np.ones(corner_id.size), (corner_id.ravel(), np.roll(corner_id, 1, axis=1).ravel())), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    return label[corner_id[:, 0]]


def ray_hits(origins: np.ndarray, direction: np.ndarray, tri_points: np.ndarray) -> np.ndarray:
    """(R,) index of the first triangle hit by each ray (-1: none). origins (R, 3), direction (3,),
    tri_points (F, 3, 3). Möller–Trumbore, vectorised over rays × triangles (small F only)."""
    e1 = tri_points[:, 1] - tri_points[:, 0]                       # (F, 3)
    e2 = tri_points[:, 2] - tri_points[:, 0]
    p = np.cross(direction, e2)                                    # (F, 3)
    det = np.einsum("fi,fi->f", e1, p)
    ok = np.abs(det) > 1e-18
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origins[:, None, :] - tri_points[None, :, 0]               # (R, F, 3)
    u = np.einsum("rfi,fi->rf", s, p) * inv
    q = np.cross(s, e1[None])                                      # (R, F, 3)
    v = np.einsum("i,rfi->rf", direction, q) * inv
    t = np.einsum("rfi,fi->rf", q, e2) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    t = np.where(hit, t, np.inf)
    first = t.argmin(axis=1)
    return np.where(np.isfinite(t.min(axis=1)), first, -1)


def eye_axis(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Centre, forward axis (+z-ish unit), inner and outer radius of the (n, 3) iris-ring vertices.

    The ring is nearly planar, so its axis is the direction of least spread.
    """
    centre = points.mean(axis=0)
    _, vecs = np.linalg.eigh((points - centre).T @ (points - centre))
    axis = vecs[:, 0] * np.sign(vecs[2, 0] or 1.0)
    rel = points - centre
    radial = np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)
    return centre, axis, float(radial.min()), float(radial.max())


def pupil_triangles(vertices: np.ndarray, triangles: np.ndarray, triangle_uvs: np.ndarray,
                    iris_groups: list[np.ndarray]) -> tuple[np.ndarray, list[dict]]:
    """(F,) bool pupil mask and per-eye geometry (centre, axis, pupil and iris radius in metres).

    ICT's iris material per eye is several UV islands: the largest is the visible iris ring (an annulus
    in UV and in space with a hole of about 1.35 mm radius, iris radius about 7.5 mm); the others sit
    behind it inside the eyeball. The pupil is every island that rays along the eye's axis through
    the hole reach first; islands never seen through the hole stay ``iris``. PupilDilate widens the hole.
    """
    pupil = np.zeros(triangles.shape[0], dtype=bool)
    eyes = []
    for group in iris_groups:  # (n,) triangle indices of one eye's iris material
        if group.size == 0:
            continue
        island = uv_islands(triangles[group], triangle_uvs[group])
        ring = np.bincount(island).argmax()
        centre, axis, r_in, r_out = eye_axis(vertices[np.unique(triangles[group[island == ring]])])
        behind = group[island != ring]
        # rays on a polar grid inside the hole, starting 5 mm in front of the ring, looking back along the axis
        u = np.cross(axis, [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        w = np.cross(axis, u)
        rho, phi = np.meshgrid(np.linspace(0.0, 0.8 * r_in, 4), np.linspace(0, 2 * np.pi, 12, endpoint=False))
        origins = centre + 0.005 * axis + (rho.ravel()[:, None] * np.cos(phi.ravel())[:, None]) * u \
            + (rho.ravel()[:, None] * np.sin(phi.ravel())[:, None]) * w
        hits = ray_hits(origins, -axis, vertices[triangles[behind]])
        seen = np.unique(island[island != ring][hits[hits >= 0]])
        pupil[behind[np.isin(island[island != ring], seen)]] = True
        eyes.append({"centre": centre.round(6).tolist(), "axis": axis.round(6).tolist(),
                     "pupil_radius": round(r_in, 6), "iris_radius": round(r_out, 6)})
    return pupil, eyes


def label_parts(vertices: np.ndarray, triangles: np.ndarray, triangle_polygon: np.ndarray,
                polygon_offsets: np.ndarray, polygon_vertices: np.ndarray, triangle_uvs: np.ndarray,
                materials: list[str], landmarks: np.ndarray, pupil_deltas: list[np.ndarray]
                ) -> tuple[np.ndarray, np.ndarray, dict]:
    """Per-triangle and per-vertex part ids, and metadata: how they were made, the eyes' geometry.

    vertices: (V, 3) metres; triangles: (F, 3); triangle_polygon: (F,) source polygon of each triangle;
    polygon_offsets/vertices: the OBJ polygons; triangle_uvs: (F, 3, 2); materials: (F,) usemtl names;
    landmarks: (68,);
    pupil_deltas: PupilDilate deltas (V, 3), used only to report the pupil zone.
    """
    names = np.array([MATERIAL_PART.get(m, "other") for m in materials])
    tri_part = np.array([PART_ID[n] for n in names], dtype=np.uint8) if names.size else np.zeros(0, np.uint8)
    # Any corner in the socket range: 148 triangles join the socket to the innermost ring of the face
    # mesh (vertices 6632-6705), deep behind the lips; they belong to the mouth interior too.
    lo, hi = MOUTH_SOCKET
    in_socket = ((triangles >= lo) & (triangles < hi)).any(axis=1)
    tri_part[in_socket & (tri_part == PART_ID["skin"])] = PART_ID["mouth_interior"]
    on_face = ((triangles >= FACE_MESH[0]) & (triangles < FACE_MESH[1])).all(axis=1) & (tri_part == PART_ID["skin"])
    face_polygons = np.zeros(polygon_offsets.shape[0] - 1, dtype=bool)
    face_polygons[triangle_polygon[on_face]] = True
    lips = lip_polygons(vertices, polygon_offsets, polygon_vertices, face_polygons, landmarks)[triangle_polygon]
    tri_part[lips] = PART_ID["lips"]
    mat = np.asarray(materials)
    pupil, eyes = pupil_triangles(vertices, triangles, triangle_uvs,
                                  [np.flatnonzero(mat == m) for m in ("M_IrisLeft", "M_IrisRight")])
    tri_part[pupil] = PART_ID["pupil"]
    vertex_part = vertex_parts_from_triangles(vertices.shape[0], triangles, tri_part)
    moved = sorted({int(i) for d in pupil_deltas for i in np.flatnonzero(np.linalg.norm(d, axis=1) > 1e-4)})
    note = (f"materials → parts {MATERIAL_PART}; triangles touching the mouth socket vertices [{lo}:{hi - 1}] → "
            f"mouth_interior; lips = face polygons inside the frontal projection of a smooth closed curve "
            f"through landmarks 48-59 ({int(lips.sum())} triangles); pupil = the iris-material UV islands behind "
            f"the iris ring that rays along the eye axis through the ring's hole reach ({int(pupil.sum())} "
            f"triangles); PupilDilate_L/R (not imported) move {len(moved)} vertices to widen the hole; the sclera "
            f"part is the whole eyeball shell including the cornea dome in front of the iris (see 'eyes')")
    eye_info = dict(zip(("left", "right"), eyes))  # M_IrisLeft is the subject's left eye (+x)
    return tri_part, vertex_part, {"parts_note": note, "eyes": eye_info}


def vertex_parts_from_triangles(n_vertices: int, triangles: np.ndarray, tri_part: np.ndarray) -> np.ndarray:
    """(V,) uint8: the part of the triangles around each vertex; on a border the lower part id wins
    (skin before lips), so lip vertices are those strictly inside the lips. Unused vertices → other.
    """
    out = np.full(n_vertices, 255, dtype=np.uint8)
    np.minimum.at(out, triangles.reshape(-1), np.repeat(tri_part, 3))
    out[out == 255] = PART_ID["other"]
    return out
