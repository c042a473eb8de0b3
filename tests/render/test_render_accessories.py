"""Accessories on real renders: glasses, props, masks; their pixels' classes and the points they hide."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from pydantic import ValidationError

from augment.render import mitsuba as R
from augment.run.scene_build import scene_renderer
from augment.render.labels import euler_to_matrix, rigid_transform
from augment.render.visibility import ACCESSORY, LASHES, OCCLUDER, SELF, VISIBLE
from augment.scene.assets.accessories import AccessoryRanges, sample_accessories
from augment.scene.assets.glasses import make_glasses
from augment.scene.assets.headfit import HeadFit
from augment.scene.assets.occluders import make_occluder
from augment.scene.assets.wearables import make_mask
from augment.scene.model import Camera, Light, Scene
from augment.scene.randomize import SceneRanges

EYES = list(range(36, 48))


def _view(rig, atts, cam: Camera, verts=None, pose=None, rgb=False, spp=1) -> dict[str, np.ndarray]:
    renderer = scene_renderer(rig, Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=spp, seed=0,
                                         attachments=tuple(atts)))
    return renderer.render_frame(rig.canonical if verts is None else verts, pose, rgb=rgb)["cam0"]


def _pixel(view, points) -> np.ndarray:
    """Segmentation class under each (N,) landmark's projected pixel."""
    uv = np.floor(view["landmarks_2d_fixed"][points]).astype(int)
    return view["seg"][uv[:, 1], uv[:, 0]]


def _near(view, points, cls: int) -> np.ndarray:
    """(N,) bool: class ``cls`` lies within one pixel of each landmark's pixel (thin wires are sub-pixel)."""
    uv = np.floor(view["landmarks_2d_fixed"][points]).astype(int)
    seg = np.pad(view["seg"], 1)
    return np.array([(seg[y:y + 3, x:x + 3] == cls).any() for x, y in uv])


@pytest.mark.parametrize("rig_name", ["builtin", "ict"])
def test_glasses_carry_class_15_around_the_eyes_and_clear_lenses_hide_no_eye(rig_name, request):
    rig = request.getfixturevalue(f"render_{rig_name}")
    fit = HeadFit.of(rig, rig.canonical)
    cam = Camera.orbit(0.5, 0.0, 0.0, width=96, height=96, fov_deg=30.0)
    bare = _view(rig, (), cam)
    clear = _view(rig, make_glasses(fit, np.random.default_rng(0), "rectangular", sunglasses=False), cam)
    assert (bare["seg"] == 15).sum() == 0
    assert (_pixel(clear, EYES) == 15).all()                       # every eye point lies under the glasses
    rows = np.flatnonzero((clear["seg"] == 15).any(axis=1))
    assert rows.max() < clear["landmarks_2d_fixed"][51, 1]          # nothing of them below the nose
    assert np.isin(clear["landmarks_occluded_by_fixed"][EYES], (VISIBLE, LASHES)).all()  # clear: seen through
    np.testing.assert_array_equal(clear["landmarks_visible_fixed"][EYES], bare["landmarks_visible_fixed"][EYES])
    sun = _view(rig, make_glasses(fit, np.random.default_rng(0), "round", sunglasses=True), cam)
    assert (sun["landmarks_occluded_by_fixed"][EYES] == ACCESSORY).all() and not sun["landmarks_visible_fixed"][EYES].any()


@pytest.mark.parametrize("rig_name", ["builtin", "ict"])
def test_a_glasses_frame_hides_the_points_behind_it(rig_name, request):
    rig = request.getfixturevalue(f"render_{rig_name}")
    fit = HeadFit.of(rig, rig.canonical)
    cam = Camera.orbit(0.5, 0.0, 0.0, width=96, height=96, fov_deg=30.0)
    pose = rigid_transform(euler_to_matrix(45.0, 0.0, 0.0), None)
    bare = _view(rig, (), cam, pose=pose)
    worn = _view(rig, make_glasses(fit, np.random.default_rng(1), "rectangular", sunglasses=False), cam, pose=pose)
    hidden = worn["landmarks_occluded_by_fixed"] == ACCESSORY
    assert (hidden & bare["landmarks_visible_fixed"]).sum() >= 1               # seen before, hidden now
    assert np.isin(bare["landmarks_occluded_by_fixed"][hidden], (VISIBLE, LASHES, SELF)).all()  # or behind the nose
    assert _near(worn, np.flatnonzero(hidden), 15).all()                       # behind glasses pixels
    changed = bare["landmarks_occluded_by_fixed"] != worn["landmarks_occluded_by_fixed"]
    assert np.array_equal(changed, hidden)                                      # nothing else moved


