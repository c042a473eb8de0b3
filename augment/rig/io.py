"""Native rig format: one compressed ``.npz`` of plain arrays (no pickle) plus a content fingerprint."""

from __future__ import annotations

from pathlib import Path


from ..errors import InputError
from ..io.npz import read_typed_npz, write_typed_npz
from .compat import fingerprint
from .model import FaceRig

FORMAT_VERSION = 1
_ARRAYS = ("canonical", "identity_basis", "expression_basis", "triangles", "triangle_uvs", "triangle_parts",
           "vertex_parts", "landmarks", "polygon_offsets", "polygon_vertices")


def save_rig(rig: FaceRig, path: Path | str) -> Path:
    """Write ``rig`` to ``path`` (``.npz``) atomically; returns the path."""
    header = {
        "format": "augment-rig",
        "version": FORMAT_VERSION,
        "name": rig.name,
        "expression_names": list(rig.expression_names),
        "source_units": rig.source_units,
        "metadata": rig.metadata,
        "fingerprint": fingerprint(rig),
    }
    return write_typed_npz(path, header, {k: getattr(rig, k) for k in _ARRAYS}, "rig file")


def load_rig(path: Path | str) -> FaceRig:
    """Read a rig written by ``save_rig``; errors name the file and what is wrong."""
    header, data = read_typed_npz(path, "augment-rig", FORMAT_VERSION, "rig file")
    missing = [k for k in _ARRAYS if k not in data]
    if missing:
        raise InputError(f"rig file {str(path)!r} lacks arrays {missing}")
    rig = FaceRig(
        name=header["name"],
        expression_names=tuple(header["expression_names"]),
        source_units=header.get("source_units", "m"),
        metadata=header.get("metadata", {}),
        **{k: data[k] for k in _ARRAYS},
    )
    if fingerprint(rig) != header.get("fingerprint"):
        raise InputError(f"rig file {str(path)!r}: content does not match its fingerprint (corrupt or edited)")
    return rig
