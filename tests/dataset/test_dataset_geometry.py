"""Meshes and labels in one frame: geometry.npz's rig-space vertices, moved by its rig_to_world and
projected with the labels' K and extrinsics, land on the rendered silhouette (seg > 0); the PLY
meshes hold the same vertices in the rig's order."""

from __future__ import annotations

import json

import numpy as np
import trimesh
from scipy.ndimage import binary_dilation

from augment.dataset.layout import DatasetLayout
from augment.io.files import read_image
from augment.rig.resolve import resolve_rig


def _project(points: np.ndarray, K: np.ndarray, E: np.ndarray) -> np.ndarray:
    """(N, 3) world points → (N, 2) pixel coordinates (OpenCV, pixel centres at integer + 0.5)."""
    cam = points @ E[:3, :3].T + E[:3, 3]
    pix = cam @ K.T
    return pix[:, :2] / pix[:, 2:3]


def _on_silhouette(uv: np.ndarray, seg: np.ndarray) -> float:
    """Share of the in-image points whose pixel (or a neighbour: vertices on the outline) is face."""
    h, w = seg.shape
    ij = np.floor(uv).astype(int)
    inside = (ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h)
    assert inside.mean() > 0.5, "most of the head should be in the image"
    mask = binary_dilation(seg > 0, iterations=1)
    return float(mask[ij[inside, 1], ij[inside, 0]].mean())


def test_geometry_reprojects_onto_the_rendered_silhouette(tiny_dataset):
    rig = resolve_rig("builtin")
    for row in DatasetLayout(tiny_dataset).read_manifest():
        seq = tiny_dataset / f"seq_{int(row['id']):06d}"
        labels_json = json.loads((seq / "labels.json").read_text())
        with np.load(seq / "geometry.npz") as g, np.load(seq / "labels.npz") as lab:
            centre = g["rest_landmark_centre"]
            assert np.allclose(labels_json["rest_landmark_centre"], centre, atol=0)
            assert np.allclose(centre, g["rest"][rig.landmarks].astype(np.float64).mean(axis=0), atol=1e-9)
            for f in range(row["n_frames"]):
                v = g["vertices"][f].astype(np.float64)
                M = g["rig_to_world"][f]
                world = v @ M[:3, :3].T + M[:3, 3]
                # The 3D landmark labels are these vertices in the same world (float32 labels).
                assert np.abs(world[rig.landmarks] - lab["cam0.landmarks_3d_world"][f]).max() < 1e-5
                seg, _ = read_image(seq / "cam0" / f"seg_{f:05d}.png")
                K, E = lab["cam0.K"][f], lab["cam0.extrinsics"][f]
                assert _on_silhouette(_project(world, K, E), seg[..., 0]) > 0.99
                # Without the landmark centre (the frame mix-up this guards against), they miss.
                pose = g["head_pose"][f]
                naive = v @ pose[:3, :3].T + pose[:3, 3]
                assert _on_silhouette(_project(naive, K, E), seg[..., 0]) < 0.9


def test_dataset_ply_meshes_keep_the_rig_vertex_order(tiny_dataset):
    n_vertices = resolve_rig("builtin").n_vertices
    seq = tiny_dataset / "seq_000000"
    with np.load(seq / "geometry.npz") as g:
        vertices = g["vertices"]
    for f, v in enumerate(vertices):
        mesh = trimesh.load(seq / "meshes" / f"frame_{f:05d}.ply", process=False)
        assert isinstance(mesh, trimesh.Trimesh) and mesh.vertices.shape == (n_vertices, 3)
        np.testing.assert_array_equal(mesh.vertices, v)
