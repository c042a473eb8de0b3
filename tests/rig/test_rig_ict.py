"""ICT-FaceKit importer on the real ICT Face Model Light (../shared/ict-facekit)."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from augment.errors import InputError
from augment.rig import ict
from augment.rig.io import load_rig
from augment.rig.model import PART_ID, PART_NAMES


def _obj_vertices(path: Path) -> np.ndarray:
    """An independent, slow reference reader: the ``v`` lines of an OBJ, in the file's units."""
    rows = [line.split()[1:4] for line in path.read_text().splitlines() if line.startswith("v ")]
    return np.asarray(rows, dtype=np.float64)


@pytest.fixture(scope="module")
def imported(ict_dir):
    """A fresh import from the unpacked folder (not the native cache)."""
    t0 = time.perf_counter()
    rig = ict.import_ict(ict_dir)
    print(f"\nICT import from folder: {time.perf_counter() - t0:.2f} s")
    return rig


def test_counts_and_names(imported, ict_dir):
    info = json.loads((ict_dir / "vertex_indices.json").read_text())
    assert imported.n_vertices == 26719
    assert imported.n_identity == 100
    assert imported.n_expressions == 53
    assert list(imported.expression_names) == info["expressions"]
    assert imported.polygon_offsets.shape[0] - 1 == 26384
    # 548 triangles and 25,836 quads in the OBJ → 548 + 2 * 25,836 triangles
    assert imported.triangles.shape == (548 + 2 * 25836, 3)
    assert np.array_equal(imported.landmarks, np.asarray(info["idx_to_landmark_verts"]))
    assert imported.source_units == "cm"
    assert imported.metadata["face_region"] == list(range(6706))
    assert "MIT" in imported.metadata["licence"]
    ranges = imported.metadata["vertex_ranges"]
    assert sum(b - a for a, b in ranges.values()) == 26719
    assert imported.canonical[slice(*ranges["eyeball_left"]), 0].min() > 0  # subject's left is +x
    assert set(imported.metadata["skipped_shapes"]) == {"PupilDilate_L", "PupilDilate_R", "cheekRaiser_L", "cheekRaiser_R"}


def test_deltas_equal_obj_differences_in_metres(imported, ict_dir):
    neutral = _obj_vertices(ict_dir / "generic_neutral_mesh.obj")
    assert np.abs(imported.canonical - neutral * 0.01).max() < 1e-6
    jaw = _obj_vertices(ict_dir / "jawOpen.obj")
    delta = imported.expression_basis[imported.expression_index("jawOpen")]
    assert np.abs(delta - (jaw - neutral) * 0.01).max() < 1e-6
    assert np.abs(delta).max() > 0.01  # the jaw really opens by more than a centimetre
    ident = _obj_vertices(ict_dir / "identity037.obj")
    assert np.abs(imported.identity_basis[37] - (ident - neutral) * 0.01).max() < 1e-6


def test_metres_and_rig_frame(imported):
    extent = imported.canonical.max(0) - imported.canonical.min(0)
    assert 0.15 < extent[0] < 0.35 and 0.2 < extent[1] < 0.45  # a head in metres, not centimetres
    lm = imported.canonical[imported.landmarks]
    assert lm[30, 2] > lm[36, 2]          # nose tip in front of the eye corners (+z out of the face)
    assert lm[27, 1] > lm[57, 1]          # nose bridge above the lower lip (+y up)
    assert lm[45, 0] > 0 > lm[36, 0]      # subject's left eye corner (iBUG 45) on +x


def test_triangles_face_outward(imported):
    v, t = imported.canonical.astype(np.float64), imported.triangles
    n = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    front = np.isin(t, imported.landmarks[17:68]).any(axis=1)  # triangles at the inner face landmarks
    assert (n[front, 2] > 0).mean() > 0.9
    sclera = imported.triangle_parts == PART_ID["sclera"]
    left = sclera & (v[t[:, 0], 0] > 0)
    centre = v[np.unique(t[left])].mean(0)
    outward = np.einsum("ij,ij->i", n[left], v[t[left]].mean(1) - centre)
    assert (outward > 0).mean() > 0.99


