"""Headwear (cap, beanie; class 16, rigid with the head) and a face mask (class 17, skinned).

Headwear is a shell over the skull: from a centre inside the head, the skin's largest distance per
direction bin (``HeadFit.radial_shell``) plus a thickness, above a rim that runs across the
forehead a little over the brows and dips towards the back. A cap adds a brim in front (a sheet
drooping forwards), a beanie a rolled cuff along the rim.

The mask is a sheet over the lower face, cheek to cheek and from the middle of the nose to under
the chin, pulled taut: along each row and each column it follows the upper envelope of the face
seen from the front (a cloth spans the hollows beside the nose and under the lip), 3 mm off the
skin. Each vertex is bound to the skin triangle in front of it (``follow="skinned"``), so it opens
with the jaw and turns with the head.
"""

from __future__ import annotations

import numpy as np

from ... import portable
from ..attached import AttachedMaterial, AttachedMesh, bind_points
from . import meshgen as G
from .headfit import HeadFit

HEADWEAR_CLASS, MASK_CLASS = 16, 17
HEADWEAR_KINDS = ("cap", "beanie")
_N_AZ, _N_EL = 48, 24


def _fabric(rng: np.random.Generator, sheen: float) -> AttachedMaterial:
    hue = rng.uniform(0.0, 1.0, 3)
    color = np.clip(rng.uniform(0.03, 0.6) * (0.4 + 0.6 * hue / max(float(hue.max()), 1e-6)), 0.0, 1.0)
    return AttachedMaterial(color=tuple(float(c) for c in color), roughness=float(rng.uniform(0.7, 0.95)),
                            specular=0.3, sheen=sheen)


