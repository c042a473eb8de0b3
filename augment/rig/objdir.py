"""OBJ-folder importer for studios with their own rigs: a neutral OBJ plus one OBJ per blend shape.

Folder layout (all OBJs on the neutral's topology: same vertex count, same polygons when they have any)::

    neutral.obj            the neutral (mean) face; its polygons, UVs and ``usemtl`` groups are used
    jawOpen.obj, ...       one blend shape per file; the expression name is the file stem
    identity_00.obj, ...   optional identity modes: the face at +1 standard deviation of a N(0, 1) mode
    landmarks.json         optional: 68 vertex indices (iBUG order), or pass ``landmarks=``

Landmarks are required (there is no reliable automatic fallback on an unknown mesh): without them the
import fails with a message that says how to provide them. Parts come from ``usemtl`` names (see
``MATERIAL_KEYWORDS``); polygons without a recognised material are ``skin``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import mesh as objio
from .model import N_LANDMARKS, PART_ID, FaceRig

UNIT_TO_M = {"m": 1.0, "cm": 0.01, "mm": 0.001}
IDENTITY_PATTERN = re.compile(r"^identity[_-]?\d+$")
LANDMARKS_FILE = "landmarks.json"
# usemtl name keyword (lower case, first match wins) → part. "lip" before "skin"-like words on purpose.
MATERIAL_KEYWORDS: tuple[tuple[str, str], ...] = (
    ("pupil", "pupil"), ("iris", "iris"), ("sclera", "sclera"), ("eyeball", "sclera"),
    ("lash", "eyelashes"), ("teeth", "teeth"), ("tooth", "teeth"), ("gum", "gums_tongue"),
    ("tongue", "gums_tongue"), ("mouth", "mouth_interior"), ("lip", "lips"),
    ("lacrimal", "eye_overlay"), ("occlusion", "eye_overlay"), ("tear", "eye_overlay"),
    ("overlay", "eye_overlay"), ("other", "other"),
)


def _natural_key(path: Path) -> tuple:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.stem))


def material_part(name: str) -> str:
    """Part for a ``usemtl`` name by keyword (``M_Teeth`` → teeth); anything else is skin."""
    low = name.lower()
    return next((part for key, part in MATERIAL_KEYWORDS if key in low), "skin")


def read_landmarks(path: Path, n_vertices: int) -> np.ndarray:
    """(68,) int32 vertex indices from a JSON list (or ``{"landmarks": [...]}``); errors name the file."""
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"landmarks file {str(path)!r}: expected a JSON list of {N_LANDMARKS} vertex indices ({exc})") from exc
    if isinstance(data, dict):
        data = data.get("landmarks")
    ints = isinstance(data, list) and all(isinstance(i, int) and not isinstance(i, bool) for i in data)
    if not ints or len(data) != N_LANDMARKS:
        raise InputError(f"landmarks file {str(path)!r}: expected a JSON list of {N_LANDMARKS} integers")
    idx = np.asarray(data, dtype=np.int64)
    if idx.min() < 0 or idx.max() >= n_vertices:
        raise InputError(f"landmarks file {str(path)!r}: indices must be in [0, {n_vertices - 1}], "
                         f"got {int(idx.min())}..{int(idx.max())}")
    return idx.astype(np.int32)


def triangulated(mesh: objio.ObjMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """Fan triangles (F, 3), their UVs (F, 3, 2; zeros when the OBJ has none), parts (F,) from the
    ``usemtl`` names, vertex parts (V,; lowest part id of the triangles around, unused → other), has-UVs."""
    tri_corners, tri_poly = objio.fan_triangulate(mesh.polygon_offsets, mesh.polygon_vertices)
    triangles = mesh.polygon_vertices[tri_corners].astype(np.int32)
    has_uv = mesh.uvs.shape[0] > 0 and bool((mesh.polygon_uvs >= 0).all())
    triangle_uvs = (mesh.uvs[mesh.polygon_uvs[tri_corners]] if has_uv
                    else np.zeros((*triangles.shape, 2))).astype(np.float32)
    part_of_group = np.array([PART_ID[material_part(g)] for g in mesh.groups], dtype=np.uint8)
    triangle_parts = part_of_group[mesh.polygon_groups[tri_poly]]
    vertex_parts = np.full(mesh.vertices.shape[0], PART_ID["other"], dtype=np.uint8)
    np.minimum.at(vertex_parts, triangles.reshape(-1), np.repeat(triangle_parts, 3))
    return triangles, triangle_uvs, triangle_parts, vertex_parts, has_uv


def _shape_files(folder: Path, neutral: str) -> tuple[list[Path], list[Path]]:
    objs = sorted((p for p in folder.iterdir() if p.suffix.lower() == ".obj" and p.name != neutral), key=_natural_key)
    identities = [p for p in objs if IDENTITY_PATTERN.match(p.stem)]
    shapes = [p for p in objs if not IDENTITY_PATTERN.match(p.stem)]
    return shapes, identities


def import_objdir(folder: Path | str, neutral: str = "neutral.obj", units: str = "m",
                  landmarks: Path | str | None = None, name: str | None = None) -> FaceRig:
    """Import a neutral OBJ plus blend-shape OBJs (and optional ``identity_*.obj``) into a ``FaceRig``."""
    folder = Path(folder).expanduser()
    if not folder.is_dir():
        raise InputError(f"OBJ folder {str(folder)!r} does not exist or is not a folder")
    if units not in UNIT_TO_M:
        raise InputError(f"units: expected one of {sorted(UNIT_TO_M)}, got {units!r}")
    neutral_path = folder / neutral
    if not neutral_path.is_file():
        raise InputError(f"OBJ folder {str(folder)!r}: no neutral mesh {neutral!r} (set --neutral)")
    neutral_data = neutral_path.read_bytes()
    mesh = objio.parse_obj(neutral_data, str(neutral_path))
    if mesh.n_polygons == 0:
        raise InputError(f"{neutral_path}: the neutral mesh has no faces ('f' lines)")
    shapes, identities = _shape_files(folder, neutral)
    if not shapes:
        raise InputError(f"OBJ folder {str(folder)!r}: no blend-shape OBJs besides {neutral!r}")
    lm_path = Path(landmarks).expanduser() if landmarks is not None else folder / LANDMARKS_FILE
    if not lm_path.is_file():
        raise InputError(f"no landmarks for {str(folder)!r}: {str(lm_path)!r} does not exist; pass --landmarks "
                         f"FILE (a JSON list of {N_LANDMARKS} vertex indices, iBUG order) or put {LANDMARKS_FILE} "
                         f"in the folder")
    lm = read_landmarks(lm_path, mesh.vertices.shape[0])
    faces = objio.face_section(neutral_data)
    scale = UNIT_TO_M[units]

    def deltas(paths: list[Path]) -> np.ndarray:  # (n, V, 3) metres, float32
        out = np.empty((len(paths), *mesh.vertices.shape), dtype=np.float32)
        for i, p in enumerate(paths):
            out[i] = (objio.check_same_topology(p.read_bytes(), str(p), mesh, faces) - mesh.vertices) * scale
        return out

    expression = deltas(shapes)
    identity = deltas(identities)
    triangles, triangle_uvs, triangle_parts, vertex_parts, has_uv = triangulated(mesh)
    return FaceRig(
        name=name or folder.name,
        canonical=(mesh.vertices * scale).astype(np.float32),
        identity_basis=identity,
        expression_basis=expression,
        expression_names=tuple(p.stem for p in shapes),
        triangles=triangles,
        triangle_uvs=triangle_uvs,
        triangle_parts=triangle_parts,
        vertex_parts=vertex_parts,
        landmarks=lm,
        polygon_offsets=mesh.polygon_offsets.astype(np.int32),
        polygon_vertices=mesh.polygon_vertices.astype(np.int32),
        source_units=units,
        metadata={
            "source": str(folder),
            "importer": "augment.rig.objdir",
            "neutral": neutral,
            "landmarks_file": str(lm_path),
            "has_uvs": has_uv,
            "identity_files": [p.name for p in identities],
            "materials": {g: material_part(g) for g in mesh.groups},
        },
    )
