"""Meshes that go with the head (glasses, headwear, masks, props, later clothing) as plain data.

An ``AttachedMesh`` is a triangle mesh with a material, a segmentation class and a rule for how it
follows the head per frame; ``render/mitsuba.py`` turns each one into a Mitsuba mesh once per
sequence and per frame only uploads its new vertex positions (no recompiles).

Follow modes
------------
``rigid``   vertices are in the rig's head frame (rig space, metres); per frame they take the rig's
            path to the world: minus the face anchor, then the rigid head pose.
``skinned`` each vertex rides on a rig triangle: the barycentric point of the frame's posed
            triangle plus ``offset`` in that triangle's own frame (``triangle_frames``), so the mesh
            stretches and turns with the skin beneath (masks, clothing). ``vertices`` holds the rest
            positions (rig space) the binding reproduces on the rest mesh. With ``skin_world_weight``
            a vertex is instead the blend (1 - w) * skinned + w * its rest place in the world (rest
            minus the face anchor), so a neck can run from the head (w = 0) into a still torso (w = 1).
``world``   vertices are in the world frame (face centre at the origin) and never move (a prop
            between camera and face).

All arithmetic here is elementwise (no BLAS, no SIMD reductions), so it gives the same bits on every
machine and thread count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import portable
from ..errors import InputError

FOLLOW_MODES = ("rigid", "skinned", "world")
MATERIAL_KINDS = ("principled", "thin_glass")


@dataclass(frozen=True)
class AttachedMaterial:
    """Surface of an attached mesh (linear RGB)."""

    kind: str = "principled"
    """principled (plastic, metal, fabric) or thin_glass (a thin dielectric sheet: lenses)."""
    color: tuple[float, float, float] = (0.5, 0.5, 0.5)
    """principled: base colour; thin_glass: transmittance per channel (1 = clear, small = dark tint)."""
    roughness: float = 0.5
    """principled roughness (0 mirror-like, 1 matte)."""
    metallic: float = 0.0
    """principled metallic weight (0 dielectric, 1 metal)."""
    specular: float = 0.5
    """principled specular (F0 scale)."""
    sheen: float = 0.0
    """principled sheen (fabric's grazing-angle glow)."""
    ior: float = 1.5
    """thin_glass: index of refraction of the sheet."""

    def __post_init__(self) -> None:
        if self.kind not in MATERIAL_KINDS:
            raise InputError(f"attached material kind {self.kind!r}: expected one of {MATERIAL_KINDS}")
        if len(self.color) != 3 or not all(0.0 <= c <= 1.0 for c in self.color):
            raise InputError(f"attached material color must be 3 values in [0, 1], got {self.color}")
        for name in ("roughness", "metallic", "specular", "sheen"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise InputError(f"attached material {name} must be in [0, 1], got {getattr(self, name)}")
        if not 1.0 <= self.ior <= 3.0:
            raise InputError(f"attached material ior must be in [1, 3], got {self.ior}")


@dataclass(frozen=True, eq=False)
class AttachedMesh:
    """One mesh that goes with the head (compared by identity: it holds arrays)."""

    name: str
    """Short name (``glasses_frame``, ``cap`` ...): the Mitsuba key and the meta record."""
    vertices: np.ndarray
    """(n, 3) float64 metres: rig space (rigid, skinned: the rest positions) or world (world)."""
    faces: np.ndarray
    """(f, 3) uint32 vertex indices, counter-clockwise seen from outside."""
    material: AttachedMaterial
    """Its surface."""
    seg_class: int
    """Segmentation class of its pixels (``render.labels.CLASS_NAMES``)."""
    follow: str = "rigid"
    """How it follows the head: rigid, skinned or world (module docstring)."""
    uvs: np.ndarray | None = None
    """(n, 2) float32 texture coordinates, or None."""
    hides_points: bool = True
    """Whether it hides landmarks behind it (False: clear lenses, which the eye is seen through)."""
    skin_triangle: np.ndarray | None = None
    """skinned: (n,) int64 rig triangle each vertex rides on."""
    skin_barycentric: np.ndarray | None = None
    """skinned: (n, 3) float64 barycentric weights on that triangle."""
    skin_offset: np.ndarray | None = None
    """skinned: (n, 3) float64 metres in the triangle's frame (edge, in-plane normal to it, face normal)."""
    skin_world_weight: np.ndarray | None = None
    """skinned: (n,) float64 in [0, 1], how much each vertex stays at its rest place in the world
    instead of riding the skin (None: 0 everywhere)."""
    texture: np.ndarray | None = None
    """(H, W, 3) float32 linear-RGB albedo over ``uvs`` (row 0 at v = 0) replacing ``material.color``, or None."""

    def __post_init__(self) -> None:
        n = len(self.vertices)
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 3 or n == 0:
            raise InputError(f"attached mesh {self.name!r}: vertices must be (n, 3), got {self.vertices.shape}")
        if self.faces.ndim != 2 or self.faces.shape[1] != 3 or self.faces.dtype != np.uint32 or len(self.faces) == 0:
            raise InputError(f"attached mesh {self.name!r}: faces must be (f, 3) uint32, got "
                             f"{self.faces.shape} {self.faces.dtype}")
        if int(self.faces.max()) >= n:
            raise InputError(f"attached mesh {self.name!r}: a face indexes vertex {int(self.faces.max())} of {n}")
        if self.follow not in FOLLOW_MODES:
            raise InputError(f"attached mesh {self.name!r}: follow {self.follow!r}, expected one of {FOLLOW_MODES}")
        if not 0 <= self.seg_class <= 255:
            raise InputError(f"attached mesh {self.name!r}: seg_class must be in [0, 255], got {self.seg_class}")
        if self.uvs is not None and self.uvs.shape != (n, 2):
            raise InputError(f"attached mesh {self.name!r}: uvs must be ({n}, 2), got {self.uvs.shape}")
        if self.follow == "skinned":
            shapes = [getattr(self, k) is not None and getattr(self, k).shape for k in
                      ("skin_triangle", "skin_barycentric", "skin_offset")]
            if shapes != [(n,), (n, 3), (n, 3)]:
                raise InputError(f"attached mesh {self.name!r}: skinned needs skin_triangle (n,), skin_barycentric "
                                 f"(n, 3) and skin_offset (n, 3) for n = {n}, got {shapes}")
        w = self.skin_world_weight
        if w is not None and (self.follow != "skinned" or w.shape != (n,) or not ((w >= 0) & (w <= 1)).all()):
            raise InputError(f"attached mesh {self.name!r}: skin_world_weight must be ({n},) in [0, 1] on a skinned mesh")
        t = self.texture
        if t is not None and (self.uvs is None or t.ndim != 3 or t.shape[2] != 3 or t.dtype != np.float32):
            raise InputError(f"attached mesh {self.name!r}: texture must be (H, W, 3) float32 with uvs, got "
                             f"{t.shape} {t.dtype}")


def unit_rows(v: np.ndarray) -> np.ndarray:
    """(n, 3) rows scaled to unit length (zero rows stay zero), elementwise."""
    length = np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2])
    return v / np.where(length < 1e-20, 1.0, length)[:, None]


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, 3) row-wise cross products, elementwise."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def triangle_frames(vertices: np.ndarray, triangles: np.ndarray, tri: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Corners and orthonormal frames of triangles ``tri`` (n,) of a mesh ((V, 3), (F, 3)):
    ((n, 3, 3) corners, (n, 3) first-edge direction, (n, 3) in-plane perpendicular, (n, 3) unit normal)."""
    corners = np.asarray(vertices, np.float64)[np.asarray(triangles)[tri]]
    e1 = unit_rows(corners[:, 1] - corners[:, 0])
    normal = unit_rows(cross_rows(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]))
    return corners, e1, cross_rows(normal, e1), normal


def skin_points(vertices: np.ndarray, triangles: np.ndarray, tri: np.ndarray, bary: np.ndarray,
                offset: np.ndarray) -> np.ndarray:
    """(n, 3) positions of skinned points on the posed mesh ``vertices`` (V, 3) / ``triangles`` (F, 3)."""
    c, e1, e2, nrm = triangle_frames(vertices, triangles, tri)
    p = bary[:, 0:1] * c[:, 0] + bary[:, 1:2] * c[:, 1] + bary[:, 2:3] * c[:, 2]
    return p + offset[:, 0:1] * e1 + offset[:, 1:2] * e2 + offset[:, 2:3] * nrm


def bind_points(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, tri: np.ndarray,
                bary: np.ndarray) -> np.ndarray:
    """(n, 3) offsets that put ``skin_points`` exactly at ``points`` (n, 3) on the mesh it was bound on."""
    c, e1, e2, nrm = triangle_frames(vertices, triangles, tri)
    d = points - (bary[:, 0:1] * c[:, 0] + bary[:, 1:2] * c[:, 1] + bary[:, 2:3] * c[:, 2])
    return np.stack([d[:, 0] * e[:, 0] + d[:, 1] * e[:, 1] + d[:, 2] * e[:, 2] for e in (e1, e2, nrm)], axis=1)


def attached_world(att: AttachedMesh, anchor: np.ndarray, world: np.ndarray, triangles: np.ndarray,
                   head_pose: np.ndarray | None) -> np.ndarray:
    """(n, 3) world vertices of ``att`` in a frame whose posed rig vertices are ``world`` (V, 3) with
    triangles (F, 3); ``anchor`` (3,) is the rig-space face centre, ``head_pose`` (4, 4) or None."""
    if att.follow == "world":
        return np.asarray(att.vertices, np.float64)
    if att.follow == "skinned":
        p = skin_points(world, triangles, att.skin_triangle, att.skin_barycentric, att.skin_offset)
        if att.skin_world_weight is None:
            return p
        w = att.skin_world_weight[:, None]
        return (1.0 - w) * p + w * (np.asarray(att.vertices, np.float64) - anchor)
    v = np.asarray(att.vertices, np.float64) - anchor
    if head_pose is not None:
        v = portable.matmul(v, np.asarray(head_pose)[:3, :3].T) + np.asarray(head_pose)[:3, 3]
    return v
