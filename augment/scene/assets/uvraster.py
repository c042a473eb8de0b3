"""Rasterise a mesh's UV layout: which triangle, and where on it, each texel centre lies (pure numpy).

A texture atlas covers whole UV tiles ``[u0, u0 + tiles_u) x [v0, v0 + tiles_v)`` at ``texels`` per
tile; row 0 is the lowest v (Mitsuba's bitmap convention for ``v``, see render/mitsuba.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import portable


@dataclass(frozen=True)
class UVAtlas:
    """Where each texel of an atlas lies on the mesh."""

    origin: tuple[int, int]
    """(u0, v0) integer UV corner of the atlas."""
    tiles: tuple[int, int]
    """(tiles_u, tiles_v) UV tiles the atlas spans."""
    triangle: np.ndarray
    """(H, W) int64 index into the rasterised triangle list, -1 where no triangle covers the texel."""
    bary: np.ndarray
    """(H, W, 3) float32 barycentric weights of the texel centre in its triangle."""

    @property
    def covered(self) -> np.ndarray:
        return self.triangle >= 0

    def interpolate(self, corner_values: np.ndarray) -> np.ndarray:
        """(n_covered, C) per-corner values (T, 3, C) interpolated at the covered texels (row-major order)."""
        m = self.covered
        return portable.sum_axis(self.bary[m][..., None] * corner_values[self.triangle[m]], axis=1)  # fixed order


def atlas_bounds(uvs: np.ndarray) -> tuple[tuple[int, int], tuple[int, int]]:
    """((u0, v0), (tiles_u, tiles_v)) of the whole UV tiles that hold (T, 3, 2) ``uvs``."""
    lo = np.floor(uvs.reshape(-1, 2).min(axis=0) + 1e-6).astype(int)
    hi = np.ceil(uvs.reshape(-1, 2).max(axis=0) - 1e-6).astype(int)
    return (int(lo[0]), int(lo[1])), (max(1, int(hi[0] - lo[0])), max(1, int(hi[1] - lo[1])))


def rasterize_uv(uvs: np.ndarray, texels: int, chunk: int = 4_000_000) -> UVAtlas:
    """The atlas of (T, 3, 2) triangle ``uvs`` at ``texels`` per tile side. Texels covered by several
    triangles (overlapping UVs) keep the last one."""
    origin, tiles = atlas_bounds(uvs)
    w, h = tiles[0] * texels, tiles[1] * texels
    p = (uvs - np.asarray(origin, np.float64)) * texels - 0.5  # texel-centre coordinates
    lo = np.clip(np.floor(p.min(axis=1)).astype(np.int64) + 0, 0, [w - 1, h - 1])
    hi = np.clip(np.ceil(p.max(axis=1)).astype(np.int64), 0, [w - 1, h - 1])
    size = (hi - lo + 1).prod(axis=1)
    tri_out = np.full(h * w, -1, np.int64)
    bary_out = np.zeros((h * w, 3), np.float32)
    a, b, c = p[:, 0], p[:, 1], p[:, 2]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    ok = np.abs(det) > 1e-12
    order = np.flatnonzero(ok)
    bounds = np.searchsorted(np.cumsum(size[order]), np.arange(chunk, size[order].sum() + chunk, chunk))
    start = 0
    for stop in np.unique(np.minimum(bounds + 1, len(order))):
        ids = order[start:stop]
        start = stop
        if len(ids) == 0:
            continue
        n = size[ids]
        tri = np.repeat(ids, n)
        k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
        span = (hi - lo + 1)[tri, 0]
        x, y = lo[tri, 0] + k % span, lo[tri, 1] + k // span
        l1 = ((x - a[tri, 0]) * (c[tri, 1] - a[tri, 1]) - (c[tri, 0] - a[tri, 0]) * (y - a[tri, 1])) / det[tri]
        l2 = ((b[tri, 0] - a[tri, 0]) * (y - a[tri, 1]) - (x - a[tri, 0]) * (b[tri, 1] - a[tri, 1])) / det[tri]
        l0 = 1.0 - l1 - l2
        inside = (l0 >= -1e-6) & (l1 >= -1e-6) & (l2 >= -1e-6)
        flat = (y * w + x)[inside]
        tri_out[flat] = tri[inside]
        bary_out[flat] = np.stack([l0, l1, l2], 1)[inside]
    return UVAtlas(origin, tiles, tri_out.reshape(h, w), bary_out.reshape(h, w, 3))


def dilate(img: np.ndarray, covered: np.ndarray, steps: int = 4) -> np.ndarray:
    """(H, W, C) with uncovered texels filled from covered neighbours ``steps`` texels deep, the rest
    with the covered mean, so bilinear and mip filtering at UV seams do not pull in a foreign colour."""
    out = img.copy()
    have = covered.copy()
    for _ in range(steps):
        acc = np.zeros_like(out)
        cnt = np.zeros(have.shape, np.float32)
        for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            s = np.roll(have, (dy, dx), axis=(0, 1))
            acc += np.roll(out * have[..., None], (dy, dx), axis=(0, 1))
            cnt += s
        new = ~have & (cnt > 0)
        out[new] = acc[new] / cnt[new][:, None]
        have |= new
    out[~have] = img[covered].mean(axis=0) if covered.any() else 0.0
    return out
