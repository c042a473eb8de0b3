"""Rig core on the real ICT rig: numpy vs torch evaluation, OBJ round trip, fingerprint; OBJ parser details."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.errors import InputError
from augment.io import mesh as meshio
from augment.rig import obj as objio
from augment.rig.model import FaceRig


@pytest.fixture(scope="module")
def ict(ict_dir):
    from augment.rig.ict import ict_rig

    return ict_rig(ict_dir)


def test_numpy_and_torch_evaluation_agree(ict):
    torch = pytest.importorskip("torch")
    from augment.rig.torch_rig import RigLayer

    rng = np.random.default_rng(7)
    ident = rng.standard_normal((2, 1, ict.n_identity)).astype(np.float32)      # (B, 1, K)
    expr = rng.uniform(0.0, 1.0, (2, 3, ict.n_expressions)).astype(np.float32)  # (B, T, E)
    want = ict.evaluate(ident, expr)                                             # (B, T, V, 3)
    got = RigLayer(ict)(torch.from_numpy(ident), torch.from_numpy(expr)).numpy()
    assert want.shape == got.shape == (2, 3, ict.n_vertices, 3)
    assert np.abs(want - got).max() < 1e-5
    # and the evaluation is the linear model itself: one mode, one shape
    a = np.zeros(ict.n_identity, np.float32)
    a[3] = 1.5
    e = np.zeros(ict.n_expressions, np.float32)
    e[ict.expression_index("jawOpen")] = 0.5
    one = ict.evaluate(a, e)
    ref = ict.canonical + 1.5 * ict.identity_basis[3] + 0.5 * ict.expression_basis[ict.expression_index("jawOpen")]
    assert np.abs(one - ref).max() < 1e-6


def test_write_obj_round_trip(ict, tmp_path):
    rng = np.random.default_rng(3)
    verts = ict.evaluate(rng.standard_normal(ict.n_identity), rng.uniform(0, 1, ict.n_expressions))
    path = objio.write_obj(tmp_path / "posed.obj", verts, ict)
    back = meshio.read_obj(path)
    assert np.abs(back.vertices - verts).max() < 1e-6
    assert np.array_equal(back.polygon_offsets, ict.polygon_offsets)
    assert np.array_equal(back.polygon_vertices, ict.polygon_vertices)
    assert np.abs(back.uvs[back.polygon_uvs] - objio.polygon_corner_uvs(ict)).max() < 1e-6
    assert set(back.groups) >= {"skin", "lips", "teeth", "pupil"}
    with pytest.raises(InputError, match=r"vertices must be"):
        objio.write_obj(tmp_path / "bad.obj", verts[:10], ict)
    assert not (tmp_path / "bad.obj").exists()


def test_fingerprint_tracks_content(ict):
    assert ict.fingerprint() == ict.fingerprint()
    canonical = ict.canonical.copy()
    canonical[100, 1] += 1e-4
    moved = dataclasses.replace(ict, canonical=canonical)
    assert moved.fingerprint() != ict.fingerprint()
    renamed = dataclasses.replace(ict, expression_names=tuple(reversed(ict.expression_names)))
    assert renamed.fingerprint() != ict.fingerprint()


SMALL_OBJ = b"""# a quad, a pentagon and a triangle; a gap in the v lines; colours on one vertex
mtllib x.mtl
v 0 0 0
v 1 0 0
v 1 1 0 0.5 0.5 0.5
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
v 2 0 0
v 2 1 0
usemtl A
f 1/1 2/2 3/3 4/4
usemtl B
f 2/2 5/1 6/3 3/3 -4/4
f 1//1 2//1 4//1
"""


def test_parse_small_obj_and_fan_split():
    mesh = meshio.parse_obj(SMALL_OBJ, "small.obj")
    assert mesh.vertices.shape == (6, 3) and mesh.uvs.shape == (4, 2)
    assert np.array_equal(mesh.vertices[2], [1, 1, 0]) and np.array_equal(mesh.vertices[5], [2, 1, 0])
    assert mesh.groups == ("A", "B") and list(mesh.polygon_groups) == [0, 1, 1]
    assert list(mesh.polygon_offsets) == [0, 4, 9, 12]
    assert list(mesh.polygon_vertices[4:9]) == [1, 4, 5, 2, 2]  # -4 of 6 vertices is vertex 3 (0-based 2)
    assert list(mesh.polygon_uvs[9:]) == [-1, -1, -1]           # "v//vn" has no uv
    corners, poly = meshio.fan_triangulate(mesh.polygon_offsets, mesh.polygon_vertices)
    tris = mesh.polygon_vertices[corners]
    assert tris.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2], [1, 2, 2], [0, 1, 3]]
    assert poly.tolist() == [0, 0, 1, 1, 1, 2]


@pytest.mark.parametrize("text, message", [
    (b"v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", r"bad\.obj: line 2: expected 3 finite numbers"),
    (b"v 0 0 0\nv 1 nan 0\nv 0 1 0\n", r"bad\.obj: line 2: expected 3 finite numbers"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", r"bad\.obj: a face refers to vertex 4, the file has 3"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", r"bad\.obj: line 4: a face needs at least 3 corners"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", r"bad\.obj: line 4: cannot parse face"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n", r"bad\.obj: a face refers to a texture coordinate"),
])
def test_parse_errors_name_file_and_line(text, message):
    with pytest.raises(InputError, match=message):
        meshio.parse_obj(text, "bad.obj")


def test_read_vertices_count_check():
    with pytest.raises(InputError, match=r"s\.obj: has 2 vertices, expected 3"):
        meshio.read_vertices(b"v 0 0 0\nv 1 1 1\n", "s.obj", expected=3)


def test_rig_is_frozen_and_validated(ict):
    with pytest.raises(dataclasses.FrozenInstanceError):
        ict.name = "x"  # type: ignore[misc]
    with pytest.raises(InputError, match=r"landmarks"):
        dataclasses.replace(ict, landmarks=ict.landmarks[:10])
    assert isinstance(ict, FaceRig)


@pytest.mark.parametrize("spec", ["builtin", "ict"])
def test_cli_rig_info_json(spec, ict, ict_dir, monkeypatch, capsys):
    import json

    from augment.cli import main
    from augment.rig.resolve import resolve_rig

    monkeypatch.setenv("AUGMENT_ICT_PATH", str(ict_dir))  # 'ict' → the cache entry the fixture made
    assert main(["rig", "info", spec, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    rig = ict if spec == "ict" else resolve_rig("builtin")
    assert info["name"] == rig.name and info["fingerprint"] == rig.fingerprint()
    assert (info["vertices"], info["identity_modes"], info["expressions"]) == (rig.n_vertices, rig.n_identity, rig.n_expressions)
    assert info["triangles"] == sum(p["triangles"] for p in info["parts"].values())
    assert info["landmarks"] == 68 and info["units"] == "m"
    # builtin_rig() is memoised per process, so when another test built it first the load is ~0 s.
    assert info["load_seconds"] >= 0
    print(f"\nrig info {spec}: load {info['load_seconds']:.3f} s")
    assert main(["rig", "info", spec]) == 0
    table = capsys.readouterr().out
    assert f"vertices        {rig.n_vertices}" in table and "parts" in table


def test_parse_crlf_obj():
    text = b"v 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nvt 0 0\r\nvt 1 0\r\nvt 1 1\r\nusemtl M\r\nf 1/1 2/2 3/3\r\n"
    mesh = meshio.parse_obj(text, "crlf.obj")
    assert mesh.vertices.tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0]]
    assert mesh.groups == ("M",) and mesh.polygon_uvs.tolist() == [0, 1, 2]