def test_an_occluder_hides_the_points_behind_it_and_only_those(render_builtin):
    rig = render_builtin
    fit = HeadFit.of(rig, rig.canonical)
    cam = Camera.orbit(0.5, 10.0, 0.0, width=96, height=96, fov_deg=30.0)
    phone = make_occluder(fit, np.array(cam.position), np.random.default_rng(2), "phone", (0.5, 0.3, 0.2), (0.4, 0.4))
    bare, worn = _view(rig, (), cam), _view(rig, (phone,), cam)
    code = worn["landmarks_occluded_by_fixed"]
    under = _pixel(worn, np.arange(68)) == 18
    assert 5 <= under.sum() < 68
    assert (code[under] == OCCLUDER).all()
    np.testing.assert_array_equal(code[~under], bare["landmarks_occluded_by_fixed"][~under])
    over_face = (worn["seg"] == 18) & (bare["seg"] > 0)
    assert over_face.sum() > 50 and (worn["depth"][over_face] < bare["depth"][over_face] - 0.05).all()  # well in front


def test_a_face_mask_follows_the_jaw_and_hides_the_mouth(render_builtin):
    rig = render_builtin
    fit = HeadFit.of(rig, rig.canonical)
    mask = make_mask(fit, np.random.default_rng(3))
    cam = Camera.orbit(0.5, 0.0, 0.0, width=64, height=64, fov_deg=30.0)
    w = np.zeros(len(rig.expression_names))
    w[rig.expression_names.index("jawOpen")] = 1.0
    open_jaw = rig.evaluate(None, w)
    shut, opened = _view(rig, (mask,), cam), _view(rig, (mask,), cam, verts=open_jaw)
    for view in (shut, opened):
        assert (view["landmarks_occluded_by_fixed"][48:68] == ACCESSORY).all()
        assert (view["landmarks_occluded_by_fixed"][36:48] != ACCESSORY).all()
    low = lambda v: np.flatnonzero((v["seg"] == 17).any(axis=1)).max()  # noqa: E731
    assert low(opened) > low(shut)                                  # the sheet goes down with the chin


def test_no_accessories_leave_the_scene_as_it_was_and_draws_are_deterministic(render_builtin):
    rig = render_builtin
    cam = np.array([0.0, 0.0, 0.5])
    none, rec = sample_accessories(rig, rig.canonical, cam, (0.5, 0.3, 0.2), AccessoryRanges.none(),
                                   np.random.default_rng(5))
    assert none == () and rec == {}
    every = AccessoryRanges(glasses=1.0, headwear=1.0, face_mask=1.0, occluder=1.0)
    a, ra = sample_accessories(rig, rig.canonical, cam, (0.5, 0.3, 0.2), every, np.random.default_rng(5))
    b, rb = sample_accessories(rig, rig.canonical, cam, (0.5, 0.3, 0.2), every, np.random.default_rng(5))
    c, _ = sample_accessories(rig, rig.canonical, cam, (0.5, 0.3, 0.2), every, np.random.default_rng(6))
    assert ra == rb and [m.name for m in a] == [m.name for m in b] and len(a) == 5
    assert all(np.array_equal(x.vertices, y.vertices) and np.array_equal(x.faces, y.faces) for x, y in zip(a, b))
    assert not np.array_equal(a[0].vertices, c[0].vertices)
    view = Camera.orbit(0.5, 15.0, 0.0, width=64, height=64, fov_deg=30.0)
    one, two = _view(rig, a, view, rgb=True, spp=4), _view(rig, b, view, rgb=True, spp=4)
    for key in ("rgb", "seg", "depth", "landmarks_occluded_by"):
        np.testing.assert_array_equal(one[key], two[key])


