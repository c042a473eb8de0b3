"""Per-frame meshes written by `augment animate` (OBJ and PLY) load in trimesh with the rig's vertex
count and order, so vertex i of every file is vertex i of the rig (the dataset's PLY meshes are
tested in tests/dataset/test_dataset_geometry.py)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from augment.cli import main
from edit_support import tiny_checkpoint


def _load(path) -> trimesh.Trimesh:
    mesh = trimesh.load(path, process=False)
    assert isinstance(mesh, trimesh.Trimesh), f"{path.name} loads as a {type(mesh).__name__}, not one mesh"
    return mesh


@pytest.fixture(scope="module")
def ckpt(perf_dir):
    return tiny_checkpoint(perf_dir)


@pytest.mark.parametrize("fmt", ["obj", "ply"])
def test_animate_meshes_keep_the_rig_vertex_order(ckpt, tmp_path, fmt):
    folder, rig = ckpt
    assert main(["animate", "sample", "--checkpoint", str(folder), "--count", "1", "--seconds", "0.2", "--fps", "10",
                 "--seed", "4", "--mesh-format", fmt, "--out", str(tmp_path)]) == 0
    seq = tmp_path / "sample_000"
    with np.load(seq / "sequence.npz") as z:
        vertices = z["vertices"]
    files = sorted((seq / "meshes").glob(f"*.{fmt}"))
    assert len(files) == len(vertices) >= 2
    for path, v in zip(files, vertices):
        mesh = _load(path)
        assert mesh.vertices.shape == (rig.n_vertices, 3)
        np.testing.assert_allclose(mesh.vertices, v, atol=1e-6)
        # Same surface: every rig triangle is a face of the file (OBJ quads are split by the reader).
        assert len(mesh.faces) == len(rig.triangles)
        assert {tuple(sorted(f)) for f in mesh.faces.tolist()} == {tuple(sorted(f)) for f in rig.triangles.tolist()}
    if fmt == "obj":
        text = files[0].read_text()
        assert "g skin" in text and "usemtl" not in text and "\nvt " not in text
