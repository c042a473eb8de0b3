"""Split a rig into one triangle mesh per rendered part (pure numpy; render/mitsuba.py builds them)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..rig.model import PART_NAMES, FaceRig
from .labels import NOT_RENDERED_PARTS


@dataclass
class PartMesh:
    """Index buffers of one part's Mitsuba mesh (vertices split where UVs differ)."""

    part: int
    key: str
    source: np.ndarray        # (n,) rig vertex index of each mesh vertex
    faces: np.ndarray         # (f, 3) local vertex indices
    triangles: np.ndarray     # (f,) rig triangle index of each face
    uvs: np.ndarray           # (n, 2)


def split_parts(rig: FaceRig, skip: np.ndarray | None = None) -> list[PartMesh]:
    """One PartMesh per rendered part present in the rig; ``skip`` (F,) bool leaves triangles out."""
    out = []
    for part, name in enumerate(PART_NAMES):
        if name in NOT_RENDERED_PARTS:
            continue
        tris = np.flatnonzero((rig.triangle_parts == part) & (True if skip is None else ~skip))
        if len(tris) == 0:
            continue
        corners = rig.triangles[tris].reshape(-1)
        uv = rig.triangle_uvs[tris].reshape(-1, 2)
        keys = np.stack([corners, np.round(uv[:, 0] * 2**20), np.round(uv[:, 1] * 2**20)], 1).astype(np.int64)
        uniq, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        out.append(PartMesh(part, f"part_{name}", uniq[:, 0].astype(np.int64), inverse.reshape(-1, 3).astype(np.uint32),
                            tris, uv[first].astype(np.float32)))
    return out
