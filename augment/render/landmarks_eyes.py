"""Iris, pupil and gaze labels from the rig's own eye geometry (pure numpy).

Per rig, once (from the rest mesh): each eye's iris ring is the largest UV island of that eye's
``iris`` triangles (ICT's iris material also has islands inside the eyeball; the built-in head's is
one annulus). Its *limbus* is the ring's outer boundary (vertices within ``BOUNDARY_M`` of its largest
radius about the ring's axis) and its *pupil edge* the ring's inner boundary, the hole the pupil is
seen through.

Per frame, from the posed vertices: the iris centre is the mean of the limbus vertices, the iris
radius their mean distance from it; the pupil centre the mean of the pupil-edge vertices. The gaze is
the limbus plane's normal, pointing out of the eyeball (away from the mean of the eye's sclera
vertices). In the image, a centre is its projection and a radius the mean pixel distance from the
projected centre to the projected boundary (the circle is an ellipse off-axis; this is its mean radius).

The pupil radius is the dark disc the render shows, not the ring's hole: the iris texture paints the
pupil at ``pupil_fraction`` of the ring's outer radius (``scene.assets.eyes``), and the rig's own
pupil geometry is dark too, so the disc reaches whichever is larger, the painted pupil or the
geometric one (the hole, or a pupil cap lying in front of the ring: the built-in head's). The
labelled pupil is that circle about the pupil centre: its 3D radius is that fraction of the posed iris
radius, its 2D radius the mean over the pupil-edge vertices' directions scaled out to it.

Eye order in every array: 0 = the subject's right eye (iBUG 36-41, on the image's left in a frontal
view), 1 = the subject's left eye (iBUG 42-47).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .. import portable as P

from ..rig.ict_parts import eye_axis, uv_islands
from ..rig.model import PART_ID, FaceRig
from . import labels as L
from .visibility import eye_centre_occluded_by, visible

BOUNDARY_M = 2.5e-4
"""Ring vertices within this of the ring's largest (smallest) radius form its outer (inner) boundary."""


@dataclass(frozen=True)
class EyeRings:
    """Vertex indices of both eyes' boundaries (lists of 2 arrays: right eye, left eye)."""

    limbus: tuple[np.ndarray, np.ndarray]
    """Outer boundary of each iris ring."""
    pupil: tuple[np.ndarray, np.ndarray]
    """Inner boundary of each iris ring (the pupil's edge)."""
    sclera: tuple[np.ndarray, np.ndarray]
    """The eyeball's sclera vertices (for the outward direction of the gaze)."""
    outer: tuple[float, float]
    """The ring's largest radius over the limbus vertices' mean radius (rest mesh): what the iris
    texture's radii are fractions of, in units of the labelled iris radius."""
    pupil_geometry: tuple[float, float]
    """The rig's own dark pupil disc in fractions of the ring's largest radius (rest mesh): the hole
    (ICT: 0.18), or a pupil cap in front of the ring reaching further (built-in head: 0.34)."""