def test_parts(imported):
    counts = np.bincount(imported.triangle_parts, minlength=len(PART_NAMES))
    for part in ("skin", "lips", "sclera", "iris", "pupil", "teeth", "gums_tongue", "mouth_interior",
                 "eyelashes", "eye_overlay"):
        assert counts[PART_ID[part]] > 100, part
    assert counts[PART_ID["teeth"]] == 2 * 4490 - np.sum(np.diff(imported.polygon_offsets)[17006:21496] == 3)
    v = imported.canonical
    lm = v[imported.landmarks]
    lips = np.unique(imported.triangles[imported.triangle_parts == PART_ID["lips"]])
    lo, hi = lm[48:60, :2].min(0) - 0.003, lm[48:60, :2].max(0) + 0.003
    assert ((v[lips, :2] >= lo) & (v[lips, :2] <= hi)).all()   # lips stay inside the mouth's box
    assert np.isin(imported.landmarks[[51, 57]], lips).all()   # upper and lower lip middle are lips
    socket = imported.vertex_parts[11248:13294]
    assert (socket == PART_ID["mouth_interior"]).all()
    # the pupil sits behind the iris ring's hole, on the eye's axis
    eye = imported.metadata["eyes"]["left"]
    centre, axis = np.asarray(eye["centre"]), np.asarray(eye["axis"])
    assert centre[0] > 0 and axis[2] > 0.95
    assert 0.001 < eye["pupil_radius"] < 0.003 and 0.005 < eye["iris_radius"] < 0.009
    left = v[imported.triangles[:, 0], 0] > 0
    tris = v[imported.triangles[(imported.triangle_parts == PART_ID["pupil"]) & left]] - centre  # (n, 3, 3)
    assert (tris @ axis).max() < 0                     # behind the ring
    e1 = np.cross(axis, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    flat = np.stack([tris @ e1, tris @ e2], axis=-1)   # (n, 3, 2) seen along the eye's axis
    a, b, c = flat[:, 0], flat[:, 1], flat[:, 2]

    def side(p, q):  # sign of the origin against edge p → q
        return (q[:, 0] - p[:, 0]) * (-p[:, 1]) - (q[:, 1] - p[:, 1]) * (-p[:, 0])

    s1, s2, s3 = side(a, b), side(b, c), side(c, a)
    covers = ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))
    assert covers.any()                                # the pupil covers the centre of the hole
    # UVs are kept as ICT stores them: v in [0, 1], u in one unit tile per material (UDIM-like)
    uv = imported.triangle_uvs
    assert uv[..., 1].min() >= 0.0 and uv[..., 1].max() <= 1.0
    tile = np.floor(uv[..., 0].mean(axis=1))
    assert (tile[imported.triangle_parts == PART_ID["lips"]] == 0).all()
    assert (tile[imported.triangle_parts == PART_ID["teeth"]] == 3).all()
    assert (tile[imported.triangle_parts == PART_ID["eyelashes"]] == 6).all()


def _linked_copy(ict_dir: Path, dest: Path, replace: dict[str, bytes]) -> Path:
    """A FaceXModel folder of symlinks to the real files, with some files replaced by the given bytes."""
    dest.mkdir()
    for path in ict_dir.iterdir():
        if path.name in replace:
            (dest / path.name).write_bytes(replace[path.name])
        else:
            os.symlink(path, dest / path.name)
    return dest


