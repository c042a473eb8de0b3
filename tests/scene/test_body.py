"""The body below the head as data: its neck ring on the rig, per-identity draws, the skinned blend."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest
from pydantic import ValidationError

from augment.render.labels import euler_to_matrix, rigid_transform
from augment.rig.builtin import builtin_rig
from augment.scene.assets.body import body_attachments, dress_scene
from augment.scene.assets.garments import GARMENTS, BodyRanges
from augment.scene.attached import attached_world
from augment.scene.model import Material, Scene

POSED = r"""
import hashlib, sys, numpy as np
from augment.render.labels import euler_to_matrix, rigid_transform
from augment.rig.builtin import builtin_rig
from augment import portable
from augment.scene.assets.body import body_attachments
from augment.scene.assets.garments import BodyRanges
from augment.scene.attached import attached_world
from augment.scene.model import Material
rig = builtin_rig()
meshes, _ = body_attachments(rig, rig.canonical, Material(), BodyRanges(), np.random.default_rng(5))
anchor = rig.canonical[rig.landmarks].astype(np.float64).mean(0)
h = hashlib.sha256()
for yaw, pitch, roll in ((30, 0, 0), (-20, 12, 5)):
    pose = rigid_transform(euler_to_matrix(yaw, pitch, roll), np.array([0.003, -0.002, 0.001]))
    world = rig.canonical.astype(np.float64) - anchor
    world = portable.matmul(world, pose[:3, :3].T) + pose[:3, 3]
    for m in meshes:
        h.update(attached_world(m, anchor, world, rig.triangles, pose).tobytes())
print(h.hexdigest())
"""


@pytest.fixture(scope="module")
def render_ict(ict_dir):
    from augment.rig.ict import ict_rig

    return ict_rig(ict_dir)


def _draw(seed: int, rig=None, **ranges):
    rig = rig or builtin_rig()
    return body_attachments(rig, rig.canonical, Material(), BodyRanges(**ranges), np.random.default_rng(seed))


def test_the_body_is_drawn_from_the_seed_and_reproduces_the_rest_shape_on_the_rest_head():
    rig = builtin_rig()
    (skin, garment), record = _draw(3, rig)
    (skin2, garment2), record2 = _draw(3, rig)
    assert record == record2 and np.array_equal(garment.vertices, garment2.vertices)
    assert np.array_equal(garment.texture, garment2.texture)
    (_, garment3), record3 = _draw(4, rig)
    assert record3 != record and not np.array_equal(garment3.vertices, garment.vertices)
    assert (skin.seg_class, garment.seg_class) == (20, 19) and record["garment"] in GARMENTS
    anchor = rig.canonical[rig.landmarks].astype(np.float64).mean(0)
    rest_world = rig.canonical.astype(np.float64) - anchor
    for m in (skin, garment):   # the binding puts every vertex back where it was drawn
        np.testing.assert_allclose(attached_world(m, anchor, rest_world, rig.triangles, None),
                                   m.vertices - anchor, atol=1e-9)
    assert skin.material.color == Material().skin_tone


def test_the_neck_top_rides_the_head_and_the_torso_stays_in_the_world():
    rig = builtin_rig()
    (skin, garment), _ = _draw(3, rig)
    anchor = rig.canonical[rig.landmarks].astype(np.float64).mean(0)
    pose = rigid_transform(euler_to_matrix(30.0, 10.0, 0.0), None)
    world = (rig.canonical.astype(np.float64) - anchor) @ pose[:3, :3].T
    posed = attached_world(skin, anchor, world, rig.triangles, pose)
    w = skin.skin_world_weight
    head_carried = (skin.vertices[w == 0] - anchor) @ pose[:3, :3].T
    np.testing.assert_allclose(posed[w == 0], head_carried, atol=1e-9)   # rigid pose: the ring turns with the head
    np.testing.assert_array_equal(posed[w == 1], skin.vertices[w == 1] - anchor)
    g = attached_world(garment, anchor, world, rig.triangles, pose)
    np.testing.assert_array_equal(g[garment.skin_world_weight == 1], garment.vertices[garment.skin_world_weight == 1] - anchor)
    # the sheet stays connected: no edge of the blend stretches by more than 2 cm (the head's swing at the ring)
    for m, p in ((skin, posed), (garment, g)):
        e = m.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        rest = np.linalg.norm(np.diff(m.vertices[e], axis=1)[:, 0], axis=1)
        now = np.linalg.norm(np.diff(p[e], axis=1)[:, 0], axis=1)
        assert (now <= rest + 0.02).all(), float((now - rest).max())


def test_probability_zero_leaves_the_scene_as_it_was_and_bad_ranges_are_refused():
    rig = builtin_rig()
    scene = Scene()
    out, record = dress_scene(scene, rig, rig.canonical, BodyRanges(probability=0.0), np.random.default_rng(1))
    assert out is scene and record is None
    with pytest.raises(ValidationError, match="garments"):
        BodyRanges(garments={"toga": 1.0})
    with pytest.raises(ValidationError, match="probability"):
        BodyRanges(probability=1.5)
    with pytest.raises(ValidationError, match="neck_length"):
        BodyRanges(neck_length=(0.9, 0.5))


@pytest.mark.parametrize("family", GARMENTS)
def test_every_garment_family_builds_on_the_ict_rig(family, render_ict):
    (skin, garment), record = _draw(2, render_ict, garments={family: 1.0})
    assert record["garment"] == family
    assert np.isfinite(garment.vertices).all() and np.isfinite(skin.skin_offset).all()
    # the shoulders are wider than the neck ring, scaled to the head
    lm = render_ict.canonical[render_ict.landmarks]
    jaw = float(np.linalg.norm(lm[16] - lm[0]))
    assert 2.4 * jaw < record["shoulder_width_m"] < 3.3 * jaw


def test_posed_body_vertices_are_bit_identical_with_one_and_two_threads():
    digests = set()
    for threads in ("1", "2"):
        env = {**os.environ, "OMP_NUM_THREADS": threads, "OPENBLAS_NUM_THREADS": threads, "MKL_NUM_THREADS": threads}
        out = subprocess.run([sys.executable, "-c", POSED], env=env, check=True, capture_output=True, text=True)
        digests.add(out.stdout.strip())
    assert len(digests) == 1 and len(next(iter(digests))) == len(hashlib.sha256().hexdigest())
