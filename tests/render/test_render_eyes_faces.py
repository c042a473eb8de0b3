"""Iris, pupil, gaze, openness and face-box labels on real renders of both rigs."""

from __future__ import annotations

import numpy as np
import pytest

from augment.run.scene_build import scene_renderer
from augment.scene.model import Camera, Light, Scene

SIZE = 128


@pytest.fixture(scope="module", params=["builtin", "ict"])
def rig(request):
    return request.getfixturevalue(f"render_{request.param}")


def _view(rig, yaw: float = 0.0, **expressions: float) -> dict[str, np.ndarray]:
    cam = Camera.orbit(0.6, yaw, 0.0, width=SIZE, height=SIZE, fov_deg=30.0)
    renderer = scene_renderer(rig, Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=1, seed=0))
    e = np.zeros(rig.n_expressions, np.float32)
    for name, w in expressions.items():
        e[rig.expression_index(name)] = w
    return renderer.render_frame(rig.evaluate(None, e), rgb=False)["cam0"]


@pytest.fixture(scope="module")
def frontal(rig):
    return _view(rig)


def test_iris_and_pupil_centres_fall_on_the_iris_and_radii_are_consistent(rig, frontal):
    v = frontal
    for key in ("iris_center_2d", "pupil_center_2d"):
        px = np.floor(v[key]).astype(int)
        assert (v["seg"][px[:, 1], px[:, 0]] == 4).all(), key        # class iris_pupil
    assert ((0.0055 < v["iris_radius_3d"]) & (v["iris_radius_3d"] < 0.008)).all(), v["iris_radius_3d"]
    assert (v["pupil_radius_3d"] < 0.5 * v["iris_radius_3d"]).all()
    fx, z = v["K"][0, 0], v["iris_center_3d_camera"][:, 2]
    assert np.allclose(v["iris_radius_2d"], v["iris_radius_3d"] * fx / z, rtol=0.03)   # frontal: a circle
    assert np.allclose(v["iris_center_3d_camera"][:, :2] * fx / z[:, None] + v["K"][:2, 2], v["iris_center_2d"], atol=1e-3)
    # the iris seen in the segmentation is no bigger than the labelled disc (the lids cover part of it)
    half = SIZE // 2
    for eye, cols in ((0, slice(0, half)), (1, slice(half, SIZE))):
        area = (v["seg"][:, cols] == 4).sum()
        assert 0.4 * np.pi * v["iris_radius_2d"][eye] ** 2 < area < 1.3 * np.pi * v["iris_radius_2d"][eye] ** 2, area


def test_gaze_points_out_of_the_eye_and_follows_the_camera_and_eye_shapes(rig, frontal):
    g = frontal["gaze_camera"]
    assert np.allclose(np.linalg.norm(g, axis=1), 1.0, atol=1e-5)
    assert (g[:, 2] < -0.98).all(), g                                  # towards a frontal camera
    side = _view(rig, yaw=30.0)
    # the eyes did not move, the camera did: the same world direction, seen 30 degrees from the side
    assert np.allclose(side["gaze_camera"], (side["R"] @ frontal["R"].T @ g.T).T, atol=1e-5)
    turned = np.degrees(np.arccos(-side["gaze_camera"][:, 2])) - np.degrees(np.arccos(-g[:, 2])) * -np.sign(g[:, 0])
    assert np.allclose(turned, 30.0, atol=0.5), turned
    if rig.name == "builtin":  # ICT's eyes have no blend shapes (they turn by transforms in ICT's tools)
        look = _view(rig, eyeLookOut_L=1.0)["gaze_camera"]
        assert look[1, 0] > 0.3 and np.allclose(look[0], g[0], atol=1e-4), look


def test_eye_and_mouth_openness_follow_blinks_and_the_jaw(rig, frontal):
    assert 0.08 < frontal["iod"] < 0.11
    assert np.allclose(frontal["eye_openness_iod"], frontal["eye_openness"] / frontal["iod"])
    assert (frontal["eye_openness"] > 0.006).all() and frontal["mouth_openness"] < 0.002
    blink = _view(rig, eyeBlink_L=1.0)
    assert blink["eye_openness"][1] < 0.2 * frontal["eye_openness"][1]
    assert abs(blink["eye_openness"][0] - frontal["eye_openness"][0]) < 0.0005
    jaw = _view(rig, jawOpen=1.0)
    assert jaw["mouth_openness"] > 0.02 and jaw["mouth_openness_iod"] > 0.2


def test_face_boxes_hold_the_landmarks_and_the_wider_box_reaches_up_the_forehead(rig, frontal):
    v = frontal
    uv = v["landmarks_2d"][v["landmarks_in_frame"]]
    x0, y0, x1, y1 = v["face_box_landmarks"]
    assert np.allclose([x0, y0, x1, y1], [*uv.min(axis=0), *uv.max(axis=0)])
    wx0, wy0, wx1, wy1 = v["face_box_wider"]
    assert (wx0, wx1, wy1) == (x0, x1, y1)
    brow_top, chin = v["landmarks_2d"][17:27, 1].min(), v["landmarks_2d"][:17, 1].max()
    assert abs((brow_top - wy0) - (chin - brow_top) / 3) < 1e-3
    # its top edge still lies on the head (the forehead), not above it
    assert v["seg"][int(wy0) + 1, int((wx0 + wx1) / 2)] == 1


def test_iris_and_pupil_centres_are_seen_through_the_cornea_and_hidden_by_a_closed_lid(rig, frontal):
    for name in ("iris", "pupil"):
        # open eyes, frontal: the ray crosses the cornea (and maybe lashes), nothing hides the centre
        assert frontal[f"{name}_center_visible"].all(), frontal[f"{name}_center_occluded_by"]
        assert set(frontal[f"{name}_center_occluded_by"].tolist()) <= {0, 2}
    blink = _view(rig, eyeBlink_L=1.0)  # the subject's left eye (index 1) closed
    for name in ("iris", "pupil"):
        assert blink[f"{name}_center_occluded_by"].tolist() == [frontal[f"{name}_center_occluded_by"][0], 1]
        assert blink[f"{name}_center_visible"].tolist() == [True, False]
    behind = _view(rig, yaw=150.0)  # from behind the head: the head itself hides both
    assert behind["iris_center_occluded_by"].tolist() == [1, 1] and behind["pupil_center_occluded_by"].tolist() == [1, 1]
