"""Hair as strands: scalp hair, eyebrows and facial hair grown on a rig's rest mesh (pure numpy).

``grow_hair`` turns a ``HairStyle`` into strands: each root is a rig triangle and barycentric
weights (so it works on every rig and identity), each strand a polyline of control points in rest
rig space with a radius per point. render/ moves every strand with its root's skin per frame (and
the head pose), so brows follow expressions and scalp hair rides on the head.

Regions are found from the landmarks in rest rig space (+y up, +z out of the face): the scalp is the
skin above a hairline that runs from the forehead (0.4 face heights above the brows) over the ears to
the nape; brows are ``regions.brow_weight``; the beard is the skin of the lower face below the
cheekbones and outside the lips. Scalp strands are grown as clump guides (gravity, curl, collision
with a sphere about the head centre, kept off the face), every other strand is its guide moved to its
own root with the tip pulled towards the guide by ``clumping``. Stubble grows no strands, and the skin
under scalp hair and beards is painted in the hair colour (``hair_paint``), so fewer strands cover.

All arithmetic on positions is elementwise or goes through ``augment.portable`` (no BLAS, no SIMD
transcendental functions), so strands are bit-identical across machines and thread counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import portable
from ...rig.model import PART_ID, FaceRig
from ..model import HairStyle
from .regions import brow_weight, lip_weight, smoothstep

MAX_SCALP_STRANDS = 2000
"""Most scalp strands per head: past it strands get thicker to keep the coverage (the skin under them
is painted in the hair's colour, ``hair_paint``). Ray cost grows with the triangle count
(benchmarks/render/hair_cost.py: coily hair 3.7x a bare frame at 6,000 strands of 32 points, 1.6x at
3,000 of 16); at 256 px such a strand is about a pixel wide at the root."""
MAX_FACIAL_STRANDS = 1500
"""Most facial hair strands (beard, moustache; stubble is only painted); past it they get thicker. Every
face pixel's rays pass through this layer, so its strand count costs more than the scalp's."""
FACIAL_COVERAGE = 0.75
"""Mean layers of beard and moustache strands over their region: the skin under them is painted in the
hair colour (``hair_paint``), so half the layers of unpainted skin read as a full beard (at 1.5 layers
and 3,000 strands a beard cost about one bare frame on top of the scalp hair, BENCHMARKS.md)."""
MAX_SEGMENT_M = 0.015
"""Longest segment of a scalp strand (metres): long straight segments make long, thin, slanted
ribbon triangles whose bounding boxes overlap and slow every ray (long hair: 2x fewer segments,
2x the primary-ray cost); strands longer than MAX_STRAND_POINTS such segments get longer ones."""
MAX_STRAND_POINTS = 16
"""Most control points per scalp strand (curls and long strands are drawn with longer segments past
it): the upload and every ray's traversal scale with the ribbons' triangles."""
HAIR_CLASS, BROW_CLASS, FACIAL_CLASS = 12, 13, 14
"""Segmentation classes of the three groups (render.labels.CLASS_NAMES)."""

# family: (lift off the scalp, gravity per step, points per strand)
_FAMILY_GROWTH = {"buzz": (3.0, 0.0, 2), "short": (0.25, 0.12, 5), "medium": (0.25, 0.25, 8),
                  "long": (0.2, 0.35, 12), "curly": (0.6, 0.12, 10), "coily": (1.2, 0.02, 10),
                  "tied": (0.1, 0.1, 8)}


@dataclass(frozen=True)
class HairGroup:
    """One kind of strand on one head, rendered as one ribbon mesh per pigmentation (render.hair)."""

    name: str
    """scalp, brows or facial."""
    seg_class: int
    """Segmentation class of its pixels."""
    points: np.ndarray
    """(S, K, 3) float32 control points in rest rig space (metres); point 0 is the root."""
    radius: np.ndarray
    """(K,) float32 radius of the control points along every strand (metres)."""
    root_triangle: np.ndarray
    """(S,) int64 rig triangle of each root."""
    root_bary: np.ndarray
    """(S, 3) float32 barycentric weights of each root in its triangle."""
    grey: np.ndarray
    """(S,) bool: the strand is unpigmented."""
    eumelanin: float
    """Eumelanin concentration of the pigmented strands."""
    pheomelanin: float
    """Pheomelanin concentration of the pigmented strands."""


def _normalize(v: np.ndarray) -> np.ndarray:
    n = portable.norm(v, axis=-1)[..., None]
    return v / np.where(n < 1e-12, 1.0, n)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _tangent(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(N, 3) ``v`` projected onto the planes of unit normals ``n``, normalised."""
    return _normalize(v - n * _dot(v, n)[:, None])


@dataclass(frozen=True)
class _Frame:
    """Where a rest head is: centre of the skull, brow and chin heights, face half-width."""

    centre: np.ndarray
    brow_y: float
    chin_y: float
    half_width: float
    outward: float  # +1 when the rig's triangles wind with outward normals, else -1


def head_frame(rig: FaceRig, rest: np.ndarray) -> _Frame:
    lm = rest[rig.landmarks].astype(np.float64)
    brow_y = float(portable.mean_axis(lm[17:27, 1]))
    skin = rest[rig.vertex_parts == PART_ID["skin"]].astype(np.float64)
    upper = skin[skin[:, 1] > brow_y]
    centre = np.array([0.0, brow_y, 0.5 * (float(upper[:, 2].min()) + float(upper[:, 2].max()))])
    tri = rest[rig.triangles].astype(np.float64)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    c = (tri[:, 0] + tri[:, 1] + tri[:, 2]) / 3.0
    outward = 1.0 if float(portable.sum_axis(_dot(n, c - centre))) >= 0 else -1.0
    return _Frame(centre, brow_y, float(lm[8, 1]), float(max(abs(lm[0, 0]), abs(lm[16, 0]))), outward)


def scalp_weight(points: np.ndarray, f: _Frame, recession: float = 0.0) -> np.ndarray:
    """(N,) 0..1 hair density on the scalp at rest points: 1 above the hairline, 0 below, a 1 cm ramp."""
    rel = points - f.centre
    az = np.abs(np.degrees(portable.atan2(rel[:, 0], rel[:, 2])))  # 0 front, 180 back
    h = f.brow_y - f.chin_y
    knots = np.array([0.0, 35.0, 62.0, 90.0, 115.0, 180.0])
    above_brow = np.array([0.40 + 0.05 * recession, 0.36 + 0.25 * recession, 0.18, 0.10, -0.35, -0.75]) * h
    line = f.brow_y + np.interp(az, knots, above_brow)
    return smoothstep(line - 0.004, line + 0.006, points[:, 1])


def beard_weight(points: np.ndarray, lm: np.ndarray, f: _Frame, moustache_only: bool) -> np.ndarray:
    """(N,) 0..1 facial hair density: moustache between nose and upper lip, beard on jaw, chin, cheeks."""
    front = points[:, 2] > f.centre[2]
    lips = lip_weight(points, lm)
    mouth_w = abs(float(lm[54, 0] - lm[48, 0])) / 2
    moustache = (smoothstep(lm[33, 1] + 0.001, lm[33, 1] - 0.003, points[:, 1]) *
                 smoothstep(lm[51, 1] - 0.003, lm[51, 1] + 0.001, points[:, 1]) *
                 smoothstep(mouth_w * 1.25, mouth_w * 0.9, np.abs(points[:, 0])))
    if moustache_only:
        return (moustache * front * (1 - lips)).astype(np.float32)
    cheek_line = np.interp(np.abs(points[:, 0]), [0.0, mouth_w * 1.3, f.half_width],
                           [lm[33, 1], lm[33, 1] - 0.005, lm[1, 1] + 0.01])
    below = smoothstep(cheek_line + 0.002, cheek_line - 0.006, points[:, 1])
    neck = smoothstep(f.chin_y - 0.045, f.chin_y - 0.025, points[:, 1])
    w = np.maximum(moustache, below * neck) * front * (1 - smoothstep(0.05, 0.3, lips))
    return w.astype(np.float32)


def sample_roots(rig: FaceRig, rest: np.ndarray, weight_at, n: int, rng: np.random.Generator
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """``n`` roots on the skin, density ∝ ``weight_at`` (callable (T, 3) centroids → (T,) weights):
    ((n,) triangle, (n, 3) barycentrics, (n, 3) positions, (n, 3) unit face normals (unoriented),
    weighted area m^2)."""
    tris = np.flatnonzero(rig.triangle_parts == PART_ID["skin"])
    corners = rest[rig.triangles[tris]].astype(np.float64)
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    area = 0.5 * portable.norm(cross, axis=1)
    w = area * weight_at((corners[:, 0] + corners[:, 1] + corners[:, 2]) / 3.0)
    cum = np.cumsum(w)  # sequential, the same everywhere
    if n == 0 or cum[-1] <= 0:
        return (np.zeros(0, np.int64), np.zeros((0, 3), np.float32), np.zeros((0, 3)), np.zeros((0, 3)),
                float(cum[-1]) if len(cum) else 0.0)
    pick = np.minimum(np.searchsorted(cum, rng.uniform(0, cum[-1], n), side="right"), len(tris) - 1)
    u, v = rng.uniform(size=n), rng.uniform(size=n)
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    bary = np.stack([1 - u - v, u, v], 1)
    c = corners[pick]
    pos = c[:, 0] * bary[:, :1] + c[:, 1] * bary[:, 1:2] + c[:, 2] * bary[:, 2:]
    return tris[pick], bary.astype(np.float32), pos, _normalize(cross[pick]), float(cum[-1])


def _grow(roots: np.ndarray, d0: np.ndarray, length: np.ndarray, k: int, gravity: float,
          collide=None) -> np.ndarray:
    """(S, k, 3) polylines from (S, 3) roots along (S, 3) unit directions bent down by ``gravity``
    per step; ``collide`` ((S, 3) points, step) → corrected points keeps them off the head."""
    pts = np.zeros((len(roots), k, 3))
    pts[:, 0] = roots
    d = d0.copy()
    step = (length / max(k - 1, 1))[:, None]
    for i in range(1, k):
        d = _normalize(d + np.array([0.0, -gravity, 0.0]))
        p = pts[:, i - 1] + d * step
        if collide is not None:
            p = collide(p, i)
            d = _normalize(p - pts[:, i - 1])
        pts[:, i] = p
    return pts


def _curl(pts: np.ndarray, radius: float, period: float, rng: np.random.Generator) -> np.ndarray:
    """Wind (S, K, 3) polylines into helices of ``radius`` and ``period`` (metres along the strand)."""
    if radius <= 0:
        return pts
    seg = portable.norm(pts[:, 1:] - pts[:, :-1], axis=-1)
    arc = np.concatenate([np.zeros((len(pts), 1)), np.cumsum(seg, axis=1)], axis=1)
    axis = _normalize(np.concatenate([pts[:, 1:2] - pts[:, :1], pts[:, 2:] - pts[:, :-2],
                                      pts[:, -1:] - pts[:, -2:-1]], axis=1))
    ref = np.where(np.abs(axis[..., 1:2]) < 0.9, np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    u = _normalize(np.cross(axis, ref))
    v = np.cross(axis, u)
    phase = rng.uniform(0, 2 * np.pi, (len(pts), 1)) + 2 * np.pi * arc / period
    grow = np.minimum(arc / (0.5 * period), 1.0)  # the curl starts at the root
    off = radius * grow[..., None] * (portable.cos(phase)[..., None] * u + portable.sin(phase)[..., None] * v)
    return pts + off


def _clump(guides: np.ndarray, roots: np.ndarray, clumping: float, rng: np.random.Generator) -> np.ndarray:
    """(S, K, 3) strands: each root takes its nearest guide's shape; the tip is pulled onto the guide."""
    g_roots = guides[:, 0]
    nearest = np.zeros(len(roots), np.int64)
    for s in range(0, len(roots), 2048):  # bounded memory for (chunk, guides) distances
        r = roots[s:s + 2048]
        d2 = sum((r[:, None, j] - g_roots[None, :, j]) ** 2 for j in range(3))
        nearest[s:s + 2048] = np.argmin(d2, axis=1)
    k = guides.shape[1]
    t = (np.arange(k) / max(k - 1, 1))[None, :, None]
    jitter = rng.normal(0, 0.06, (len(roots), 1, 3)) * (guides[nearest, -1:] - guides[nearest, :1])
    offset = (roots - g_roots[nearest])[:, None, :]
    return guides[nearest] + offset * (1 - clumping * t) + jitter * t * (1 - clumping)


def _scalp(rig: FaceRig, rest: np.ndarray, f: _Frame, style: HairStyle, rng: np.random.Generator) -> HairGroup | None:
    lift, gravity, k = _FAMILY_GROWTH[style.family]
    if style.curl_radius_m > 0:
        k = max(k, 4 * style.length_m / style.curl_period_m + 1)
    k = int(min(MAX_STRAND_POINTS, max(k, np.ceil(style.length_m / MAX_SEGMENT_M) + 1)))
    _, _, _, _, area = sample_roots(rig, rest, lambda c: scalp_weight(c, f), 0, rng)
    width = 2 * style.radius_m
    wanted = int(style.coverage * area / max(style.length_m * width, 1e-9))
    n = min(wanted, MAX_SCALP_STRANDS)
    if n < 16:
        return None
    radius = style.radius_m * max(1.0, wanted / n)
    tri, bary, pos, normal = sample_roots(rig, rest, lambda c: scalp_weight(c, f), n, rng)[:4]
    normal = normal * np.where(_dot(normal, pos - f.centre) < 0, -1.0, 1.0)[:, None]
    m = min(n, max(64, n // 12))
    gi = np.arange(m) * (n // m)  # guides: an evenly spaced subset of the (random) roots
    rel = pos[gi] - f.centre
    side = np.where(pos[gi, 0] >= style.parting * f.half_width * 0.6, 1.0, -1.0)
    front = smoothstep(0.0, 0.04, rel[:, 2])
    comb = np.stack([0.8 * side, -np.ones(m), -0.7 + (0.7 + 1.2 * style.fringe) * front], 1)
    if style.family == "tied":
        comb = np.array([0.0, 0.1, -1.0]) - rel / portable.norm(rel, axis=1)[:, None] * 0.3
    comb = comb + rng.normal(0, 0.15, (m, 3))
    d0 = _normalize(_tangent(comb, normal[gi]) + lift * normal[gi])
    r_min = portable.norm(rel, axis=1) + 0.002

    def collide(p: np.ndarray, i: int) -> np.ndarray:
        q = p - f.centre
        r = portable.norm(q, axis=1)
        p = np.where((r < r_min + 0.0006 * i)[:, None], f.centre + q / r[:, None] * (r_min + 0.0006 * i)[:, None], p)
        face = (p[:, 2] > f.centre[2]) & (np.abs(p[:, 0]) < f.half_width) & (p[:, 1] < f.brow_y + 0.012)
        p[face, 0] = np.where(p[face, 0] >= 0, 1.0, -1.0) * f.half_width  # long hair parts around the face
        return p

    length = style.length_m * rng.uniform(0.8, 1.1, m)
    guides = _curl(_grow(pos[gi], d0, length, k, gravity, collide), style.curl_radius_m, style.curl_period_m, rng)
    pts = _clump(guides, pos, style.clumping, rng)
    return HairGroup("scalp", HAIR_CLASS, pts.astype(np.float32), _taper(k, radius), tri, bary,
                     rng.uniform(size=n) < style.grey_fraction, style.eumelanin, style.pheomelanin)


def _taper(k: int, radius: float) -> np.ndarray:
    return (radius * (1.0 - (2.0 / 3.0) * np.arange(k) / max(k - 1, 1))).astype(np.float32)


def _short_group(name: str, cls: int, rig: FaceRig, rest: np.ndarray, f: _Frame, weight_at, n: int,
                 direction, length: tuple[float, float], lift: float, k: int, radius: float, style: HairStyle,
                 rng: np.random.Generator) -> HairGroup | None:
    """Short strands (brows, facial hair), each grown on its own (no clumps): ``direction`` maps
    (n, 3) roots to (n, 3) combing directions."""
    tri, bary, pos, normal, _ = sample_roots(rig, rest, weight_at, n, rng)
    if len(tri) < 4:
        return None
    normal = normal * f.outward
    comb = direction(pos) + rng.normal(0, 0.12, (len(pos), 3))
    d0 = _normalize(_tangent(comb, normal) + lift * normal)
    pts = _grow(pos, d0, rng.uniform(*length, len(pos)), k, 0.0)
    return HairGroup(name, cls, pts.astype(np.float32), _taper(k, radius), tri, bary,
                     rng.uniform(size=len(tri)) < 0.5 * style.grey_fraction, style.eumelanin, style.pheomelanin)


def _brows(rig: FaceRig, rest: np.ndarray, f: _Frame, style: HairStyle, rng: np.random.Generator) -> HairGroup | None:
    lm = rest[rig.landmarks].astype(np.float64)
    along_at = lambda p: brow_weight(p, lm)[1]  # noqa: E731

    def direction(p: np.ndarray) -> np.ndarray:  # inner hairs point up, the rest along the brow to the tail
        a = along_at(p)
        return np.stack([np.where(p[:, 0] >= 0, 1.0, -1.0) * (0.3 + a), 1.1 * (1 - a) + 0.15, np.zeros(len(p))], 1)

    return _short_group("brows", BROW_CLASS, rig, rest, f, lambda c: brow_weight(c, lm)[0], 2 * style.brow_strands,
                        direction, (0.005, 0.009), 0.25, 4, 0.00006, style, rng)


def _facial(rig: FaceRig, rest: np.ndarray, f: _Frame, style: HairStyle, rng: np.random.Generator) -> HairGroup | None:
    if style.facial in ("none", "stubble"):  # stubble is painted into the skin maps (hair_paint)
        return None
    lm = rest[rig.landmarks].astype(np.float64)
    only_moustache = style.facial == "moustache"
    weight = lambda c: beard_weight(c, lm, f, only_moustache)  # noqa: E731
    area = sample_roots(rig, rest, weight, 0, rng)[4]
    length = max(style.facial_length_m, 0.0004)
    wanted = int(FACIAL_COVERAGE * area / (length * 0.00012))
    n = min(wanted, MAX_FACIAL_STRANDS)
    k, lift = 4, 0.35
    down = lambda p: np.stack([0.3 * np.where(p[:, 0] >= 0, 1.0, -1.0), -np.ones(len(p)), np.zeros(len(p))], 1)  # noqa: E731
    return _short_group("facial", FACIAL_CLASS, rig, rest, f, weight, n, down, (0.7 * length, 1.1 * length),
                        lift, k, 0.00005 * max(1.0, wanted / max(n, 1)), style, rng)


def grow_hair(rig: FaceRig, rest: np.ndarray, style: HairStyle | None) -> tuple[HairGroup, ...]:
    """The strands of ``style`` on the rest face ``rest`` (V, 3) of ``rig`` (empty for None); drawn
    from ``numpy.random.default_rng(style.seed)`` in a fixed order (scalp, brows, facial hair)."""
    if style is None:
        return ()
    rest = np.asarray(rest, np.float64)
    f = head_frame(rig, rest)
    groups = []
    for make, rng_key in ((_scalp, 1), (_brows, 2), (_facial, 3)):
        if make is _scalp and (style.family == "none" or style.length_m <= 0):
            continue
        if make is _brows and style.brow_strands == 0:
            continue
        g = make(rig, rest, f, style, np.random.default_rng([style.seed, rng_key]))
        if g is not None:
            groups.append(g)
    return tuple(groups)