def _shell(fit: HeadFit, rng: np.random.Generator, thickness: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """((rows, _N_AZ, 3) shell vertices rim to crown, (3,) centre, (_N_AZ,) azimuths)."""
    lm = fit.landmarks
    centre = np.array([float(fit.anchor[0]), float(lm[27, 1]), 0.5 * (float(fit.skin[:, 2].min()) + float(lm[27, 2]))])
    radius = fit.radial_shell(centre, _N_AZ, _N_EL)
    brow_y = float(lm[17:27, 1].max())
    front_y = brow_y + rng.uniform(0.012, 0.03)
    back_y = front_y - rng.uniform(0.01, 0.04)
    az = 2 * np.pi * (np.arange(_N_AZ) + 0.5) / _N_AZ            # 0: +z (the face), towards +x
    ca, sa = portable.cos(az), portable.sin(az)
    rim_y = back_y + (front_y - back_y) * (0.5 + 0.5 * ca)
    mid = radius[_N_EL // 2]
    el0 = portable.asin(np.clip((rim_y - centre[1]) / mid, -0.95, 0.95))
    rows = 12
    t = np.arange(rows)[:, None] / (rows - 1)
    el = el0[None, :] + (np.pi / 2 - 0.05 - el0[None, :]) * t      # rim → just short of the crown
    i = np.clip(((el + np.pi / 2) / np.pi * _N_EL).astype(np.int64), 0, _N_EL - 1)
    j = np.broadcast_to(np.arange(_N_AZ)[None, :], el.shape)
    r = radius[i, j] + thickness
    ce, se = portable.cos(el), portable.sin(el)
    verts = centre + np.stack([r * ce * sa[None, :], r * se, r * ce * ca[None, :]], -1)
    return verts, centre, az


def _closed_shell(verts: np.ndarray, centre: np.ndarray) -> G.Mesh:
    """The shell's grid (rows, cols, 3) wrapped in azimuth and capped at the crown."""
    rows, cols, _ = verts.shape
    v = verts.reshape(-1, 3)
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(cols), indexing="ij")
    a = (i * cols + j).ravel()
    b = (i * cols + (j + 1) % cols).ravel()
    c, d = b + cols, a + cols
    faces = [np.stack([a, c, b], 1), np.stack([a, d, c], 1)]
    top = np.array([centre[0], float(verts[-1, :, 1].max()) + 0.002, centre[2]])
    last = (rows - 1) * cols + np.arange(cols)
    faces.append(np.stack([np.full(cols, len(v)), (rows - 1) * cols + (np.arange(cols) + 1) % cols, last], 1))
    return np.concatenate([v, top[None, :]]), np.concatenate(faces).astype(np.uint32)


def make_headwear(fit: HeadFit, rng: np.random.Generator, kind: str) -> AttachedMesh:
    """A cap or a beanie fitted over the skull (rigid)."""
    thick = rng.uniform(0.003, 0.005) if kind == "cap" else rng.uniform(0.004, 0.008)
    verts, centre, az = _shell(fit, rng, thick)
    parts = [_closed_shell(verts, centre)]
    rim = verts[0]
    if kind == "beanie":
        parts.append(G.sweep(rim, G.circle(8) * rng.uniform(0.006, 0.01), np.array([0.0, 1.0, 0.0]), closed=True))
    else:
        front = np.flatnonzero(portable.cos(az) > portable.cos(np.float64(1.15)))
        front = front[np.argsort((az[front] + np.pi) % (2 * np.pi))]  # -66..66 degrees, in order
        length = rng.uniform(0.06, 0.08)
        s = np.linspace(0.0, 1.0, 6)[:, None, None]
        out = np.stack([portable.sin(az[front]), np.zeros(len(front)), portable.cos(az[front])], 1)[None]
        sheet = rim[front][None] + s * length * out * (0.6 + 0.4 * portable.cos(az[front]))[None, :, None]
        sheet = sheet + np.array([0.0, -1.0, 0.0]) * (rng.uniform(0.1, 0.3) * length * s ** 2)
        parts.append((sheet.reshape(-1, 3), G.grid_faces(len(s), len(front))))
    v, f = G.merge(*parts)
    return AttachedMesh(kind, v, f, _fabric(rng, 0.3 if kind == "cap" else 0.6), HEADWEAR_CLASS)


def _taut(z: np.ndarray, axis: int) -> np.ndarray:
    """Upper concave envelope of a (rows, cols) height grid along ``axis`` (a string pulled over it)."""
    z = np.moveaxis(z, axis, 0).copy()
    n = z.shape[0]
    x = np.arange(n, dtype=np.float64)
    for c in range(z.shape[1]):
        col = z[:, c]
        hull: list[int] = []
        for k in range(n):
            while len(hull) >= 2:
                a, b = hull[-2], hull[-1]
                if (col[b] - col[a]) * (k - a) <= (col[k] - col[a]) * (b - a):
                    hull.pop()
                else:
                    break
            hull.append(k)
        z[:, c] = np.interp(x, x[hull], col[hull])
    return np.moveaxis(z, 0, axis)


def make_mask(fit: HeadFit, rng: np.random.Generator) -> AttachedMesh | None:
    """A surgical-mask-like sheet skinned to the lower face (None if the face front is not found)."""
    lm = fit.landmarks
    x0, x1 = float(lm[2, 0]) + 0.004, float(lm[14, 0]) - 0.004
    y0 = float(lm[8, 1]) - rng.uniform(0.004, 0.012)
    y1 = float(lm[28, 1] + rng.uniform(0.3, 0.6) * (lm[29, 1] - lm[28, 1]))
    rows, cols = 18, 26
    t = np.linspace(0.0, 1.0, rows)[:, None]
    narrow = 1.0 - 0.3 * (1.0 - t) ** 2                       # narrower towards the chin
    mid, half = 0.5 * (x0 + x1), 0.5 * (x1 - x0)
    ys = np.broadcast_to(y0 + (y1 - y0) * t, (rows, cols))
    u = np.linspace(-1.0, 1.0, cols)[None, :]
    tri, bary, z, found = None, None, None, np.zeros(rows, bool)
    for scale in (1.0, 0.9, 0.8, 0.7, 0.6):                   # each row as wide as the face allows
        xy = np.stack([(mid + half * narrow * scale * u).ravel(), ys.ravel()], 1)
        t_s, b_s, z_s = fit.project_front(xy)
        ok = (t_s.reshape(rows, cols) >= 0).all(axis=1) & ~found
        if tri is None:
            tri, bary, z, xy_all = t_s, b_s, z_s, xy
        take = np.repeat(ok, cols)
        tri[take], bary[take], z[take], xy_all[take] = t_s[take], b_s[take], z_s[take], xy[take]
        found |= ok
    if not found.all():
        return None
    xy = xy_all
    zz = _taut(_taut(z.reshape(rows, cols), 1), 0).ravel() + rng.uniform(0.003, 0.005)
    points = np.stack([xy[:, 0], xy[:, 1], zz], 1)
    offset = bind_points(points, fit.rest, fit.rig.triangles, tri, bary)
    color = (0.55, 0.7, 0.85) if rng.uniform() < 0.6 else tuple(float(c) for c in rng.uniform(0.02, 0.9) * np.ones(3))
    mat = AttachedMaterial(color=color, roughness=0.85, specular=0.3, sheen=0.4)
    return AttachedMesh("face_mask", points, G.grid_faces(rows, cols), mat, MASK_CLASS, follow="skinned",
                        skin_triangle=tri, skin_barycentric=bary, skin_offset=offset)
