"""The 2D annotation convention on real renders of both rigs: contour points on the face's outline."""

from __future__ import annotations

import numpy as np
import pytest

from augment.run.scene_build import scene_renderer
from augment.render.landmarks_contour import CONTOUR, contour_lines, march
from augment.scene.model import Camera, Light, Scene

SIZE = 128


def outline_points(seg: np.ndarray) -> np.ndarray:
    """(M, 2) pixel coordinates of the edge midpoints between a face pixel and a background pixel."""
    face = seg > 0
    ys, xs = np.nonzero(face[:, :-1] != face[:, 1:])
    ys2, xs2 = np.nonzero(face[:-1, :] != face[1:, :])
    return np.concatenate([np.stack([xs + 1.0, ys + 0.5], 1), np.stack([xs2 + 0.5, ys2 + 1.0], 1)])


def outline_distance(seg: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(N,) pixels from each (N, 2) point to the nearest face/background boundary of ``seg``."""
    edge = outline_points(seg)
    return np.linalg.norm(uv[:, None] - edge[None], axis=2).min(axis=1)


def render_view(rig, yaw_deg: float) -> dict[str, np.ndarray]:
    cam = Camera.orbit(0.6, yaw_deg, 0.0, width=SIZE, height=SIZE, fov_deg=30.0)
    renderer = scene_renderer(rig, Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=1, seed=0))
    return renderer.render_frame(rig.canonical, rgb=False)["cam0"]


@pytest.fixture(scope="module", params=["builtin", "ict"])
def rig(request):
    return request.getfixturevalue(f"render_{request.param}")


@pytest.mark.parametrize("yaw", [45.0, -45.0])
def test_contour_points_lie_on_the_face_outline_at_45_degrees_yaw(rig, yaw):
    view = render_view(rig, yaw)
    far = list(range(0, 8)) if yaw > 0 else list(range(9, 17))  # the side turned away from the camera
    dist = outline_distance(view["seg"], view["landmarks_2d"][far])
    assert dist.max() < 1.0, dict(zip(far, dist.round(2)))
    assert view["landmarks_visible"][far].all()
    # the fixed vertices lie well inside the outline on that side (what the convention corrects)
    fixed = outline_distance(view["seg"], view["landmarks_2d_fixed"][far])
    assert fixed.max() > 3.0, fixed
    # order along the jaw is kept: from the ear down to the chin
    y = view["landmarks_2d"][far if yaw > 0 else far[::-1], 1]
    assert (np.diff(y) > 0).all(), y
    # the side facing the camera keeps its vertices (Zhu et al. march only the self-occluded side)
    near = [j for j in CONTOUR if j not in far]
    assert np.array_equal(view["landmarks_2d"][near], view["landmarks_2d_fixed"][near])


def test_march_puts_points_on_silhouette_edges_only_where_the_surface_turns_away(rig):
    lines = contour_lines(rig)
    world = rig.canonical.astype(np.float64) - rig.canonical[rig.landmarks].mean(axis=0)
    for yaw, turned in ((45.0, range(0, 8)), (-45.0, range(9, 17))):
        centre = 0.6 * np.array([np.sin(np.radians(yaw)), 0.0, np.cos(np.radians(yaw))])
        _, how = march(lines, world, rig.triangles, rig.landmarks, centre)
        on = {j for j, h in zip(CONTOUR, how) if h == 1}
        assert on == set(turned), sorted(on)


def test_contour_lines_run_across_the_cheek_through_each_landmark(rig):
    lines = contour_lines(rig)
    v = rig.canonical.astype(np.float64)
    for j, lm in enumerate(CONTOUR):
        lo, hi = lines.offsets[j], lines.offsets[j + 1]
        pts = (1 - lines.w[lo:hi, None]) * v[lines.a[lo:hi]] + lines.w[lo:hi, None] * v[lines.b[lo:hi]]
        assert np.ptp(pts[:, 1]) < 1e-6                                  # a horizontal slice
        assert np.linalg.norm(pts - v[rig.landmarks[lm]], axis=1).min() < 0.004  # through the landmark
        side = np.sign(v[rig.landmarks[lm], 0])
        assert side * (pts[-1, 0] - pts[0, 0]) > 0.02                    # from inside outwards
        assert (lines.triangle[lo:hi - 1] >= 0).all() and lines.triangle[hi - 1] == -1
