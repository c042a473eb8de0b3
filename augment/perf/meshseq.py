"""Reading mesh sequences for ``augment fit``: a folder of per-frame OBJ/PLY files or one ``.npz``."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.mesh import fan_triangulate, read_obj

UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001}
MESH_SUFFIXES = (".obj", ".ply")


def read_obj_frame(path: Path, with_triangles: bool) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) float64 positions (extra per-vertex values such as colours ignored) and, with
    ``with_triangles``, the (F, 3) int32 triangles (polygons fan-split), of one OBJ frame."""
    mesh = read_obj(path)
    if mesh.vertices.shape[0] == 0:
        raise InputError(f"{path}: no vertices ('v x y z' lines); expected an OBJ mesh")
    if not with_triangles:
        return mesh.vertices, np.zeros((0, 3), np.int32)
    corners, _ = fan_triangulate(mesh.polygon_offsets, mesh.polygon_vertices)
    return mesh.vertices, mesh.polygon_vertices[corners].astype(np.int32).reshape(-1, 3)


def _read_ply(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    try:
        mesh = trimesh.load(path, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many kinds of errors for bad files
        raise InputError(f"{path}: not a readable PLY mesh ({exc})") from exc
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int32)


def mesh_files(folder: Path) -> list[Path]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    if not files:
        raise InputError(f"{folder}: no .obj or .ply files (one mesh per frame, sorted by name)")
    return files


def read_mesh_sequence(source: Path | str, units: str = "m", with_triangles: bool = False
                       ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """(T, V, 3) float32 metres from a folder of per-frame meshes or an ``.npz`` with ``vertices``.

    Every frame must have the same vertex count (same topology). With ``with_triangles`` also the
    (F, 3) triangles of the first mesh (empty for an ``.npz`` without a ``triangles`` array).
    """
    source = Path(source)
    if units not in UNIT_SCALE:
        raise InputError(f"units {units!r}: expected one of {list(UNIT_SCALE)}")
    triangles = np.zeros((0, 3), np.int32)
    if source.is_dir():
        frames = []
        for i, f in enumerate(mesh_files(source)):
            if f.suffix.lower() == ".obj":
                verts, faces = read_obj_frame(f, with_triangles and i == 0)
                if i == 0:
                    triangles = faces
            else:
                verts, faces = _read_ply(f)
                if i == 0:
                    triangles = faces
            if frames and verts.shape != frames[0].shape:
                raise InputError(f"{f}: has {verts.shape[0]} vertices, the first frame has {frames[0].shape[0]}")
            frames.append(verts)
        vertices = np.stack(frames)
    elif source.suffix == ".npz" and source.is_file():
        try:
            with np.load(source, allow_pickle=False) as z:
                if "vertices" not in z.files:
                    raise InputError(f"{source}: no 'vertices' array (T, V, 3); has {z.files}")
                vertices = np.asarray(z["vertices"], dtype=np.float64)
                if "triangles" in z.files:
                    triangles = np.asarray(z["triangles"], dtype=np.int32)
        except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
            raise InputError(f"{source}: not a readable .npz ({exc})") from exc
        if vertices.ndim != 3 or vertices.shape[2] != 3:
            raise InputError(f"{source}: 'vertices' must be (T, V, 3), got {vertices.shape}")
    else:
        raise InputError(f"{source}: expected a folder of .obj/.ply meshes or an .npz with 'vertices'")
    if not np.isfinite(vertices).all():
        raise InputError(f"{source}: vertex positions have NaN or infinite values")
    vertices = (vertices * UNIT_SCALE[units]).astype(np.float32)
    return (vertices, triangles) if with_triangles else vertices
