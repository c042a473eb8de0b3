"""The face rig: a linear morphable model with identity modes and named expression blend shapes.

Frames and units
----------------
Rig space is right-handed, metres: +x to the subject's left, +y up, +z out of the face (the face looks
down +z). A posed mesh is

    vertices = canonical + sum_k a_k * identity_basis[k] + sum_j e_j * expression_basis[j]

with identity weights ``a ~ N(0, I)`` (the prior) and expression weights ``e`` usually in [0, 1].
Expression deltas are stored relative to the canonical (mean) face and added to any identity.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import portable
from ..errors import InputError
from .compat import fingerprint

# Part labels shared by every rig (index = part id). Segmentation classes are part id + 1, with
# 0 for background; ``pupil`` and ``iris`` share one segmentation class (see render.labels).
PART_NAMES: tuple[str, ...] = (
    "skin",            # 0 face, head, neck, ears, eye sockets
    "lips",            # 1 red of the lips
    "sclera",          # 2 white of the eye
    "iris",            # 3 coloured iris
    "pupil",           # 4 pupil (ICT paints it into the iris texture; built-in has geometry)
    "teeth",           # 5
    "gums_tongue",     # 6
    "mouth_interior",  # 7 mouth socket / oral cavity walls
    "eyelashes",       # 8
    "eye_overlay",     # 9 lacrimal fluid, eye blend and occlusion shells (transparent in renders)
    "other",           # 10 anything else
)
PART_ID: dict[str, int] = {n: i for i, n in enumerate(PART_NAMES)}

N_LANDMARKS = 68  # iBUG / Multi-PIE 68-point markup


@dataclass(frozen=True, eq=False)
class FaceRig:
    """A face rig held in memory. Arrays are float32 metres / int32 indices; shapes as noted."""

    name: str
    """Short name, e.g. ``builtin`` or ``ict``."""
    canonical: np.ndarray
    """(V, 3) mean (neutral) face in metres."""
    identity_basis: np.ndarray
    """(K, V, 3) identity modes: offset per unit of a N(0, 1) weight."""
    expression_basis: np.ndarray
    """(E, V, 3) expression deltas for weight 1, relative to the canonical face."""
    expression_names: tuple[str, ...]
    """(E,) camelCase ARKit-style names with ``_L``/``_R`` sides."""
    triangles: np.ndarray
    """(F, 3) int32 vertex indices, polygons fan-split, counter-clockwise seen from outside."""
    triangle_uvs: np.ndarray
    """(F, 3, 2) float32 per-corner UVs of ``triangles``."""
    triangle_parts: np.ndarray
    """(F,) uint8 part id (``PART_NAMES``) per triangle."""
    vertex_parts: np.ndarray
    """(V,) uint8 part id per vertex."""
    landmarks: np.ndarray
    """(68,) int32 vertex indices of the iBUG 68 landmarks."""
    polygon_offsets: np.ndarray
    """(P + 1,) int32: polygon p has corners ``polygon_vertices[offsets[p]:offsets[p + 1]]`` (for export)."""
    polygon_vertices: np.ndarray
    """(N,) int32 vertex indices of the original polygons."""
    source_units: str = "m"
    """Units of the data the rig was imported from (``cm`` for ICT); the rig itself is in metres."""
    metadata: dict[str, Any] = field(default_factory=dict)
    """Free-form provenance: source path, licence, importer version."""

    def __post_init__(self) -> None:
        validate_rig(self)

    # ---- sizes -------------------------------------------------------------------------------
    @property
    def n_vertices(self) -> int:
        return int(self.canonical.shape[0])

    @property
    def n_identity(self) -> int:
        return int(self.identity_basis.shape[0])

    @property
    def n_expressions(self) -> int:
        return int(self.expression_basis.shape[0])

    def expression_index(self, name: str) -> int:
        try:
            return self.expression_names.index(name)
        except ValueError:
            raise InputError(f"rig {self.name!r} has no expression {name!r}; it has {list(self.expression_names)}") from None

    def part_vertices(self, *parts: str) -> np.ndarray:
        """(n,) int indices of the vertices whose part is one of ``parts``."""
        ids = [PART_ID[p] for p in parts]
        return np.flatnonzero(np.isin(self.vertex_parts, ids))

    def face_region(self) -> np.ndarray:
        """(n,) vertex indices of the face region used for error metrics (skin, lips, eyelid area)."""
        region = self.metadata.get("face_region")
        if region is not None:
            return np.asarray(region, dtype=np.int64)
        return self.part_vertices("skin", "lips")

    def fingerprint(self) -> str:
        """Content hash of the geometry and names (see ``rig.compat.fingerprint``)."""
        return fingerprint(self)

    # ---- evaluation --------------------------------------------------------------------------
    def evaluate(self, identity_weights: np.ndarray | None, expression_weights: np.ndarray | None) -> np.ndarray:
        """Numpy evaluation; see :func:`evaluate_numpy`."""
        return evaluate_numpy(self, identity_weights, expression_weights)


def validate_rig(rig: FaceRig) -> None:
    """Raise ``InputError`` naming the first field whose shape or range is inconsistent."""
    v = rig.canonical.shape[0] if rig.canonical.ndim == 2 else -1

    def need(cond: bool, what: str) -> None:
        if not cond:
            raise InputError(f"rig {rig.name!r}: {what}")

    need(rig.canonical.ndim == 2 and rig.canonical.shape[1] == 3, f"canonical must be (V, 3), got {rig.canonical.shape}")
    need(rig.identity_basis.ndim == 3 and rig.identity_basis.shape[1:] == (v, 3),
         f"identity_basis must be (K, {v}, 3), got {rig.identity_basis.shape}")
    need(rig.expression_basis.ndim == 3 and rig.expression_basis.shape[1:] == (v, 3),
         f"expression_basis must be (E, {v}, 3), got {rig.expression_basis.shape}")
    need(len(rig.expression_names) == rig.expression_basis.shape[0],
         f"{len(rig.expression_names)} expression names for {rig.expression_basis.shape[0]} shapes")
    need(len(set(rig.expression_names)) == len(rig.expression_names), "expression names are not unique")
    need(rig.triangles.ndim == 2 and rig.triangles.shape[1] == 3, f"triangles must be (F, 3), got {rig.triangles.shape}")
    f = rig.triangles.shape[0]
    need(f == 0 or (rig.triangles.min() >= 0 and rig.triangles.max() < v), "triangle index out of range")
    need(rig.triangle_uvs.shape == (f, 3, 2), f"triangle_uvs must be ({f}, 3, 2), got {rig.triangle_uvs.shape}")
    need(rig.triangle_parts.shape == (f,), f"triangle_parts must be ({f},), got {rig.triangle_parts.shape}")
    need(rig.vertex_parts.shape == (v,), f"vertex_parts must be ({v},), got {rig.vertex_parts.shape}")
    need(int(rig.triangle_parts.max(initial=0)) < len(PART_NAMES) and int(rig.vertex_parts.max(initial=0)) < len(PART_NAMES),
         "part id out of range")
    need(rig.landmarks.shape == (N_LANDMARKS,), f"landmarks must be ({N_LANDMARKS},), got {rig.landmarks.shape}")
    need(rig.landmarks.min() >= 0 and rig.landmarks.max() < v, "landmark index out of range")
    need(rig.polygon_offsets.ndim == 1 and rig.polygon_offsets[0] == 0
         and rig.polygon_offsets[-1] == rig.polygon_vertices.shape[0], "polygon_offsets do not match polygon_vertices")
    for name in ("canonical", "identity_basis", "expression_basis", "triangle_uvs"):
        need(bool(np.isfinite(getattr(rig, name)).all()), f"{name} has NaN or infinite values")


def _check_weights(w: Any, n: int, what: str) -> None:
    if w.shape[-1] != n:
        raise InputError(f"{what} weights have {w.shape[-1]} channels, the rig has {n}")


def evaluate_numpy(rig: FaceRig, identity_weights: np.ndarray | None,
                   expression_weights: np.ndarray | None) -> np.ndarray:
    """Posed vertices in metres.

    identity_weights: (..., K) or None (the mean face); expression_weights: (..., E) or None (neutral).
    Leading dims broadcast, so (B, 1, K) identities with (B, T, E) expressions give (B, T, V, 3).
    Returns float32 (..., V, 3).
    """
    shape: tuple[int, ...] = ()
    out_terms = []
    if identity_weights is not None:
        a = np.asarray(identity_weights, dtype=np.float32)
        _check_weights(a, rig.n_identity, "identity")
        out_terms.append((a, rig.identity_basis))
        shape = np.broadcast_shapes(shape, a.shape[:-1])
    if expression_weights is not None:
        e = np.asarray(expression_weights, dtype=np.float32)
        _check_weights(e, rig.n_expressions, "expression")
        out_terms.append((e, rig.expression_basis))
        shape = np.broadcast_shapes(shape, e.shape[:-1])
    out = np.broadcast_to(rig.canonical, shape + rig.canonical.shape).astype(np.float32, copy=True)
    for w, basis in out_terms:
        out += portable.lincomb(w, basis)  # fixed summation order: the same bits on every CPU
    return out
