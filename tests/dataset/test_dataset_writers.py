import numpy as np
import pytest
import trimesh

from augment.io.files import read_image, write_exr, write_npz, write_png
from augment.io.mesh import write_ply
from augment.errors import InputError


def test_png_round_trip_exact(tmp_path):
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (6, 7, 3), dtype=np.uint8)
    seg = rng.integers(0, 11, (6, 7), dtype=np.uint8)
    d16 = rng.integers(0, 65535, (6, 7), dtype=np.uint16)
    for name, img in (("rgb.png", rgb), ("seg.png", seg), ("d16.png", d16)):
        write_png(tmp_path / name, img)
        back, _ = read_image(tmp_path / name)
        assert np.array_equal(back.reshape(img.shape), img)


def test_exr_named_channels_round_trip_exact(tmp_path):
    rng = np.random.default_rng(1)
    rgb = rng.random((5, 4, 3), dtype=np.float32)
    depth = rng.random((5, 4), dtype=np.float32)
    normal = rng.standard_normal((5, 4, 3)).astype(np.float32)
    write_exr(tmp_path / "f.exr", {"rgb": rgb, "depth": depth, "normal": normal})
    back, names = read_image(tmp_path / "f.exr")
    assert names == ("R", "G", "B", "depth", "normal.x", "normal.y", "normal.z")
    assert np.array_equal(back[..., :3], rgb) and np.array_equal(back[..., 3], depth)
    assert np.array_equal(back[..., 4:], normal)


def test_bad_image_input_names_the_file(tmp_path):
    with pytest.raises(InputError, match="bad.png"):
        write_png(tmp_path / "bad.png", np.zeros((2, 2), np.float32))
    with pytest.raises(InputError, match="channel 'depth'"):
        write_exr(tmp_path / "x.exr", {"rgb": np.zeros((2, 2, 3)), "depth": np.zeros((3, 2))})
    assert not list(tmp_path.iterdir())


def test_ply_and_npz_round_trip(tmp_path):
    mesh = trimesh.creation.icosphere(subdivisions=2)
    write_ply(tmp_path / "m.ply", mesh.vertices, mesh.faces)
    back = trimesh.load(tmp_path / "m.ply", process=False)
    assert np.allclose(back.vertices, mesh.vertices.astype(np.float32), atol=0)
    assert np.array_equal(back.faces, mesh.faces)
    write_npz(tmp_path / "g.npz", vertices=mesh.vertices.astype(np.float32))
    with np.load(tmp_path / "g.npz", allow_pickle=False) as z:
        assert np.array_equal(z["vertices"], mesh.vertices.astype(np.float32))
    with pytest.raises(InputError, match="pickle"):
        write_npz(tmp_path / "o.npz", bad=np.array([{"a": 1}], dtype=object))
