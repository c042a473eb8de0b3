"""The body on real renders: below the chin there is neck and garment, not backdrop, and the neck
stays in one piece when the head turns."""

from __future__ import annotations


import numpy as np
import pytest

from augment.run.scene_build import scene_renderer
from augment.render.labels import euler_to_matrix, rigid_transform
from augment.scene.assets.body import dress_scene
from augment.scene.assets.garments import BodyRanges
from augment.scene.attached import attached_world
from augment.scene.model import Camera, Light, Scene

SIZE = 72


def _renderer(rig, seed: int = 3, distance: float = 0.75, fov: float = 34.0):
    cam = Camera.orbit(distance, 0.0, 5.0, width=SIZE, height=SIZE, fov_deg=fov)
    scene, _ = dress_scene(Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=2, seed=0), rig,
                           rig.canonical, BodyRanges(), np.random.default_rng(seed))
    return scene_renderer(rig, scene)


def _project(view: dict, points: np.ndarray) -> np.ndarray:
    cam = points @ view["R"].T + view["t"]
    uv = cam @ view["K"].T
    return uv[:, :2] / uv[:, 2:3]


@pytest.mark.parametrize("rig_name", ["builtin", "ict"])
def test_below_the_chin_there_is_body_not_background(rig_name, request):
    rig = request.getfixturevalue(f"render_{rig_name}")
    view = _renderer(rig).render_frame(rig.canonical, rgb=False)["cam0"]
    seg = view["seg"]
    chin = view["landmarks_2d_fixed"][8]
    col, row = int(round(chin[0])), int(np.ceil(chin[1])) + 2
    below = seg[row:, col - 2:col + 3]
    assert (below != 0).all(), np.unique(below, return_counts=True)
    body = np.isin(below, (19, 20)).all(axis=1)
    first = int(np.argmax(body))                 # the rig's own neck (class 1), then the body to the edge
    assert body[first:].all() and first < 0.7 * len(body), below[:, 2]
    bottom = seg[-3:]                         # the bust is not cut off above the image's lower edge
    assert np.isin(bottom, (19, 20)).mean() > 0.3, np.unique(bottom, return_counts=True)
    assert (seg == 19).sum() > 0.1 * seg.size and (seg == 20).sum() > 0.01 * seg.size


@pytest.mark.parametrize("rig_name", ["builtin", "ict"])
def test_under_a_30_degree_yaw_the_neck_stays_connected_to_the_collar(rig_name, request):
    rig = request.getfixturevalue(f"render_{rig_name}")
    renderer = _renderer(rig, distance=0.5, fov=30.0)
    skin = renderer.scene.attachments[0]
    for yaw, pitch, roll in ((30.0, 0.0, 0.0), (-30.0, 8.0, 4.0)):
        pose = rigid_transform(euler_to_matrix(yaw, pitch, roll), None)
        view = renderer.render_frame(rig.canonical, pose, rgb=False)["cam0"]
        world = renderer.world_vertices(rig.canonical, pose)
        posed = attached_world(skin, renderer.anchor, world, rig.triangles, pose)
        rows = len(skin.vertices) // 49
        cols = posed.reshape(49, rows, 3)
        w = skin.skin_world_weight.reshape(49, rows)
        front = [k for k in range(48) if abs(((k * 7.5 + 180) % 360) - 180) < 60]
        gaps = 0
        for k in front:
            end = int(np.argmax(w[k] >= 1.0)) if (w[k] >= 1.0).any() else rows - 1  # a collar's skin ends higher
            neck = cols[k, 1:end + 1]                    # from the ring down to the collar
            dense = np.concatenate([a + (b - a) * np.linspace(0, 1, 8)[:, None] for a, b in zip(neck[:-1], neck[1:])])
            px = np.floor(_project(view, dense)).astype(int)
            inside = (px >= 0).all(axis=1) & (px < SIZE).all(axis=1)
            gaps += int((view["seg"][px[inside, 1], px[inside, 0]] == 0).sum())
        assert gaps == 0, (yaw, gaps)
        assert (view["seg"] == 20).any()
