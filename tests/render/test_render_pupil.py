"""The pupil and normal labels against what a real render of both rigs shows: the labelled pupil radius
is the dark disc in the RGB (the painted ``pupil_fraction``, or the rig's own pupil where that is
larger), and the ``normal`` pass on the iris is the surface's, not the corneal sphere it is shaded with."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.run.scene_build import scene_renderer
from augment.render.arrays import surface_normals
from augment.render.materials import LUMA
from augment.scene.model import Camera, Light, Material, Scene
from augment.scene.templates import load_scene

SIZE = 160
RADIUS_TOL_PX, RADIUS_TOL_REL = 1.0, 0.12
"""The dark disc's measured radius is within max(1 px, 12 %) of the label (measured 0.2-0.4 px off at
10-16 px radii, both rigs; the antialiased edge and the texture's smoothstep blur it about a pixel)."""
NORMAL_TOL_DEG = 8.0
"""Median angle between the iris pixels' normal label and the normal of the position pass's surface
(finite differences): measured 2.3 (built-in) and 1.7 (ICT); the corneal sphere's normals that the
renderer shades the iris with are 13 and 17 off."""


@pytest.fixture(scope="module", params=["builtin", "ict"])
def rig(request):
    return request.getfixturevalue(f"render_{request.param}")


def _right_eye_camera(rig) -> Camera:
    """A close-up of the subject's right eye (label index 0), its iris about 30 px in radius."""
    lm = rig.canonical[rig.landmarks].astype(np.float64)
    eye = lm[36:42].mean(axis=0) - lm.mean(axis=0)
    return Camera.orbit(0.2, 0.0, 3.0, tuple(float(x) for x in eye), width=SIZE, height=SIZE, fov_deg=10.0)


def _render(rig, scene: Scene, rgb: bool = True):
    r = scene_renderer(rig, scene, rng=np.random.default_rng(7))
    return r.render_frame(rig.evaluate(None, np.zeros(rig.n_expressions, np.float32)), rgb=rgb)["cam0"]


def _studio(rig, pupil_fraction: float):
    mat = Material(iris_color=(0.20, 0.29, 0.40), iris_collarette=(0.17, 0.21, 0.25), pupil_fraction=pupil_fraction)
    return _render(rig, dataclasses.replace(load_scene("studio"), cameras=(_right_eye_camera(rig),), spp=16,
                                            denoise=False, material=mat, seed=0))


def _dark_disc_radius(view) -> float:
    """Radius (px) of the dark disc about the right eye's labelled pupil centre: where the share of dark
    iris-class pixels in 1 px annuli falls below one half (a catchlight on the pupil does not shrink it).
    Dark: under 0.35 of the outer iris's median luminance."""
    lum, seg = view["rgb"][..., :3] @ LUMA, view["seg"]
    ys, xs = np.mgrid[0:SIZE, 0:SIZE] + 0.5
    c, r_iris = view["pupil_center_2d"][0], float(view["iris_radius_2d"][0])
    d = np.hypot(xs - c[0], ys - c[1])
    iris = (seg == 4) & (d < r_iris)
    dark = lum < 0.35 * np.median(lum[iris & (d > 0.7 * r_iris) & (d < 0.9 * r_iris)])
    prev_r, prev_share = 0.0, 1.0
    for r in np.arange(0.5, r_iris, 0.25):
        ring = iris & (np.abs(d - r) < 0.5)
        share = float(dark[ring].mean()) if ring.any() else 1.0
        if share < 0.5:
            return prev_r + (r - prev_r) * (prev_share - 0.5) / (prev_share - share)
        prev_r, prev_share = r, share
    raise AssertionError("no edge of a dark disc inside the iris")


def test_pupil_radius_label_is_the_rendered_dark_disc(rig):
    small, large = _studio(rig, 0.3), _studio(rig, 0.45)
    measured = []
    for view in (small, large):
        got, want = _dark_disc_radius(view), float(view["pupil_radius_2d"][0])
        assert abs(got - want) <= max(RADIUS_TOL_PX, RADIUS_TOL_REL * want), (got, want)
        measured.append(got)
    # the label follows the drawn fraction, 3D as 2D (the built-in head's own pupil cap covers 0.34 of
    # the iris, so at 0.3 its disc is the cap's and the label grows by less than the fraction)
    assert large["pupil_radius_2d"][0] > small["pupil_radius_2d"][0] + 2.0
    assert measured[1] > measured[0] + 2.0, measured
    ratio_3d = large["pupil_radius_3d"] / small["pupil_radius_3d"]
    ratio_2d = large["pupil_radius_2d"] / small["pupil_radius_2d"]
    np.testing.assert_allclose(ratio_3d, ratio_2d, rtol=0.01)
    assert (large["pupil_radius_3d"] < large["iris_radius_3d"]).all()
    np.testing.assert_array_equal(small["iris_radius_2d"], large["iris_radius_2d"])


def _position_normals(view) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) camera-frame label normals and the position pass's surface normals (central differences)
    at the iris pixels whose four neighbours are iris too, both facing the camera."""
    seg, pos, nrm, Rm = view["seg"], view["position"].astype(np.float64), view["normal"], view["R"]
    inner = (seg == 4)
    inner[1:-1, 1:-1] &= inner[:-2, 1:-1] & inner[2:, 1:-1] & inner[1:-1, :-2] & inner[1:-1, 2:]
    inner[[0, -1], :] = inner[:, [0, -1]] = False
    ys, xs = np.nonzero(inner)
    dx, dy = pos[ys, xs + 1] - pos[ys, xs - 1], pos[ys + 1, xs] - pos[ys - 1, xs]
    geo = np.cross(dx, dy) @ Rm.T
    geo /= np.linalg.norm(geo, axis=1, keepdims=True)
    lab = nrm[ys, xs].astype(np.float64)
    to_cam = -(pos[ys, xs] @ Rm.T + view["t"])  # camera frame: the camera is the origin
    geo *= np.sign(np.sum(geo * to_cam, axis=1))[:, None]
    return lab, geo


def test_normal_label_on_the_iris_is_its_surface_normal(rig):
    view = _render(rig, Scene(cameras=(_right_eye_camera(rig),), lights=(Light(kind="constant"),), spp=1), rgb=False)
    lab, geo = _position_normals(view)
    assert len(lab) > 500, len(lab)
    angle = np.degrees(np.arccos(np.clip(np.sum(lab * geo, axis=1), -1, 1)))
    assert np.median(angle) < NORMAL_TOL_DEG, np.median(angle)


def test_surface_normals_interpolate_the_vertex_normals_at_the_hit():
    world = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]])
    tris = np.array([[0, 1, 2], [1, 2, 3]])
    vn = np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    hit = {"valid": np.array([True, True, False]), "triangle": np.array([0, 1, -1]),
           "p": np.array([[0.25, 0.5, 0.0], [2.0, 2.0, 2.0], [0, 0, 0]], np.float32),
           "n": np.full((3, 3), 7.0, np.float32)}
    surface_normals(hit, np.array([True, False]), world, tris, vn)
    want = np.array([0.25, 0.5, 0.25]) / np.linalg.norm([0.25, 0.5, 0.25])
    np.testing.assert_allclose(hit["n"][0], want, atol=1e-6)
    assert (hit["n"][1:] == 7.0).all()  # other triangles and misses keep the renderer's normal
