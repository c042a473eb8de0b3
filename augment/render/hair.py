"""Hair strands per frame and in the label pass (pure numpy; render/mitsuba.py builds the meshes).

Strands are drawn as ribbons: two vertices per control point, spread across the strand by its radius
and turned to face the first camera, with normals tilted towards the ribbon's edges so the ``hair``
BSDF sees a round fibre (its offset across the fibre comes from the shading normal; its local y axis,
the fibre, from the texture's v running along the strand). Mitsuba's own curve shapes cost every ray
in the scene about twice its time once a single curve is present (Embree traverses curves apart from
triangles), which made a hair frame 3-7x a bare one; ribbons are plain triangles.

Every strand moves with the skin at its root: its rest control points are shifted by the root's
displacement (the barycentric mix of its triangle's vertex displacements), then the head pose
is applied with the rest of the face. Brows thereby follow expressions and scalp hair the head.

Landmarks hidden by hair: a single strand in front of a point does not hide it (it covers a
small part of the point's pixel); dense hair does. The rule: hair hides a landmark when it covers
at least ``HIDE_COVERAGE`` of the landmark's pixel, measured by ``BUNDLE`` x ``BUNDLE`` rays
spread over that pixel (a strand counts when it is hit more than ``OCCLUSION_EPS_M`` in front of
the point). The landmark's own ray passes through strands to find what else lies in front.
"""

from __future__ import annotations

import numpy as np

from .. import portable
from ..scene.assets.hair import HairGroup
from .visibility import HIDE_COVERAGE  # noqa: F401  (the rule's threshold, documented above)

BUNDLE = 4
"""Rays per side of the square grid cast over a landmark's pixel to measure hair coverage."""


def root_positions(group: HairGroup, vertices: np.ndarray, rig_triangles: np.ndarray) -> np.ndarray:
    """(S, 3) float64 positions of the strands' roots on the (V, 3) ``vertices`` (any frame)."""
    corners = rig_triangles[group.root_triangle]
    v = np.asarray(vertices, np.float64)
    b = group.root_bary.astype(np.float64)
    return v[corners[:, 0]] * b[:, :1] + v[corners[:, 1]] * b[:, 1:2] + v[corners[:, 2]] * b[:, 2:]


def posed_strands(group: HairGroup, vertices: np.ndarray, rig_triangles: np.ndarray,
                  rotation: np.ndarray | None = None) -> np.ndarray:
    """(S, K, 3) float64 control points of ``group`` on the frame's (V, 3) ``vertices`` (rig or world
    space): each strand's rest shape, turned by ``rotation`` (3, 3) (the head's), set on its root."""
    pts = group.points.astype(np.float64)
    shape = pts - pts[:, :1]
    if rotation is not None:
        shape = portable.matmul(shape, np.asarray(rotation, np.float64).T)
    return shape + root_positions(group, vertices, rig_triangles)[:, None, :]


EDGE_TILT = 0.9
"""How far a ribbon's edge normals lean out of its plane (tangent of the lean): the shading normal turns
across the ribbon as a cylinder's would, up to atan(0.9) = 42 degrees at the edges."""


def ribbon_layout(strands: int, points: int) -> tuple[np.ndarray, np.ndarray]:
    """Faces ((S·(K-1)·2, 3) uint32) and texture coordinates ((S·K·2, 2) float32: u across, v along the
    strand) of ``strands`` ribbons of ``points`` control points (vertex 2k, 2k+1: the two edges at point k)."""
    k = np.arange(points - 1)
    quad = np.stack([2 * k, 2 * k + 1, 2 * k + 2, 2 * k + 2, 2 * k + 1, 2 * k + 3], 1).reshape(-1, 3)
    faces = (quad[None] + (2 * points * np.arange(strands))[:, None, None]).reshape(-1, 3)
    v = np.repeat(np.arange(points) / max(points - 1, 1), 2)
    u = np.tile([0.0, 1.0], points)
    uv = np.tile(np.stack([u, v], 1), (strands, 1))
    return faces.astype(np.uint32), uv.astype(np.float32)


def ribbon_vertices(world: np.ndarray, radius: np.ndarray, eye: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions and unit normals ((S·K·2, 3) float32 each) of ribbons along (S, K, 3) world strands,
    ``radius`` (K,) wide either side of the strand, facing the point ``eye`` (3,)."""
    p = np.asarray(world, np.float64)
    tangent = np.concatenate([p[:, 1:2] - p[:, :1], p[:, 2:] - p[:, :-2], p[:, -1:] - p[:, -2:-1]], axis=1)
    side = _unit(np.cross(tangent, np.asarray(eye, np.float64) - p))
    normal = _unit(np.cross(side, tangent))
    r = np.asarray(radius, np.float64)[None, :, None]
    pos = np.stack([p - side * r, p + side * r], axis=2)
    nrm = _unit(np.stack([normal - EDGE_TILT * side, normal + EDGE_TILT * side], axis=2))
    return pos.reshape(-1, 3).astype(np.float32), nrm.reshape(-1, 3).astype(np.float32)


def _unit(v: np.ndarray) -> np.ndarray:
    n = portable.norm(v, axis=-1)[..., None]
    return v / np.where(n < 1e-12, 1.0, n)


def bundle_rays(uv: np.ndarray, K: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(N·B², 3) float32 unit world directions of B² (``BUNDLE``) rays spread over the pixel around
    each of the (N, 2) projected landmarks ``uv`` (K: intrinsics, R: world→camera rotation)."""
    offs = (np.arange(BUNDLE) + 0.5) / BUNDLE - 0.5
    ox, oy = np.meshgrid(offs, offs)
    pix = uv[:, None, :] + np.stack([ox.ravel(), oy.ravel()], 1)[None]
    pix = pix.reshape(-1, 2)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    cam = np.stack([(pix[:, 0] - cx) / fx, (pix[:, 1] - cy) / fy, np.ones(len(pix))], 1)
    d = portable.matmul(cam, R)
    return (d / portable.norm(d, axis=1)[:, None]).astype(np.float32)


def hair_coverage(hair_class: np.ndarray, t: np.ndarray, distance: np.ndarray, eps: float) -> np.ndarray:
    """(N,) fraction of each landmark's bundle rays ((N·B²,) hit class and distance) that meet hair
    more than ``eps`` in front of the landmark at ``distance`` (N,)."""
    n = len(distance)
    hit = (hair_class > 0) & (t < np.repeat(distance, BUNDLE * BUNDLE) - eps)
    return hit.reshape(n, BUNDLE * BUNDLE).mean(axis=1)
