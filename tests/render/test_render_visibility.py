"""Visibility that says why, on real renders: lashes never hide, the head and scene geometry do."""

from __future__ import annotations

import numpy as np
import pytest

from augment.run.scene_build import scene_renderer
from augment.render.labels import euler_to_matrix, rigid_transform
from augment.render.visibility import LASHES, OCCLUDED_BY_NAMES, OUT_OF_FRAME, SELF, SEE_THROUGH, VISIBLE
from augment.scene.model import Camera, Light, Scene

EYE_CORNERS = [36, 39, 42, 45]


def _view(rig, camera: Camera, pose=None, weights=None) -> dict[str, np.ndarray]:
    renderer = scene_renderer(rig, Scene(cameras=(camera,), lights=(Light(kind="constant"),), spp=1, seed=0))
    verts = rig.canonical if weights is None else rig.evaluate(None, weights)
    return renderer.render_frame(verts, pose, rgb=False)["cam0"]


def test_frontal_eye_corners_are_visible_on_ict_through_its_lashes(render_ict, talking_frames):
    for weights in (None, talking_frames[1]):
        view = _view(render_ict, Camera.orbit(0.6, 0.0, 0.0, width=96, height=96, fov_deg=30.0), weights=weights)
        for key in ("", "_fixed"):
            code = view[f"landmarks_occluded_by{key}"]
            assert view[f"landmarks_visible{key}"][EYE_CORNERS].all(), code[EYE_CORNERS]
            assert np.isin(code[36:48], (VISIBLE, LASHES)).all(), code[36:48]
        # ICT's lash cards do lie in front of some eye points: they are recorded, and those points stay visible
        lashed = view["landmarks_occluded_by"] == LASHES
        assert lashed[36:48].any() and view["landmarks_visible"][lashed].all()


@pytest.mark.parametrize("rig_name", ["builtin", "ict"])
def test_occluded_by_names_self_and_out_of_frame_and_agrees_with_visible(rig_name, request):
    rig = request.getfixturevalue(f"render_{rig_name}")
    cam = Camera.orbit(0.6, 0.0, 0.0, width=64, height=64, fov_deg=30.0)
    back = _view(rig, cam, rigid_transform(euler_to_matrix(180.0, 0.0, 0.0), None))
    assert (back["landmarks_occluded_by_fixed"] == SELF).all()          # the back of the head hides every point
    assert (back["landmarks_occluded_by"] == SELF).all()
    close = _view(rig, Camera.orbit(0.2, 0.0, 0.0, width=64, height=64, fov_deg=30.0))
    code = close["landmarks_occluded_by_fixed"]
    assert (code == OUT_OF_FRAME).sum() > 10 and (code == VISIBLE).sum() > 5  # jaw outside a close-up
    assert np.array_equal(code == OUT_OF_FRAME, ~close["landmarks_in_frame_fixed"])
    for view in (back, close):
        for key in ("", "_fixed"):
            assert np.array_equal(np.isin(view[f"landmarks_occluded_by{key}"], SEE_THROUGH), view[f"landmarks_visible{key}"])
    assert set(OCCLUDED_BY_NAMES) == set(range(7))
