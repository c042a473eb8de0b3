"""Pure label math: camera matrices, projection, colour temperature, sRGB, classes."""

from __future__ import annotations

import numpy as np
import pytest

from augment.render import labels as L
from augment.render.materials import lash_mask, lash_opacity, vertex_normals
from augment.rig.model import PART_ID


def test_look_at_extrinsics_are_opencv():
    R, t = L.look_at_extrinsics(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]))
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    cam = L.to_camera(np.array([[0.1, 0.2, 0.0]]), R, t)[0]
    # world +x (subject's left) is image right, world +y is image up (= -y camera), 1 m in front
    assert cam[0] == pytest.approx(0.1) and cam[1] == pytest.approx(-0.2) and cam[2] == pytest.approx(1.0)


def test_intrinsics_project_the_field_of_view_edges():
    K = L.intrinsics(200, 100, 90.0, (3.0, -2.0))
    R, t = np.eye(3), np.zeros(3)
    uv, z = L.project(np.array([[1.0, 0.0, 1.0], [0.0, 0.0, 2.0]]), K, R, t)
    assert uv[0] == pytest.approx([203.0, 48.0])  # 45 degrees right = the image edge (+ offset)
    assert uv[1] == pytest.approx([103.0, 48.0]) and z[1] == 2.0
    assert L.in_frame(uv, z, 200, 100).tolist() == [False, True]


def test_kelvin_to_rgb_is_warm_to_cool_with_unit_luminance():
    warm, d65, cool = L.kelvin_to_rgb(2700), L.kelvin_to_rgb(6504), L.kelvin_to_rgb(7500)
    for c in (warm, d65, cool):
        assert 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2] == pytest.approx(1.0)
    assert warm[0] / warm[2] > 2.0 and cool[2] > cool[0]
    assert np.allclose(d65, 1.0, atol=0.06)  # 6504 K on the Planckian locus is near D65 white


def test_srgb_round_trip_and_classes():
    x = np.linspace(0, 1, 256, dtype=np.float32)[:, None].repeat(3, 1)
    assert np.abs(L.srgb8_to_linear(L.linear_to_srgb8(x)) - x).max() < 0.01
    cls = L.part_to_class()
    assert cls[PART_ID["pupil"]] == cls[PART_ID["iris"]] == 4
    assert L.CLASS_NAMES[int(cls[PART_ID["skin"]])] == "skin" and L.CLASS_NAMES[0] == "background"


def test_bbox_clips_and_vertex_normals_point_out():
    assert L.bbox(np.array([[-5.0, 10.0], [50.0, 120.0]]), 40, 100).tolist() == [0.0, 10.0, 40.0, 100.0]
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    n = vertex_normals(v, np.array([[0, 1, 2]]))
    assert np.allclose(n, [0, 0, 1])


def test_lash_mask_lookup_matches_the_texture():
    mask = lash_mask()
    assert mask.shape[0] == 2 and 0.2 < mask[0].mean() < 0.6 and mask[1].mean() < mask[0].mean()
    u = (np.arange(mask.shape[1]) + 0.5) / mask.shape[1]
    assert np.array_equal(lash_opacity(np.stack([u + 6.0, np.full_like(u, 0.75)], 1)), mask[0])  # UDIM tile 6
    assert np.array_equal(lash_opacity(np.stack([u, np.full_like(u, 0.25)], 1)), mask[1])
