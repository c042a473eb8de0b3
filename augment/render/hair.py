"""Hair strands per frame and in the label pass (pure numpy; render/mitsuba.py builds the curves).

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


def curve_buffer(world: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """(S·K·4,) float32 flattened [x, y, z, radius] control points of (S, K, 3) world strands."""
    out = np.empty(world.shape[:2] + (4,), np.float32)
    out[..., :3] = world
    out[..., 3] = radius[None, :]
    return out.ravel()


def curve_file_text(strands: int, points: int) -> bytes:
    """A ``linearcurve`` file of ``strands`` curves of ``points`` control points each, all at the
    origin: it fixes the curves' layout; the positions are set through the scene parameters."""
    return (b"0 0 0 0.0001\n" * points + b"\n") * strands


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
