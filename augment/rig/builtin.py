"""The built-in head, ``builtin``: a procedural face rig made entirely by this package's own code.

No downloaded or copied data and no randomness. The rig that every command uses is the data file
``augment/assets/builtin_rig.npz``, made once by :func:`generate_builtin_rig` (``python
scripts/make_builtin_rig.py``): the generator's floating-point work (trigonometry, nearest-neighbour
searches, BLAS products) differs in the last bits between CPUs, numpy builds and thread counts, and
a shipped file is the same rig, with the same fingerprint, everywhere. ``tests/rig`` regenerate it
and check the result against the file within ``REGENERATE_TOL_M``.
Anatomy, in rig space (metres, +y up, +z out of the face, origin near the head centre): head 0.23 m
from crown to chin and 0.15 m wide; eyeballs with iris and pupil behind eyelids that close; a nose;
lips round a mouth slit that opens onto a cavity with teeth, gums and a tongue; ears; a neck.

Pieces: ``builtin_skin`` (grid and eyelid warp), ``builtin_face`` (the skin surface),
``builtin_parts`` (eyes, teeth, cavity …), ``builtin_mesh`` (assembly), ``builtin_shapes``
(expressions and identity modes). This module turns them into a :class:`FaceRig`.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from .builtin_face import EYE_Y, lip_borders
from .builtin_mesh import HeadMesh, build_head
from .builtin_shapes import BROW_Y, Fields, identity_fields, left_expressions
from .builtin_skin import MOUTH_HALF_WIDTH, MOUTH_Y
from .io import load_rig
from .model import FaceRig
from .names import ARKIT_SHAPES

SOURCE = "augment builtin"
VERSION = 1
MIRROR = np.array([-1.0, 1.0, 1.0])
SHIPPED = Path(__file__).resolve().parents[1] / "assets" / "builtin_rig.npz"
REGENERATE_TOL_M = 1e-6
"""How far a regenerated head may be from the shipped file, per coordinate (last-bit CPU differences)."""
GRID_M = 1e-7
"""The generator rounds geometry to 0.1 µm. The shipped checkpoint's output space is a fixed
combination of these exact values (``motion.space.rig_span_basis``); it is ill-conditioned, so
even 50 nm of noise on the modes breaks its orthonormality."""


def _quantise(a: np.ndarray) -> np.ndarray:
    """float32 copy of ``a`` (metres) rounded to the ``GRID_M`` lattice."""
    return (np.round(np.asarray(a, np.float64) / GRID_M) * GRID_M).astype(np.float32)


def mirror_map(vertices: np.ndarray, tol: float = 1e-7) -> np.ndarray:
    """(V,) index of each vertex's mirror image across x = 0; the head is built exactly symmetric."""
    dist, idx = cKDTree(vertices).query(vertices * MIRROR)
    if dist.max() > tol or not np.array_equal(idx[idx], np.arange(len(idx))):
        raise RuntimeError(f"builtin head is not mirror-symmetric (worst {dist.max():.2e} m)")
    return idx


def mirror_delta(delta: np.ndarray, mirror: np.ndarray) -> np.ndarray:
    """The other side's twin of a (V, 3) delta: move each vertex as its mirror image moves, mirrored."""
    return delta[mirror] * MIRROR


def _right_name(name: str) -> str | None:
    if name.endswith("_L"):
        return name[:-2] + "_R"
    if name.endswith("Left"):
        return name[:-4] + "Right"
    return None


def _expressions(fields: Fields, mirror: np.ndarray) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name, build in left_expressions().items():
        d = build(fields)
        out[name] = d
        right = _right_name(name)
        if right is not None:
            out[right] = mirror_delta(d, mirror)
    # order: ARKit documentation order first (split shapes where ARKit has one), then the rest
    arkit = [n for a in ARKIT_SHAPES for n in ((a + "_L", a + "_R") if a in ("browInnerUp", "cheekPuff") else (a,))]
    ordered = {n: out[n] for n in arkit if n in out}
    ordered.update({n: d for n, d in out.items() if n not in ordered})
    return ordered


