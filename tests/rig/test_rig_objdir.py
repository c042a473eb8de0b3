"""OBJ-folder importer, on a folder written from the real ICT rig (neutral + 5 shapes + 2 identities, in cm)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from augment.errors import InputError
from augment.rig.obj import write_obj
from augment.rig.objdir import import_objdir, material_part

SHAPES = ("jawOpen", "eyeBlink_L", "mouthSmile_R", "browInnerUp_L", "cheekPuff_R")


@pytest.fixture(scope="module")
def ict(ict_dir):
    from augment.rig.ict import ict_rig

    return ict_rig(ict_dir)


@pytest.fixture(scope="module")
def obj_folder(ict, tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("studio_rig")
    write_obj(folder / "neutral.obj", ict.canonical, ict, scale=100.0)
    for name in SHAPES:
        w = np.zeros(ict.n_expressions)
        w[ict.expression_index(name)] = 1.0
        write_obj(folder / f"{name}.obj", ict.evaluate(None, w), ict, scale=100.0)
    for k in range(2):
        a = np.zeros(ict.n_identity)
        a[k] = 1.0
        write_obj(folder / f"identity_{k:02d}.obj", ict.evaluate(a, None), ict, scale=100.0)
    (folder / "landmarks.json").write_text(json.dumps(ict.landmarks.tolist()))
    return folder


def test_import_matches_source_rig(ict, obj_folder):
    rig = import_objdir(obj_folder, units="cm", name="studio")
    assert rig.name == "studio" and rig.source_units == "cm"
    assert rig.expression_names == tuple(sorted(SHAPES))  # file stems, natural order
    assert rig.n_identity == 2
    assert np.abs(rig.canonical - ict.canonical).max() < 1e-6
    for name in SHAPES:
        got = rig.expression_basis[rig.expression_index(name)]
        want = ict.expression_basis[ict.expression_index(name)]
        assert np.abs(got - want).max() < 1e-6, name
    assert np.abs(rig.identity_basis - ict.identity_basis[:2]).max() < 1e-6
    assert np.array_equal(rig.triangles, ict.triangles)
    assert np.array_equal(rig.polygon_vertices, ict.polygon_vertices)
    assert np.abs(rig.triangle_uvs - ict.triangle_uvs).max() < 1e-6
    assert np.array_equal(rig.triangle_parts, ict.triangle_parts)  # parts travel as usemtl groups
    assert np.array_equal(rig.landmarks, ict.landmarks)


def test_cli_import_and_info(obj_folder, tmp_path, capsys):
    from augment.cli import main

    out = tmp_path / "studio.npz"
    assert main(["rig", "import", "objdir", str(obj_folder), "--units", "cm", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["rig", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["expressions"] == 5 and info["identity_modes"] == 2 and info["vertices"] == 26719
    assert info["landmarks"] == 68 and info["source_units"] == "cm"
    assert 200 < info["extent_mm"][1] < 450  # centimetres were converted to metres


def _copy(obj_folder: Path, dest: Path, names: list[str]) -> Path:
    dest.mkdir()
    for n in names:
        shutil.copy(obj_folder / n, dest / n)
    return dest


def test_errors_name_the_file(obj_folder, tmp_path):
    folder = _copy(obj_folder, tmp_path / "no_lm", ["neutral.obj", "jawOpen.obj"])
    with pytest.raises(InputError, match=r"no landmarks.*--landmarks"):
        import_objdir(folder)
    (folder / "landmarks.json").write_text(json.dumps(list(range(67))))
    with pytest.raises(InputError, match=r"landmarks\.json.*68 integers"):
        import_objdir(folder)
    (folder / "landmarks.json").write_text(json.dumps(list(range(68))))
    lines = (folder / "jawOpen.obj").read_bytes().split(b"\n")
    (folder / "jawOpen.obj").write_bytes(b"\n".join(line for i, line in enumerate(lines) if i != 5))  # drop a 'v'
    with pytest.raises(InputError, match=r"jawOpen\.obj: has 26718 vertices, expected 26719"):
        import_objdir(folder)
    faces = [i for i, line in enumerate(lines) if line.startswith(b"f ")]
    lines[faces[10]] = b"f 1/1 2/2 3/3"
    (folder / "jawOpen.obj").write_bytes(b"\n".join(lines))
    with pytest.raises(InputError, match=r"jawOpen\.obj: its 26384 polygons differ"):
        import_objdir(folder)
    with pytest.raises(InputError, match=r"no neutral mesh 'base\.obj'"):
        import_objdir(folder, neutral="base.obj")
    with pytest.raises(InputError, match=r"units"):
        import_objdir(folder, units="inch")


def test_positions_only_shape_is_accepted(obj_folder, tmp_path):
    folder = _copy(obj_folder, tmp_path / "vonly", ["neutral.obj", "landmarks.json"])
    lines = (obj_folder / "jawOpen.obj").read_bytes().split(b"\n")
    (folder / "jawOpen.obj").write_bytes(b"\n".join(line for line in lines if line.startswith(b"v ")))
    rig = import_objdir(folder, units="cm")
    assert rig.expression_names == ("jawOpen",)
    assert np.abs(rig.expression_basis[0]).max() > 0.01


def test_material_keywords():
    assert material_part("M_Teeth") == "teeth"
    assert material_part("M_IrisLeft") == "iris"
    assert material_part("LowerLip") == "lips"
    assert material_part("M_Face") == "skin"
    assert material_part("EyeLashes") == "eyelashes"
