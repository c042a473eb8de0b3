"""Label pass semantics on the real ICT rig driven by real Live Link weights (small images, few spp)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.render import mitsuba as R
from augment.run.scene_build import scene_renderer
from augment.render.labels import CLASS_NAMES, euler_to_matrix, project, rigid_transform
from augment.scene.model import Camera, Light, Scene

CAM = Camera.orbit(0.5, 20.0, 8.0, width=96, height=80, fov_deg=28.0, principal_offset=(2.5, -1.5))
SCENE = Scene(cameras=(CAM, dataclasses.replace(Camera.orbit(0.6, -35.0, -5.0, width=64, height=64), name="side")),
              lights=(Light(kind="area", position=(0.4, 0.3, 0.6), size=0.4), Light(kind="constant", ev=-2.0)),
              spp=4, seed=3)


@pytest.fixture(scope="module")
def renderer(render_ict):
    return scene_renderer(render_ict, SCENE)


@pytest.fixture(scope="module")
def frames(renderer, render_ict, talking_frames):
    """Three real frames rendered in order, with the kernel history of frames 2 and 3."""
    R.enable_kernel_history(True)
    R.take_kernel_history()
    out, counts = [], []
    for i, w in enumerate(talking_frames):
        out.append(renderer.render_frame(render_ict.evaluate(None, w), frame_index=i))
        counts.append(R.kernel_counts(R.take_kernel_history()))
    R.enable_kernel_history(False)
    return out, counts


def test_no_kernel_recompiles_after_the_first_frame(frames):
    _, counts = frames
    assert counts[0]["launched"] > 0
    assert counts[1]["compiled"] == 0 and counts[2]["compiled"] == 0, counts
    assert counts[1]["launched"] == counts[2]["launched"]


def test_depth_at_visible_landmarks_equals_their_camera_z(frames):
    view = frames[0][1]["cam0"]
    vis = view["landmarks_visible_fixed"]
    assert vis.sum() >= 40
    px = np.floor(view["landmarks_2d_fixed"][vis]).astype(int)
    depth = view["depth"][px[:, 1], px[:, 0]]
    z = view["landmarks_3d_camera"][vis, 2]
    err = np.abs(depth - z)
    # the pixel centre is up to half a pixel (~1.5 mm here) from the landmark on a sloped surface
    assert np.median(err) < 0.0015, err
    # on the silhouette (jaw line) the landmark's own pixel may see the neck behind it; one of its
    # 3x3 neighbours always sees the landmark's surface
    pad = np.pad(view["depth"], 1)
    near = np.stack([pad[px[:, 1] + 1 + dy, px[:, 0] + 1 + dx] for dy in (-1, 0, 1) for dx in (-1, 0, 1)])
    assert np.abs(near - z).min(axis=0).max() < 0.006  # ~2 pixels of a 40-degree slope


def test_visible_landmarks_fall_on_face_classes_and_eye_landmarks_on_eye_or_skin(frames):
    view = frames[0][1]["cam0"]
    vis = view["landmarks_visible_fixed"]
    px = np.floor(view["landmarks_2d_fixed"]).astype(int)
    cls = view["seg"][np.clip(px[:, 1], 0, CAM.height - 1), np.clip(px[:, 0], 0, CAM.width - 1)]
    assert (cls[vis] > 0).all()
    # the 2D convention's contour points sit on the face's outline: a face pixel lies within one pixel
    px2 = np.floor(view["landmarks_2d"]).astype(int)
    pad = np.pad(view["seg"], 1)
    near = np.stack([pad[np.clip(px2[:, 1], -1, CAM.height) + 1 + dy, np.clip(px2[:, 0], -1, CAM.width) + 1 + dx]
                     for dy in (-1, 0, 1) for dx in (-1, 0, 1)]).max(axis=0)
    assert (near[view["landmarks_visible"]] > 0).all()
    eye = np.zeros(68, bool)
    eye[36:48] = True
    allowed = {1, 3, 4, 9}  # skin, sclera, iris_pupil, eyelashes
    assert set(cls[vis & eye].tolist()) <= allowed, cls[eye]


def test_landmarks_behind_the_head_are_invisible(renderer, render_ict):
    frontal = (dataclasses.replace(CAM, position=(0.0, 0.0, 0.5), target=(0.0, 0.0, 0.0)), SCENE.cameras[1])
    pose = rigid_transform(euler_to_matrix(180.0, 0.0, 0.0), None)
    view = renderer.render_frame(render_ict.canonical, pose, rgb=False, cameras=frontal)["cam0"]
    assert view["landmarks_in_frame"].sum() == 68  # still inside the image ...
    assert view["landmarks_visible"].sum() == 0    # ... but hidden by the back of the head
    front = renderer.render_frame(render_ict.canonical, None, rgb=False, cameras=frontal)["cam0"]
    assert front["landmarks_visible"].sum() >= 60


def test_intrinsics_and_extrinsics_reproject_onto_2d_landmarks_and_match_mitsuba(renderer, render_ict, talking_frames):
    views = renderer.render_frame(render_ict.evaluate(None, talking_frames[0]), rgb=False)  # sensors = SCENE's
    for index, name in enumerate(("cam0", "side")):
        view = views[name]
        uv, z = project(view["landmarks_3d_world"].astype(np.float64), view["K"], view["R"], view["t"])
        assert np.abs(uv - view["landmarks_2d_fixed"]).max() < 1e-3
        cam3 = view["landmarks_3d_world"] @ view["extrinsics"][:3, :3].T + view["extrinsics"][:3, 3]
        assert np.abs(cam3 - view["landmarks_3d_camera"]).max() < 1e-6
        # Mitsuba's own camera (sample_direction) puts the landmarks at the same pixels
        _, mi_uv = R.mitsuba_camera_check(renderer, index, view["landmarks_3d_world"].astype(np.float64))
        assert np.abs(mi_uv - view["landmarks_2d_fixed"]).max() < 0.01
        # the 2D convention moves only the contour points and the inner lips (onto the mouth's edge) off
        # the fixed vertices; brows move only onto strand brows (there are none here)
        moved = np.abs(view["landmarks_2d"] - view["landmarks_2d_fixed"]).max(axis=1) > 0
        assert not moved[17:60].any()


def test_segmentation_covers_exactly_the_pixels_where_mitsubas_camera_rays_hit(renderer, render_ict, talking_frames):
    views = renderer.render_frame(render_ict.evaluate(None, talking_frames[2]), rgb=False)
    for index, name in enumerate(("cam0", "side")):
        view = views[name]
        hit, _ = R.mitsuba_camera_check(renderer, index, np.zeros((1, 3)))
        mismatch = int((hit != (view["seg"] > 0)).sum())
        assert mismatch <= max(1, hit.size // 1000), mismatch  # float32 grazing-edge ties only
        assert ((view["seg"] > 0) == (view["depth"] > 0)).all()
        assert set(np.unique(view["seg"]).tolist()) <= set(CLASS_NAMES)


def test_labels_are_exact_and_rgb_alpha_agrees_with_coverage(frames):
    view = frames[0][0]["cam0"]
    seg, alpha = view["seg"], view["alpha"]
    # interior pixels: label says hit and the path tracer's alpha is ~1; far background: alpha ~0
    assert alpha[seg > 0].mean() > 0.9 and alpha[seg == 0].mean() < 0.15
    n = np.linalg.norm(view["normal"][seg > 0], axis=-1)
    assert np.allclose(n, 1.0, atol=1e-3)
    # normals in camera space face the camera (negative z, OpenCV) on most visible pixels
    assert (view["normal"][seg > 0][:, 2] < 0).mean() > 0.9
    assert (view["rgb8"].dtype == np.uint8) and view["rgb"].dtype == np.float32


def test_rendering_is_deterministic_for_a_seed(render_ict):
    small = dataclasses.replace(SCENE, cameras=(dataclasses.replace(CAM, width=48, height=40),))
    a = scene_renderer(render_ict, small).render_frame(render_ict.canonical)["cam0"]["rgb"]
    b = scene_renderer(render_ict, small).render_frame(render_ict.canonical)["cam0"]["rgb"]
    c = scene_renderer(render_ict, dataclasses.replace(small, seed=4)).render_frame(render_ict.canonical)["cam0"]["rgb"]
    assert np.array_equal(a, b)
    assert np.abs(a - c).mean() > 1e-4


def test_motion_blur_changes_rgb_not_labels(render_ict, talking_frames):
    small = dataclasses.replace(SCENE, cameras=(dataclasses.replace(CAM, width=48, height=40),), spp=8)
    blurred = dataclasses.replace(small, shutter=1.0, blur_steps=4)
    prev = render_ict.evaluate(None, np.zeros(render_ict.n_expressions))
    cur = render_ict.evaluate(None, talking_frames[1])
    pose = rigid_transform(euler_to_matrix(25.0, 0.0, 0.0), None)
    sharp = scene_renderer(render_ict, small).render_frame(cur, pose, prev_vertices=prev, prev_pose=np.eye(4))["cam0"]
    blur = scene_renderer(render_ict, blurred).render_frame(cur, pose, prev_vertices=prev, prev_pose=np.eye(4))["cam0"]
    assert np.array_equal(sharp["seg"], blur["seg"]) and np.array_equal(sharp["depth"], blur["depth"])
    # the moving head smears: coverage (alpha) spreads over more pixels
    assert (blur["alpha"] > 0.05).sum() > (sharp["alpha"] > 0.05).sum() * 1.05


def test_per_frame_lights_change_the_image_without_recompiling(render_ict):
    from augment.scene.model import Light as Lt

    small = dataclasses.replace(SCENE, cameras=(dataclasses.replace(CAM, width=48, height=40),),
                                lights=(Lt(kind="area", position=(0.4, 0.3, 0.6), size=0.4),
                                        Lt(kind="point", position=(-0.5, 0.2, 0.5), ev=-1.0),
                                        Lt(kind="constant", ev=-2.0)))
    r = scene_renderer(render_ict, small)
    images, counts = [], []
    R.enable_kernel_history(True)
    R.take_kernel_history()
    for k, (x, kelvin) in enumerate(((0.4, 6500.0), (-0.4, 3000.0), (0.0, 7500.0), (0.2, 4000.0))):
        lights = (dataclasses.replace(small.lights[0], position=(x, 0.3, 0.6), kelvin=kelvin),
                  dataclasses.replace(small.lights[1], position=(-x, 0.2, 0.5), ev=-1.0 - k * 0.3),
                  dataclasses.replace(small.lights[2], ev=-2.0 - k * 0.2))
        images.append(r.render_frame(render_ict.canonical, frame_index=0, lights=lights)["cam0"]["rgb"])
        counts.append(R.kernel_counts(R.take_kernel_history()))
    R.enable_kernel_history(False)
    assert counts[2]["compiled"] == 0 and counts[3]["compiled"] == 0, counts
    left = images[0][:, :24].mean() / images[0][:, 24:].mean()
    right = images[1][:, :24].mean() / images[1][:, 24:].mean()
    assert abs(left - right) > 0.05  # the key light moved from one side to the other
    warm = images[1].reshape(-1, 3).mean(0)
    assert warm[0] / warm[2] > images[2].reshape(-1, 3).mean(0)[0] / images[2].reshape(-1, 3).mean(0)[2]
