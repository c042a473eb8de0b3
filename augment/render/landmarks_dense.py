"""Dense landmarks: a fixed set of N surface points over the head's skin, the same on every identity
and expression of a rig (pure numpy).

Each point is a triangle of the rig and barycentric weights in it, chosen once per rig from its rest
(canonical) mesh, so that it follows the surface wherever the rig's vertices go. The points are
spread evenly over the skin and lips (face, ears, scalp and neck) by *farthest-point sampling* on
the rest surface: candidates are ``CANDIDATES`` fixed barycentric points of every skin and lips
triangle; the first point is the candidate nearest the nose tip (iBUG 30), and each next one is the
candidate farthest (straight-line distance on the rest mesh) from all points chosen so far, the
lowest index winning ties. There is no random seed: the set is a function of the rig alone. The
order is the sampling order, so the first 320 points of the 700-point set are the 320-point set.

The construction uses only elementwise IEEE arithmetic (squared distances summed x, y, z in that
order, ``minimum``, ``argmax``), so every CPU chooses the same points bit for bit (``portable``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..rig.model import PART_ID, FaceRig
from . import labels as L
from .visibility import OCCLUSION_EPS_M, occluded_by, visible

MAX_DENSE = 4096
"""Most dense points a rig's set can have (the recipe's ``output.dense_landmarks`` bound)."""
CANDIDATES = np.array([[1 / 3, 1 / 3, 1 / 3], [2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])
"""(4, 3) barycentric candidate points per triangle: its centroid and the centroids of its corners' thirds."""
NOSE_TIP = 30
DENSE_PARTS = ("skin", "lips")


@dataclass(frozen=True)
class DenseLandmarks:
    """N surface points of a rig: point i = Σ_k barycentric[i, k] · vertex triangles[triangle[i], k]."""

    triangle: np.ndarray
    """(N,) int64 rig triangle holding each point."""
    barycentric: np.ndarray
    """(N, 3) float64 weights of the triangle's three corners (non-negative, summing to 1)."""

    def points(self, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
        """(N, 3) float64 points on (V, 3) ``vertices`` of a rig with (F, 3) ``triangles``: the three
        corners weighted and summed in corner order (the same bits everywhere)."""
        v = np.asarray(vertices, np.float64)
        corner = triangles[self.triangle]
        b = self.barycentric
        return b[:, 0:1] * v[corner[:, 0]] + b[:, 1:2] * v[corner[:, 1]] + b[:, 2:3] * v[corner[:, 2]]


def _squared_distance(points: np.ndarray, p: np.ndarray) -> np.ndarray:
    d = points - p
    return d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]


@functools.lru_cache(maxsize=8)
def dense_landmarks(rig: FaceRig, n: int) -> DenseLandmarks:
    """The ``n`` dense points of ``rig`` (memoised per rig object and count); 1 <= n <= MAX_DENSE."""
    if not 1 <= n <= MAX_DENSE:
        raise InputError(f"output.dense_landmarks must lie in [1, {MAX_DENSE}] (or be 0), got {n}")
    tris = np.flatnonzero(np.isin(rig.triangle_parts, [PART_ID[p] for p in DENSE_PARTS]))
    v = rig.canonical.astype(np.float64)
    c = rig.triangles[tris]
    # (T·4, 3) candidates, triangle-major; the same weighted sum as DenseLandmarks.points
    cand = np.concatenate([w[0] * v[c[:, 0]] + w[1] * v[c[:, 1]] + w[2] * v[c[:, 2]] for w in CANDIDATES])
    cand = cand.reshape(len(CANDIDATES), len(tris), 3).transpose(1, 0, 2).reshape(-1, 3)
    if n > len(cand):
        raise InputError(f"output.dense_landmarks {n}: rig {rig.name!r} has only {len(cand)} candidate points "
                         f"(4 per skin or lips triangle)")
    chosen = np.empty(n, np.int64)
    chosen[0] = int(np.argmin(_squared_distance(cand, v[rig.landmarks[NOSE_TIP]])))
    nearest = _squared_distance(cand, cand[chosen[0]])
    for i in range(1, n):
        chosen[i] = int(np.argmax(nearest))
        np.minimum(nearest, _squared_distance(cand, cand[chosen[i]]), out=nearest)
    k = len(CANDIDATES)
    return DenseLandmarks(tris[chosen // k].astype(np.int64), CANDIDATES[chosen % k].copy())


def dense_labels(points: np.ndarray, hit: dict[str, np.ndarray], triangle_parts: np.ndarray, K: np.ndarray,
                 R: np.ndarray, t: np.ndarray, cam, hair_coverage: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per-frame labels of the (N, 3) world dense points, from the hit record of each one's ray from
    the camera centre (``arrays.cast_through_lashes``) and (N,) hair coverage (or None): ``dense_landmarks_2d`` (N, 2) px,
    ``dense_landmarks_3d_world`` / ``_3d_camera`` (N, 3) m, ``dense_landmarks_visible`` /
    ``_in_frame`` (N,) bool and ``dense_landmarks_occluded_by`` (N,) int8 (``render.visibility``)."""
    uv, z = L.project(points, K, R, t)
    frame = L.in_frame(uv, z, cam.width, cam.height)
    centre = -R.T @ t
    dist = np.sqrt(_squared_distance(points, centre))
    code = occluded_by(hit, dist, np.full(len(points), OCCLUSION_EPS_M), frame, triangle_parts, hair_coverage)
    return {"dense_landmarks_2d": uv.astype(np.float32), "dense_landmarks_visible": visible(code),
            "dense_landmarks_in_frame": frame, "dense_landmarks_occluded_by": code,
            "dense_landmarks_3d_world": points.astype(np.float32),
            "dense_landmarks_3d_camera": L.to_camera(points, R, t).astype(np.float32)}