def test_accessories_compile_no_kernel_after_the_first_frame(render_builtin):
    rig = render_builtin
    atts, _ = sample_accessories(rig, rig.canonical, np.array([0.0, 0.0, 0.5]), (0.5, 0.3, 0.2),
                                 AccessoryRanges(glasses=1.0, face_mask=1.0, occluder=1.0, headwear=0.0),
                                 np.random.default_rng(7))
    renderer = scene_renderer(rig, Scene(cameras=(Camera.orbit(0.5, 0.0, 0.0, width=32, height=32),),
                                         lights=(Light(kind="constant"),), spp=2, attachments=atts))
    R.enable_kernel_history()
    try:
        counts = []
        for f in range(3):
            pose = rigid_transform(euler_to_matrix(5.0 * f, 2.0 * f, 0.0), np.array([0.003 * f, 0.0, 0.0]))
            renderer.render_frame(rig.canonical, pose, frame_index=f)
            counts.append(R.kernel_counts(R.take_kernel_history()))
    finally:
        R.enable_kernel_history(False)
    assert counts[1]["compiled"] == 0 and counts[2]["compiled"] == 0, counts


_DIGEST = r"""
import hashlib, numpy as np
from augment.rig.builtin import builtin_rig
from augment.scene.assets.accessories import AccessoryRanges, sample_accessories
rig = builtin_rig()
h = hashlib.sha256()
for seed in range(3):
    atts, _ = sample_accessories(rig, rig.canonical, np.array([0.05, 0.02, 0.5]), (0.5, 0.3, 0.2),
                                 AccessoryRanges(glasses=1.0, headwear=1.0, face_mask=1.0, occluder=1.0),
                                 np.random.default_rng(seed))
    for m in atts:
        h.update(np.ascontiguousarray(m.vertices).tobytes()); h.update(m.faces.tobytes())
        if m.skin_offset is not None:
            h.update(m.skin_offset.tobytes()); h.update(m.skin_barycentric.tobytes())
print(h.hexdigest())
"""


def test_accessory_geometry_is_the_same_bits_on_another_cpu_and_thread_count():
    from tests.test_portability import other_cpu_env

    digests = {subprocess.run([sys.executable, "-c", _DIGEST], env=other_cpu_env(threads), check=True,
                              capture_output=True, text=True).stdout.strip() for threads in (1, 2)}
    local = {}
    exec(compile(_DIGEST.replace("print(h.hexdigest())", "out = h.hexdigest()"), "digest", "exec"), local)
    assert digests == {local["out"]}, digests


def test_accessory_ranges_refuse_bad_values():
    with pytest.raises(ValidationError, match="glasses: a probability"):
        SceneRanges(accessories={"glasses": 1.5})
    with pytest.raises(ValidationError, match="occluder_kinds"):
        AccessoryRanges(occluder_kinds=("piano",))
    with pytest.raises(ValidationError, match="extra"):
        AccessoryRanges(hats=0.3)
    with pytest.raises(ValidationError, match="occluder_offset"):
        AccessoryRanges(occluder_offset=(0.5, 1.5))


def test_a_prop_moves_outwards_across_the_line_of_sight():
    from augment.scene.assets.occluders import outward

    view = np.array([0.1, 0.05, 0.6])
    d = view / np.linalg.norm(view)
    for point in (np.array([0.04, -0.03, 0.02]), np.array([-0.05, 0.0, 0.01]), np.array([0.0, -0.07, 0.03])):
        out = outward(point, view, 0.3)
        assert abs(np.linalg.norm(out) - 1.0) < 1e-12 and abs(out @ d) < 1e-12   # a unit step across the view
        across = point - (point @ d) * d
        assert out @ across > 0.99 * np.linalg.norm(across)                       # away from the face centre
    on_axis = outward(0.02 * d, view, 1.0)                                         # the nose tip seen head-on
    assert abs(np.linalg.norm(on_axis) - 1.0) < 1e-12 and abs(on_axis @ d) < 1e-12
    assert not np.allclose(on_axis, outward(0.02 * d, view, 2.5))                 # its way round is the drawn angle


def test_an_offset_prop_hides_fewer_points_than_a_centred_one(render_builtin):
    rig = render_builtin
    fit = HeadFit.of(rig, rig.canonical)
    cam = Camera.orbit(0.5, 10.0, 0.0, width=96, height=96, fov_deg=30.0)
    hidden = []
    for offset in ((0.0, 0.0), (0.9, 0.9)):
        hand = make_occluder(fit, np.array(cam.position), np.random.default_rng(5), "hand", (0.5, 0.3, 0.2),
                             (0.1, 0.1), offset)
        hidden.append(int((_view(rig, (hand,), cam)["landmarks_occluded_by_fixed"] == OCCLUDER).sum()))
    assert hidden[1] < hidden[0] and hidden[1] >= 1, hidden                     # still over part of the face