def _identity(fields: Fields, mesh: HeadMesh, mirror: np.ndarray) -> tuple[list[str], np.ndarray]:
    names, basis = [], []
    for name, d in identity_fields(fields):
        d = 0.5 * (d + mirror_delta(d, mirror))          # identity modes are symmetric
        for piece in ("eye_L", "eye_R"):                   # eyeballs move rigidly
            r = mesh.ranges[piece]
            d[r] = d[r].mean(0)
        names.append(name)
        basis.append(d)
    return names, np.stack(basis)


# ---- landmarks -------------------------------------------------------------------------------------
def _front_facing(mesh: HeadMesh, min_nz: float = 0.25, min_z: float = 0.02) -> np.ndarray:
    """Skin vertex indices in front of z = ``min_z`` whose area-weighted normal faces the frontal
    camera (+z) by at least ``min_nz``."""
    p, t = mesh.vertices, mesh.triangles
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    acc = np.zeros_like(p)
    for k in range(3):
        np.add.at(acc, t[:, k], n)
    nz = acc[:, 2] / np.maximum(np.linalg.norm(acc, axis=1), 1e-12)
    skin = mesh.ranges["skin"]
    return skin[(nz[skin] > min_nz) & (p[skin, 2] > min_z)]


def _nearest_front(p: np.ndarray, visible: np.ndarray, xy: np.ndarray) -> np.ndarray:
    _, i = cKDTree(p[visible, :2]).query(xy)
    return visible[i]


# iBUG 300-W jaw contour (0-16): on the face's outline seen from the front, from the outer eye corners'
# height (0, 16; in front of the ears) round the jaw to the chin (8). Each point is the front-facing
# vertex nearest (in x, y) to its spot on a half ellipse through that height and the chin, wider than
# the face, so that the points land on the face's outline: the outermost vertices that still face a
# frontal camera, a little (normal z >= JAW_MIN_NZ), in front of the ears (z > JAW_MIN_Z).
JAW_HALF_WIDTH = 0.090
"""m: half-width of the ellipse (the face is 0.075-0.083 m wide there)."""
JAW_MIN_NZ = 0.1
"""Contour vertices' normals face the front camera at least this much (z component)."""
JAW_MIN_Z = 0.01
"""m: contour vertices lie this far in front of the head's centre (the ears' front edge is near z = 0)."""
BROW = ((0.068, 0.014), (0.056, 0.023), (0.043, 0.026), (0.028, 0.025), (0.014, 0.020))
"""m: |x| and height above EYE_Y of the brow points 17-21 (26-22 mirrored), outer end first: the iBUG
brow runs from above the inner eye corner to well beyond the outer one, arched highest at its outer third."""


def _jaw_targets(chin_y: float) -> np.ndarray:
    """(17, 2) rig-space x, y of the jaw contour 0-16 on a half ellipse from the eyes' height to the
    chin height ``chin_y``, at 17 even angles."""
    beta = np.linspace(0.0, np.pi, 17)
    return np.stack([-JAW_HALF_WIDTH * np.cos(beta), EYE_Y - (EYE_Y - chin_y) * np.sin(beta)], 1)


def _brow_targets() -> np.ndarray:
    """(10, 2) rig-space x, y of the brows 17-26 (the subject's right brow, outer end first)."""
    right = np.array([[-x, EYE_Y + h] for x, h in BROW])
    return np.concatenate([right, right[::-1] * MIRROR[:2]])