def _axial_radial(points: np.ndarray, centre: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rel = points - centre
    axial = P.matmul(rel, axis)
    return axial, P.norm(rel - axial[:, None] * axis, axis=1)


def _eye_ring(rig: FaceRig, side: float) -> tuple:
    """(limbus, pupil edge, sclera vertex indices, outer over mean limbus radius, geometric pupil fraction)."""
    v = rig.canonical.astype(np.float64)
    tris = np.flatnonzero(rig.triangle_parts == PART_ID["iris"])
    tris = tris[np.sign(P.mean_axis(v[rig.triangles[tris]], axis=1)[:, 0]) == side]
    island = uv_islands(rig.triangles[tris], rig.triangle_uvs[tris])
    ring = np.unique(rig.triangles[tris[island == np.bincount(island).argmax()]])
    centre, axis, r_in, r_out = eye_axis(v[ring])
    axial, radial = _axial_radial(v[ring], centre, axis)
    limbus, edge = ring[radial > r_out - BOUNDARY_M], ring[radial < r_in + BOUNDARY_M]
    pupil = rig.part_vertices("pupil")
    p_axial, p_radial = _axial_radial(v[pupil], centre, axis)
    # pupil geometry behind the hole (ICT's islands inside the eyeball) shows only through the hole
    front = (np.sign(v[pupil, 0]) == side) & (p_axial >= axial[radial < r_in + BOUNDARY_M].min()) & (p_radial < r_out)
    geometric = max(r_in, float(p_radial[front].max(initial=0.0))) / r_out
    sclera = rig.part_vertices("sclera")
    return limbus, edge, sclera[np.sign(v[sclera, 0]) == side], r_out / _circle(v[limbus])[1], geometric


@functools.lru_cache(maxsize=4)
def eye_rings(rig: FaceRig) -> EyeRings:
    """Both eyes' boundary vertices of ``rig`` (memoised per rig object); the right eye has x < 0."""
    right, left = _eye_ring(rig, -1.0), _eye_ring(rig, 1.0)
    return EyeRings(*((r, lf) for r, lf in zip(right, left)))


def pupil_fractions(rings: EyeRings, pupil_fraction: float) -> np.ndarray:
    """(2,) the rendered pupil's radius in labelled iris radii, per eye, for the scene material's
    ``pupil_fraction`` (of the ring's largest radius, as the iris texture paints it)."""
    return np.array([max(pupil_fraction, g) * o for g, o in zip(rings.pupil_geometry, rings.outer)])


def _circle(points: np.ndarray) -> tuple[np.ndarray, float]:
    centre = P.mean_axis(points, axis=0)
    return centre, float(P.mean_axis(P.norm(points - centre, axis=1)))


def _plane_normal(offsets: np.ndarray, iterations: int = 64) -> np.ndarray:
    """(3,) unit normal of the best-fit plane of (N, 3) centred points: the covariance's least
    eigenvector, by power iteration on trace·I − C in portable arithmetic (LAPACK's eigenvectors
    differ in the last bits, and in sign, between machines)."""
    cov = P.matmul(offsets.T, offsets)
    shifted = np.trace(cov) * np.eye(3) - cov
    v = np.array([0.577, 0.578, 0.579])
    for _ in range(iterations):
        v = P.matmul(shifted, v)
        v = v / P.norm(v)
    return v


def eye_centres(rings: EyeRings, world: np.ndarray) -> np.ndarray:
    """(4, 3) world iris centres (right, left eye) then pupil centres (right, left) of (V, 3) posed
    vertices: the same points ``eye_labels`` projects."""
    world = np.asarray(world, np.float64)
    return np.stack([_circle(world[idx])[0] for idx in rings.limbus + rings.pupil])


def eye_centre_labels(centres: np.ndarray, hit: dict[str, np.ndarray], triangle_parts: np.ndarray,
                      triangle_cornea: np.ndarray, K: np.ndarray, R: np.ndarray, t: np.ndarray, cam
                      ) -> dict[str, np.ndarray]:
    """``iris_center_visible`` / ``pupil_center_visible`` (2,) bool and their ``*_occluded_by`` (2,) int8
    codes, from the ``eye_centres`` (4, 3) and the hit records of the rays from the camera centre to
    them (``visibility.eye_centre_occluded_by``: the cornea, iris and pupil never hide a centre)."""
    uv, z = L.project(centres, K, R, t)
    frame = L.in_frame(uv, z, cam.width, cam.height)
    dist = P.norm(centres - (-R.T @ t), axis=1)
    code = eye_centre_occluded_by(hit, dist, frame, triangle_parts, triangle_cornea)
    return {"iris_center_visible": visible(code[:2]), "iris_center_occluded_by": code[:2],
            "pupil_center_visible": visible(code[2:]), "pupil_center_occluded_by": code[2:]}


def eye_labels(rings: EyeRings, world: np.ndarray, K: np.ndarray, R: np.ndarray, t: np.ndarray,
               pupil_fraction: float) -> dict[str, np.ndarray]:
    """Iris and pupil centres (2D pixels, 3D camera metres) and radii (pixels, metres) and the gaze
    (unit, camera frame) of both eyes, from (V, 3) posed world vertices, the camera (K, R, t) and the
    scene material's ``pupil_fraction`` (the painted pupil; see the module docstring).
    Shapes: centres (2, 2) / (2, 3), radii (2,), gaze (2, 3)."""
    world = np.asarray(world, np.float64)
    out: dict[str, list] = {}
    fractions = pupil_fractions(rings, pupil_fraction)
    for e in range(2):
        _, normal, iris_r = limbus_frame(rings, world, e)
        for name, idx in (("iris", rings.limbus[e]), ("pupil", rings.pupil[e])):
            centre, radius = _circle(world[idx])
            edge = world[idx]
            if name == "pupil":
                radius = float(fractions[e] * iris_r)
                rel = edge - centre  # the edge's directions, scaled out to the rendered disc
                edge = centre + rel * (radius / P.norm(rel, axis=1))[:, None]
            uv, _ = L.project(np.vstack([centre, edge]), K, R, t)
            out.setdefault(f"{name}_center_2d", []).append(uv[0])
            out.setdefault(f"{name}_radius_2d", []).append(P.mean_axis(P.norm(uv[1:] - uv[0], axis=1)))
            out.setdefault(f"{name}_center_3d_camera", []).append(L.to_camera(centre[None], R, t)[0])
            out.setdefault(f"{name}_radius_3d", []).append(radius)
        out.setdefault("gaze_camera", []).append(P.matmul(R, normal))
    return {k: np.asarray(v, np.float32) for k, v in out.items()}


def limbus_frame(rings: EyeRings, world: np.ndarray, eye: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(centre (3,), unit normal out of the eyeball (3,), mean radius) of eye ``eye``'s limbus in
    (V, 3) posed ``world`` vertices."""
    limbus = world[rings.limbus[eye]]
    centre = P.mean_axis(limbus, axis=0)
    normal = _plane_normal(limbus - centre)
    normal *= np.sign(P.matmul(normal, centre - P.mean_axis(world[rings.sclera[eye]], axis=0))) or 1.0
    return centre, normal, float(P.mean_axis(P.norm(limbus - centre, axis=1)))


CORNEA_DEPTH = 0.83
"""Depth of the corneal sphere's centre behind the limbus plane, in limbus radii: a sphere through the
limbus 1.3 radii across (human cornea: 7.8 mm radius over a 6 mm limbus radius)."""


def cornea_normals(rings: EyeRings, world: np.ndarray, eye_vertices: tuple[np.ndarray, np.ndarray]
                   ) -> list[np.ndarray]:
    """Per eye, (n, 3) unit normals of the corneal sphere above the (n,) ``eye_vertices`` (each eye's
    iris and pupil vertices) in (V, 3) posed ``world``: the iris is shaded as if through the cornea,
    so its specular highlight is the cornea's catchlight."""
    out = []
    for e, idx in enumerate(eye_vertices):
        centre, normal, radius = limbus_frame(rings, world, e)
        d = world[idx] - (centre - CORNEA_DEPTH * radius * normal)
        out.append(d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12))
    return out
