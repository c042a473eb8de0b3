"""A face rig as an OBJ: its vertices with the rig's original polygons, UVs and parts (``write_obj``),
and the per-polygon arrays that needs. The generic OBJ reader and mesh writers are ``io.mesh``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..io.mesh import fan_triangulate
from ..io.paths import atomic_path

if TYPE_CHECKING:
    from .model import FaceRig


def write_obj(path: Path | str, vertices: np.ndarray, rig: FaceRig, scale: float = 1.0) -> Path:
    """Write ``vertices`` (V, 3, metres) with ``rig``'s original polygons and UVs as an OBJ, atomically.

    ``scale`` multiplies positions (100 for centimetres). UVs are written per polygon corner from
    the rig's triangle UVs (fan triangles share the polygon's corners), de-duplicated. Each polygon's
    part is written as ``usemtl <part name>`` so :mod:`rig.objdir` reads the parts back.
    """
    from .model import PART_NAMES

    vertices = np.asarray(vertices, dtype=np.float64)
    if vertices.shape != rig.canonical.shape:
        raise InputError(f"write_obj {str(path)!r}: vertices must be {rig.canonical.shape}, got {vertices.shape}")
    corner_uv, polygon_part = polygon_corner_uvs(rig), polygon_parts(rig)  # (N, 2), (P,)
    uv_unique, uv_index = np.unique(corner_uv, axis=0, return_inverse=True)
    off = rig.polygon_offsets
    pv = rig.polygon_vertices.astype(np.int64) + 1
    pt = uv_index.reshape(-1).astype(np.int64) + 1
    tokens = np.char.add(np.char.add(pv.astype(bytes), b"/"), pt.astype(bytes)).tolist()
    face_lines = []
    for p in range(off.shape[0] - 1):
        if p == 0 or polygon_part[p] != polygon_part[p - 1]:
            face_lines.append(b"usemtl " + PART_NAMES[polygon_part[p]].encode())
        face_lines.append(b"f " + b" ".join(tokens[off[p]:off[p + 1]]))
    text = b"".join([b"# written by augment (rig %s)\n" % rig.name.encode(),
                     _format_rows(b"v", vertices * scale, b"%.9g"), _format_rows(b"vt", uv_unique, b"%.9g"),
                     b"\n".join(face_lines) + b"\n"])
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_bytes(text)
    return path


def polygon_parts(rig: FaceRig) -> np.ndarray:
    """(P,) part id per original polygon (that of its first fan triangle)."""
    _, tri_poly = fan_triangulate(rig.polygon_offsets, rig.polygon_vertices)
    first = np.searchsorted(tri_poly, np.arange(rig.polygon_offsets.shape[0] - 1))
    return rig.triangle_parts[first]


def _format_rows(tag: bytes, rows: np.ndarray, fmt: bytes) -> bytes:
    if rows.shape[0] == 0:
        return b""
    line_fmt = tag + b" " + b" ".join([fmt] * rows.shape[1]) + b"\n"
    return b"".join(line_fmt % tuple(r) for r in rows.tolist())


def polygon_corner_uvs(rig: FaceRig) -> np.ndarray:
    """(N, 2) UV per original polygon corner, recovered from the fan-split ``triangle_uvs``."""
    tri_corners, _ = fan_triangulate(rig.polygon_offsets, rig.polygon_vertices)
    if tri_corners.shape[0] != rig.triangles.shape[0]:
        raise InputError(f"rig {rig.name!r}: its triangles are not the fan split of its polygons")
    out = np.zeros((rig.polygon_vertices.shape[0], 2), dtype=np.float64)
    out[tri_corners.reshape(-1)] = rig.triangle_uvs.reshape(-1, 2)
    return out