def _landmarks(mesh: HeadMesh) -> np.ndarray:
    g, p = mesh.grid, mesh.vertices
    C = g.theta.size
    mid = C // 2
    ia, ib = g.eye_cols
    eye_up, eye_lo = g.eye_seam, g.eye_seam + 1
    third = [ia + round((ib - ia) * f) for f in (1 / 3, 2 / 3)]
    left_eye = [g.index(eye_up, ia), g.index(eye_up, third[0]), g.index(eye_up, third[1]), g.index(eye_up, ib),
                g.index(eye_lo, third[1]), g.index(eye_lo, third[0])]
    m = g.mirror_column
    right_eye = [g.index(eye_up, m(ib)), g.index(eye_up, m(third[1])), g.index(eye_up, m(third[0])),
                 g.index(eye_up, m(ia)), g.index(eye_lo, m(third[0])), g.index(eye_lo, m(third[1]))]
    ma, mb = g.mouth_cols
    mu, ml = g.mouth_seam, g.mouth_seam + 1
    quarter = [ma + round((mb - ma) * f) for f in (0.25, 0.5, 0.75)]
    inner = [g.index(mu, ma)] + [g.index(mu, c) for c in quarter] + [g.index(mu, mb)] + [g.index(ml, c) for c in quarter[::-1]]

    visible = _front_facing(mesh)
    bu, bl = lip_borders(np.array([0.6, 0.25, 0.0]) * MOUTH_HALF_WIDTH)
    xs = np.array([-0.6, -0.25, 0.0, 0.25, 0.6]) * MOUTH_HALF_WIDTH
    upper_outer = _nearest_front(p, visible, np.stack([xs, MOUTH_Y + np.concatenate([bu, bu[:2][::-1]])], 1))
    lower_outer = _nearest_front(p, visible, np.stack([-xs, MOUTH_Y - np.concatenate([bl, bl[:2][::-1]])], 1))
    outer = [g.index(mu, ma - 1)] + list(upper_outer) + [g.index(mu, mb + 1)] + list(lower_outer)

    midline = g.index(np.arange(g.phi.size), mid)
    tip = midline[np.argmax(p[midline, 2])]
    nasion_y = EYE_Y + 0.002
    bridge_y = np.linspace(nasion_y, p[tip, 1], 4)[:3]
    bridge = [midline[np.argmin(np.abs(p[midline, 1] - y) + 10 * (p[midline, 1] < p[tip, 1]))] for y in bridge_y]
    lower_nose = _nearest_front(p, visible, np.array([[-0.0125, -0.0405], [-0.0065, -0.0430], [0.0, -0.0445],
                                                      [0.0065, -0.0430], [0.0125, -0.0405]]))
    brows = _nearest_front(p, visible, _brow_targets())

    chin_front = np.intersect1d(midline, _front_facing(mesh, 0.45))
    chin_front = chin_front[(p[chin_front, 1] < MOUTH_Y) & (p[chin_front, 2] > p[inner[2], 2] - 0.03)]
    chin = chin_front[np.argmin(p[chin_front, 1])]
    chin_y = p[chin, 1]
    outline = _front_facing(mesh, JAW_MIN_NZ, JAW_MIN_Z)
    lower_face = outline[p[outline, 1] > chin_y - 0.001]
    jaw = _nearest_front(p, lower_face, _jaw_targets(chin_y))
    jaw[8] = chin
    out = np.concatenate([jaw, brows, bridge, [tip], lower_nose, right_eye, left_eye, outer, inner])
    return out.astype(np.int32)


def _face_region(mesh: HeadMesh) -> list[int]:
    """Skin vertices of the face: out to the jaw contour's outline (in front of the ears), brows to chin."""
    p = mesh.vertices
    skin = mesh.ranges["skin"]
    keep = ((p[skin, 2] > JAW_MIN_Z) & (np.abs(p[skin, 0]) < 0.085) & (p[skin, 1] > -0.12)
            & (p[skin, 1] < BROW_Y + 0.03))
    return [int(i) for i in skin[keep]]


@functools.lru_cache(maxsize=1)
def builtin_rig() -> FaceRig:
    """The built-in head as a :class:`FaceRig`, read from the shipped file (memoised)."""
    return load_rig(SHIPPED)


def generate_builtin_rig() -> FaceRig:
    """The built-in head made by the procedural code (about a second); what the shipped file holds,
    up to last-bit differences of the machine that runs it."""
    mesh = build_head()
    mirror = mirror_map(mesh.vertices)
    fields = Fields(mesh)
    expressions = _expressions(fields, mirror)
    id_names, id_basis = _identity(fields, mesh, mirror)
    return FaceRig(
        name="builtin",
        canonical=_quantise(mesh.vertices),
        identity_basis=_quantise(id_basis),
        expression_basis=_quantise(np.stack(list(expressions.values()))),
        expression_names=tuple(expressions),
        triangles=mesh.triangles,
        triangle_uvs=mesh.triangle_uvs,
        triangle_parts=mesh.triangle_parts,
        vertex_parts=mesh.vertex_parts,
        landmarks=_landmarks(mesh),
        polygon_offsets=mesh.polygon_offsets,
        polygon_vertices=mesh.polygon_vertices,
        source_units="m",
        metadata={"source": SOURCE, "version": VERSION, "identity_names": id_names,
                  "face_region": _face_region(mesh), "licence": "generated by augment (same licence as the code)"},
    )
