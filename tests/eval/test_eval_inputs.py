"""The .pts reader, the crop protocol and the augmentations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from augment.errors import InputError
from augment.eval import augmentations as A
from augment.eval.crops import BOX_SCALE, apply_affine, box_affine, crop_face, landmark_box, warp
from augment.eval.realfaces import list_faces, load_rgb, read_pts, write_pts


def _pts_text(points: np.ndarray, n: int = 68) -> str:
    body = "\n".join(f"{x} {y}" for x, y in points)
    return f"version: 1\nn_points:  {n}\n{{\n{body}\n}}\n"


def test_pts_round_trip_and_shift(tmp_path: Path):
    pts = np.random.default_rng(0).uniform(0, 300, (68, 2))
    write_pts(tmp_path / "a.pts", pts)
    assert np.allclose(read_pts(tmp_path / "a.pts"), pts, atol=1e-6)
    ones = np.ones((68, 2))
    ones[5] = (10.0, 20.0)
    (tmp_path / "b.pts").write_text(_pts_text(ones))
    got = read_pts(tmp_path / "b.pts")  # 1-based index (1, 1) is the top-left pixel centre (0.5, 0.5)
    assert np.array_equal(got[0], [0.5, 0.5]) and np.array_equal(got[5], [9.5, 19.5])
    assert "1.500000 1.500000" in (write_pts(tmp_path / "c.pts", np.ones((68, 2))).read_text())


@pytest.mark.parametrize("text, match", [
    (_pts_text(np.ones((67, 2)), 67), "n_points: 68"),
    (_pts_text(np.ones((67, 2))), "68 'x y' lines"),
    (_pts_text(np.ones((68, 2))).replace("}", ""), "68 'x y' lines"),
    (_pts_text(np.ones((68, 2))).replace("1.0 1.0", "a b", 1), "two numbers"),
    (_pts_text(np.ones((68, 2))).replace("1.0 1.0", "1.0 1.0 3.0", 1), "two numbers"),
    (_pts_text(np.ones((68, 2))).replace("1.0 1.0", "nan 1.0", 1), "68 finite"),
], ids=["n_points", "lines", "brace", "text", "three", "nan"])
def test_pts_malformed(tmp_path: Path, text: str, match: str):
    (tmp_path / "x.pts").write_text(text)
    with pytest.raises(InputError, match=match) as err:
        read_pts(tmp_path / "x.pts")
    assert "x.pts" in str(err.value)


def test_folder_errors(tmp_path: Path):
    with pytest.raises(InputError, match="does not exist"):
        list_faces(tmp_path / "none")
    with pytest.raises(InputError, match="no .jpg"):
        list_faces(tmp_path)
    (tmp_path / "a.jpg").write_bytes(b"")
    with pytest.raises(InputError, match="a.pts"):
        list_faces(tmp_path)


def test_real_faces_read(real_faces: Path):
    faces = list_faces(real_faces)
    assert len(faces) == 330
    img = load_rgb(faces[0].image)
    h, w = img.shape[:2]
    assert faces[0].landmarks.min() > 0 and faces[0].landmarks[:, 0].max() < w and faces[0].landmarks[:, 1].max() < h


def test_box_and_warp_convention():
    pts = np.array([[10.0, 20.0], [50.0, 40.0]] * 34)
    cx, cy, side = landmark_box(pts)
    assert (cx, cy, side) == (30.0, 30.0, BOX_SCALE * 40.0)
    img = np.zeros((80, 80, 3), np.uint8)
    img[30, 20] = 255  # pixel centre (20.5, 30.5)
    affine = box_affine(np.array([25.0, 30.0, 20.0]), 80)  # 4x zoom of x 15..35, y 20..40
    crop = warp(img, affine, 80)[..., 0]
    ys, xs = np.mgrid[0:80, 0:80] + 0.5
    centroid = np.array([(crop * xs).sum(), (crop * ys).sum()]) / crop.sum()
    assert np.allclose(centroid, apply_affine(affine, np.array([20.5, 30.5])), atol=1e-6)
    c, p, _ = crop_face(img, pts, 64)
    assert c.shape == (64, 64, 3)  # the larger side (x, 40 px) spans 1 / BOX_SCALE of the crop, centred
    assert np.allclose(p.min(0), [32 - 32 / BOX_SCALE, 32 - 16 / BOX_SCALE])
    assert np.allclose(p.max(0), [32 + 32 / BOX_SCALE, 32 + 16 / BOX_SCALE])


def test_flip_permutation():
    perm = A.FLIP_68
    assert np.array_equal(perm[perm], np.arange(68))
    assert set(perm[36:42]) == set(range(42, 48)) and perm[36] == 45 and perm[39] == 42
    assert perm[0] == 16 and perm[8] == 8 and perm[30] == 30 and perm[48] == 54 and perm[62] == 62


def test_flip_maps_eyes_and_pixels():
    rng = np.random.default_rng(3)
    img = (rng.random((96, 96, 3)) * 255).astype(np.uint8)
    pts = rng.uniform(20, 76, (68, 2))
    plain = A.AugmentConfig.none()
    flip = A.AugmentConfig(**{**plain.__dict__, "flip": 1.0})
    x0, p0 = A.geometric(img, pts, np.random.default_rng(0), plain, 64)
    x1, p1 = A.geometric(img, pts, np.random.default_rng(0), flip, 64)
    assert np.allclose(x1, x0[:, ::-1], atol=1e-5)
    mirrored = np.stack([64.0 - p0[:, 0], p0[:, 1]], axis=1)
    assert np.allclose(p1[36:42].mean(0), mirrored[42:48].mean(0))  # new right eye = mirrored left eye
    assert np.allclose(p1, mirrored[A.FLIP_68])


def test_augment_seeded_and_bounded():
    rng = np.random.default_rng(1)
    img = (rng.random((96, 96, 3)) * 255).astype(np.uint8)
    pts = rng.uniform(20, 76, (68, 2))
    cfg = A.AugmentConfig(colour=1, greyscale=0.5, blur=1, noise=1, jpeg=1, occlusion=1)
    a = A.augment(img, pts, np.random.default_rng(7), cfg, 64)
    b = A.augment(img, pts, np.random.default_rng(7), cfg, 64)
    c = A.augment(img, pts, np.random.default_rng(8), cfg, 64)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])
    assert a[0].shape == (64, 64, 3) and a[0].dtype == np.float32 and 0 <= a[0].min() and a[0].max() <= 1
