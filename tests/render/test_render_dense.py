"""Dense landmarks on real renders of both rigs: the same surface points on every identity and
expression (a barycentric round trip), on the face's segmentation where they are visible."""

from __future__ import annotations

import numpy as np
import pytest

from augment.render import labels as L
from augment.run.scene_build import scene_renderer
from augment.errors import InputError
from augment.render.landmarks_dense import DENSE_PARTS, MAX_DENSE, dense_landmarks
from augment.rig.model import PART_ID
from augment.scene.model import Camera, Light, Scene

N = 320
ON_CLASS_TOL_PX = 1.0
"""A visible point lies within this of a pixel of its own triangle's class (it sits on the triangle;
the segmentation is sampled at pixel centres, so a point near an outline may fall in a pixel whose
centre sees the part beside it)."""


@pytest.fixture(scope="module", params=["builtin", "ict"])
def rig(request):
    return request.getfixturevalue(f"render_{request.param}")


def _posed(rig, seed: int) -> np.ndarray:
    """(V, 3) the rig with a random identity and an expression with the jaw open."""
    rng = np.random.default_rng(seed)
    ident = rng.normal(0.0, 1.0, rig.n_identity).astype(np.float32)
    expr = rng.uniform(0.0, 0.4, rig.n_expressions).astype(np.float32)
    expr[rig.expression_index("jawOpen")] = 0.5
    return rig.evaluate(ident, expr)


def _view(rig, vertices: np.ndarray, yaw: float, size: int, pose: np.ndarray | None = None):
    cam = Camera.orbit(0.6, yaw, 5.0, width=size, height=size, fov_deg=30.0)
    renderer = scene_renderer(rig, Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=1, seed=0),
                              rest_vertices=vertices, dense_landmarks=N)
    return renderer, renderer.render_frame(vertices, pose, rgb=False)["cam0"]


def test_dense_points_are_fixed_surface_points_of_the_rest_skin(rig):
    d = dense_landmarks(rig, N)
    assert d.triangle.shape == (N,) and d.barycentric.shape == (N, 3)
    assert np.isin(rig.triangle_parts[d.triangle], [PART_ID[p] for p in DENSE_PARTS]).all()
    assert (d.barycentric > 0).all() and np.allclose(d.barycentric.sum(axis=1), 1.0, rtol=0, atol=1e-15)
    # farthest-point order: the smaller set is the larger one's beginning
    small = dense_landmarks(rig, 100)
    assert np.array_equal(small.triangle, d.triangle[:100]) and np.array_equal(small.barycentric, d.barycentric[:100])
    # spread evenly: no two points closer than half the median nearest-neighbour spacing
    p = d.points(rig.canonical, rig.triangles)
    gap = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(N)
    nearest = gap.min(axis=1)
    assert nearest.min() > 0.5 * np.median(nearest), (nearest.min(), np.median(nearest))
    assert len(np.unique(d.triangle)) == N
    with pytest.raises(InputError, match="output.dense_landmarks"):
        dense_landmarks(rig, MAX_DENSE + 1)


@pytest.mark.parametrize("seed", [1, 2])
def test_dense_labels_are_the_barycentric_combination_of_each_identitys_vertices(rig, seed):
    vertices = _posed(rig, seed)
    pose = L.rigid_transform(L.euler_to_matrix(15.0, -5.0, 3.0), np.array([0.01, -0.005, 0.02]))
    renderer, view = _view(rig, vertices, 20.0, 32, pose)
    d = dense_landmarks(rig, N)
    world = renderer.world_vertices(vertices, pose)
    corners = world[rig.triangles[d.triangle]]  # (N, 3 corners, 3)
    b = d.barycentric
    expected = b[:, 0:1] * corners[:, 0] + b[:, 1:2] * corners[:, 1] + b[:, 2:3] * corners[:, 2]
    assert np.array_equal(view["dense_landmarks_3d_world"], expected.astype(np.float32))
    K, ext = view["K"], view["extrinsics"]
    cam = expected @ ext[:3, :3].T + ext[:3, 3]
    np.testing.assert_allclose(view["dense_landmarks_3d_camera"], cam, rtol=0, atol=1e-6)
    uv = cam @ K.T
    np.testing.assert_allclose(view["dense_landmarks_2d"], uv[:, :2] / uv[:, 2:], rtol=0, atol=1e-3)
    # another identity and expression moves the points, but they stay the same triangles' points
    other = _posed(rig, seed + 10)
    moved = renderer.world_vertices(other, pose)[rig.triangles[d.triangle]]
    assert np.abs(np.einsum("nk,nkc->nc", b, moved) - expected).max() > 1e-3


def _distance_to_class(seg: np.ndarray, uv: np.ndarray, classes: np.ndarray) -> np.ndarray:
    """(N,) pixels from each (N, 2) point to the nearest pixel square of its class."""
    out = np.empty(len(uv))
    for i, ((x, y), k) in enumerate(zip(uv, classes)):
        ys, xs = np.nonzero(seg == k)
        dx = np.maximum(np.maximum(xs - x, x - (xs + 1)), 0)
        dy = np.maximum(np.maximum(ys - y, y - (ys + 1)), 0)
        out[i] = np.sqrt(dx * dx + dy * dy).min(initial=np.inf)
    return out


@pytest.mark.parametrize("yaw", [0.0, 50.0])
def test_visible_dense_points_land_on_their_part_of_the_segmentation(rig, yaw):
    vertices = _posed(rig, 3)
    _, view = _view(rig, vertices, yaw, 128)
    d = dense_landmarks(rig, N)
    vis, code = view["dense_landmarks_visible"], view["dense_landmarks_occluded_by"]
    assert 0.3 * N < vis.sum() < 0.7 * N, vis.sum()          # about the half of the head facing the camera
    cls = L.part_to_class()[rig.triangle_parts[d.triangle]]
    dist = _distance_to_class(view["seg"], view["dense_landmarks_2d"][vis], cls[vis])
    assert dist.max() < ON_CLASS_TOL_PX, dist.max()
    # the back of the head (seen from the camera; above the neck, whose base flares out) is hidden by the head
    rest = d.points(rig.canonical, rig.triangles)
    towards_camera = np.array([np.sin(np.radians(yaw)), 0.0, np.cos(np.radians(yaw))])
    back = ((rest - rest.mean(axis=0)) @ towards_camera < -0.03) & (rest[:, 1] > -0.06)
    assert back.any() and (code[back & view["dense_landmarks_in_frame"]] == 1).all()
