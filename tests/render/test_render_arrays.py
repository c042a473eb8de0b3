"""render.arrays: the Mitsuba-free half of a frame, checked on its own (no renderer)."""

import math

import numpy as np

from augment.render import arrays as A
from augment.render import labels as L
from augment.render.materials import lash_opacity
from augment.rig.model import PART_ID
from augment.scene.model import Camera


def _camera_matrices(cam: Camera):
    K = L.intrinsics(cam.width, cam.height, cam.fov_deg, cam.principal_offset)
    R, t = L.look_at_extrinsics(np.array(cam.position), np.array(cam.target), np.array(cam.up))
    return K, R, t, -R.T @ t


def test_pixel_centre_rays_project_back_onto_pixel_centres():
    cam = Camera(position=(0.1, 0.05, 0.5), width=24, height=16, fov_deg=30.0, principal_offset=(1.5, -2.0))
    K, R, t, centre = _camera_matrices(cam)
    origins, dirs = A.pixel_centre_rays(cam, K, R, centre)
    assert origins.shape == dirs.shape == (24 * 16, 3)
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0, atol=1e-6)
    uv, z = L.project(origins + 0.3 * dirs, K, R, t)
    ys, xs = np.mgrid[0:16, 0:24]
    np.testing.assert_allclose(uv, np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5], 1), atol=1e-3)
    assert (z > 0).all()


def test_blend_pose_ends_and_half_way_rotation():
    def about_y(deg, shift):
        m = A.rotation_y(deg)
        m[:3, 3] = shift
        return m
    a, b = about_y(10.0, [0.0, 0.0, 0.0]), about_y(50.0, [0.02, 0.0, -0.04])
    np.testing.assert_allclose(A.blend_pose(a, b, 0.0), a, atol=1e-12)
    np.testing.assert_allclose(A.blend_pose(a, b, 1.0), b, atol=1e-12)
    # the average of two rotations about one axis, projected onto SO(3), is the half-way rotation
    np.testing.assert_allclose(A.blend_pose(a, b, 0.5), about_y(30.0, [0.01, 0.0, -0.02]), atol=1e-12)
    assert math.isclose(np.linalg.det(A.blend_pose(a, b, 0.3)[:3, :3]), 1.0, abs_tol=1e-12)


def test_cast_through_lashes_continues_through_clear_texels_and_see_all_rays():
    # two triangles: 0 an eyelash card, 1 skin behind it; the first cast hits the card, later ones the skin
    parts = np.array([PART_ID["eyelashes"], PART_ID["skin"]])
    grid = np.stack(np.meshgrid(np.linspace(0.01, 0.99, 40), np.linspace(0.01, 0.99, 40)), -1).reshape(-1, 2)
    op = lash_opacity(grid.astype(np.float32))
    clear_uv, solid_uv = grid[np.argmin(op)].astype(np.float32), grid[np.argmax(op)].astype(np.float32)
    assert lash_opacity(clear_uv[None])[0] < 0.5 <= lash_opacity(solid_uv[None])[0]
    calls = []

    def cast(o, d):
        calls.append(len(o))
        first = len(calls) == 1
        n = len(o)
        uv = np.tile(np.float32([[0.5, 0.5]]), (n, 1))
        if first:
            uv[0], uv[1], uv[2] = clear_uv, solid_uv, solid_uv
        tri = np.zeros(n, int) if first else np.ones(n, int)
        return {"valid": np.ones(n, bool), "any": np.ones(n, bool), "t": np.full(n, 0.1 if first else 0.2),
                "p": o + d * 0.1, "n": np.tile(np.float32([0, 0, -1]), (n, 1)), "uv": uv, "triangle": tri}

    o = np.zeros((3, 3), np.float32)
    d = np.tile(np.float32([0, 0, 1]), (3, 1))
    hit = A.cast_through_lashes(cast, parts, o, d, see_all=np.array([False, False, True]))
    # ray 0 crosses a clear texel, ray 1 stops on a lash, ray 2 (a landmark ray) crosses it anyway
    np.testing.assert_array_equal(hit["triangle"], [1, 0, 1])
    np.testing.assert_allclose(hit["t"], [0.3 + 1e-5, 0.1, 0.3 + 1e-5], atol=1e-9)
    assert calls == [3, 2]


def test_pixel_labels_zero_where_nothing_was_hit_and_depth_is_camera_z():
    cam = Camera(width=8, height=8)
    K, R, t, centre = _camera_matrices(cam)
    origins, dirs = A.pixel_centre_rays(cam, K, R, centre)
    n = len(origins)
    valid = np.zeros(n, bool)
    valid[::3] = True
    p = origins + 0.55 * dirs
    hit = {"valid": valid, "triangle": np.where(valid, 1, -1), "p": p.copy(), "uv": np.ones((n, 2), np.float32),
           "n": np.tile(np.float32([0, 0, 1]), (n, 1))}
    out = A.pixel_labels(hit, cam, R, centre, np.array([3, 5], np.uint8), np.array([False, False]))
    depth = out["depth"].ravel()
    np.testing.assert_allclose(depth[valid], L.to_camera(p[valid], R, t)[:, 2], atol=1e-5)
    assert (depth[~valid] == 0).all() and (out["seg"].ravel()[~valid] == 0).all()
    assert (out["seg"].ravel()[valid] == 5).all()
    # world +z normal in the camera frame of a camera on +z looking at the origin: towards the camera (-z)
    np.testing.assert_allclose(out["normal"].reshape(-1, 3)[valid], [[0, 0, -1]] * valid.sum(), atol=1e-6)