def test_truncated_obj_names_the_file(ict_dir, tmp_path):
    data = (ict_dir / "browDown_L.obj").read_bytes()
    in_vertices = data[: len(data) // 5]       # cut inside the 'v' lines
    folder = _linked_copy(ict_dir, tmp_path / "a", {"browDown_L.obj": in_vertices[: in_vertices.rfind(b"\n")]})
    with pytest.raises(InputError, match=r"browDown_L\.obj: has \d+ vertices, expected 26719"):
        ict.import_ict(folder)
    folder = _linked_copy(ict_dir, tmp_path / "b", {"browDown_R.obj": data[: len(data) // 5]})  # mid-line
    with pytest.raises(InputError, match=r"browDown_R\.obj: line 18730: cannot parse .v -2.79863 -."):
        ict.import_ict(folder)
    folder = _linked_copy(ict_dir, tmp_path / "c", {"browDown_L.obj": data[: len(data) * 2 // 3]})  # in the faces
    with pytest.raises(InputError, match=r"browDown_L\.obj: its polygons differ"):
        ict.import_ict(folder)


def test_unparsable_and_mismatched_obj(ict_dir, tmp_path):
    lines = (ict_dir / "browDown_L.obj").read_bytes().split(b"\n")
    first_v = next(i for i, line in enumerate(lines) if line.startswith(b"v "))
    bad = lines.copy()
    bad[first_v + 5] = b"v 0.1 zero 0.3"
    folder = _linked_copy(ict_dir, tmp_path / "a", {"browDown_L.obj": b"\n".join(bad)})
    with pytest.raises(InputError, match=rf"browDown_L\.obj: line {first_v + 6}: cannot parse"):
        ict.import_ict(folder)
    first_f = next(i for i, line in enumerate(lines) if line.startswith(b"f "))
    other = lines.copy()
    other[first_f] = b"f 1/1 2/2 3/3"
    folder = _linked_copy(ict_dir, tmp_path / "b", {"browDown_L.obj": b"\n".join(other)})
    with pytest.raises(InputError, match=r"browDown_L\.obj: its polygons differ"):
        ict.import_ict(folder)


def test_truncated_archive_names_the_archive(ict_archive, tmp_path):
    cut = tmp_path / "ICT-FaceKit-FaceXModel.tar.xz"
    with open(ict_archive, "rb") as fh:
        cut.write_bytes(fh.read(3_000_000))
    with pytest.raises(InputError, match=r"ICT archive .*ICT-FaceKit-FaceXModel\.tar\.xz.* not a readable"):
        ict.import_ict(cut)
    junk = tmp_path / "junk.tar.gz"
    junk.write_bytes(b"not an archive at all")
    with pytest.raises(InputError, match=r"junk\.tar\.gz"):
        ict.import_ict(junk)


def test_missing_shape_is_reported(ict_dir, tmp_path):
    import zipfile

    folder = tmp_path / "FaceXModel"
    folder.mkdir()
    names = ("generic_neutral_mesh.obj", "vertex_indices.json", "identity000.obj")
    for name in names:
        os.symlink(ict_dir / name, folder / name)
    with pytest.raises(InputError, match=r"missing 152 files, e\.g\. \['identity001\.obj'"):
        ict.import_ict(folder)
    archive = tmp_path / "ict.zip"  # the zip path (GitHub's other archive format) reads members in place
    with zipfile.ZipFile(archive, "w") as zf:
        for name in names:
            zf.write(ict_dir / name, f"ICT-FaceKit-master/FaceXModel/{name}")
    with pytest.raises(InputError, match=r"ict\.zip': missing 152 files"):
        ict.import_ict(archive)


def test_resolution_order(ict_dir, ict_archive, tmp_path, monkeypatch):
    monkeypatch.setenv("AUGMENT_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("AUGMENT_ICT_URL", raising=False)
    monkeypatch.setenv("AUGMENT_ICT_PATH", str(ict_archive))
    assert ict.resolve_ict_source(ict_dir) == ict_dir                # explicit wins
    assert ict.resolve_ict_source() == ict_archive                    # then the environment
    monkeypatch.setenv("AUGMENT_ICT_PATH", str(tmp_path / "nowhere"))
    with pytest.raises(InputError, match=r"AUGMENT_ICT_PATH"):
        ict.resolve_ict_source()
    monkeypatch.delenv("AUGMENT_ICT_PATH")
    cached = tmp_path / "cache" / "ict" / "FaceXModel"
    cached.parent.mkdir(parents=True)
    os.symlink(ict_dir, cached)
    assert ict.resolve_ict_source() == cached.parent                  # then the user cache
    monkeypatch.setenv("AUGMENT_ICT_URL", "file:///nonexistent/ict.tar.xz")
    shutil.rmtree(cached.parent)
    with pytest.raises(InputError, match=r"could not download"):      # then the download
        ict.resolve_ict_source()
    left = tmp_path / "cache" / "ict"
    assert not left.exists() or not any(left.iterdir())               # nothing half-written


@pytest.mark.slow
def test_cli_import_downloads_via_file_url(ict_archive, tmp_path, monkeypatch, capsys):
    """`augment rig import ict --url file://...`: no local copy → download into the cache → import the .tar.xz."""
    from augment.cli import main

    monkeypatch.setenv("AUGMENT_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("AUGMENT_ICT_PATH", raising=False)
    monkeypatch.delenv("AUGMENT_ICT_URL", raising=False)
    out = tmp_path / "ict10.npz"
    t0 = time.perf_counter()
    assert main(["rig", "import", "ict", "--url", ict_archive.resolve().as_uri(), "--out", str(out),
                 "--identities", "10"]) == 0
    print(f"\ndownload + ICT import from .tar.xz + save: {time.perf_counter() - t0:.2f} s")
    downloaded = tmp_path / "cache" / "ict" / ict_archive.name
    assert downloaded.read_bytes() == ict_archive.read_bytes()
    assert ict.resolve_ict_source() == downloaded  # found in the cache the second time, no download
    capsys.readouterr()
    assert main(["rig", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (info["vertices"], info["identity_modes"], info["expressions"], info["landmarks"]) == (26719, 10, 53, 68)
    assert info["units"] == "m" and info["source_units"] == "cm"
    assert info["parts"]["pupil"]["triangles"] > 0 and info["parts"]["lips"]["triangles"] > 0
    assert info["expression_names"][:2] == ["browDown_L", "browDown_R"]
    assert info["polygons"] == 26384 and info["triangles"] == 52220


def test_ict_rig_cache_and_native_round_trip(imported, ict_dir, tmp_path, monkeypatch):
    """ict_rig imports once, saves the native .npz in cache_dir()/rigs, then loads it: exactly equal."""
    monkeypatch.setenv("AUGMENT_CACHE", str(tmp_path / "cache"))
    calls = []

    def fake_import(src, n_identity=None):  # the real import already ran in the fixture
        calls.append(src)
        return imported

    monkeypatch.setattr(ict, "import_ict", fake_import)
    first = ict.ict_rig(ict_dir)
    t0 = time.perf_counter()
    back = ict.ict_rig(ict_dir)
    seconds = time.perf_counter() - t0
    (cached,) = (tmp_path / "cache" / "rigs").glob("ict-*.npz")
    print(f"\nnative ICT rig: {cached.stat().st_size / 1e6:.1f} MB, cached load {seconds:.3f} s")
    assert calls == [ict_dir]  # imported once, then loaded from the cache
    assert first is imported and back is not imported
    assert back.fingerprint() == imported.fingerprint()
    for name in ("canonical", "identity_basis", "expression_basis", "triangles", "triangle_uvs", "triangle_parts",
                 "vertex_parts", "landmarks", "polygon_offsets", "polygon_vertices"):
        assert np.array_equal(getattr(back, name), getattr(imported, name)), name
    assert back.expression_names == imported.expression_names
    assert back.metadata["face_region"] == imported.metadata["face_region"]
    assert back.metadata["eyes"] == imported.metadata["eyes"]
    assert load_rig(cached).fingerprint() == imported.fingerprint()
