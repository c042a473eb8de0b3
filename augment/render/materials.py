"""Deterministic material helpers (pure numpy): vertex normals, the eyelash strand mask, white balance.

Appearance itself (colours, skin maps) is drawn in the scene layer (``scene.assets.appearance``)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..scene.model import Scene

LUMA = np.array([0.2126, 0.7152, 0.0722])  # linear sRGB luminance weights


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(V, 3) unit area-weighted vertex normals of a triangle mesh (zero-area corners ignored)."""
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    fn = np.cross(b - a, c - a)
    n = np.zeros_like(vertices, dtype=np.float64)
    for i in range(3):
        idx = triangles[:, i]
        for k in range(3):
            n[:, k] += np.bincount(idx, weights=fn[:, k], minlength=len(vertices))
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return (n / np.where(length < 1e-20, 1.0, length)).astype(np.float32)


LASH_MASK_WIDTH = 2048   # texels across one UV tile of the eyelash strand mask
LASH_STRANDS = 160       # strands across one UV tile (u runs along the eyelid)


@lru_cache(maxsize=1)
def lash_mask() -> np.ndarray:
    """(2, LASH_MASK_WIDTH) 0/1 eyelash strand opacity: row 0 for v >= 0.5 (ICT's upper lashes, dense),
    row 1 for v < 0.5 (lower lashes: sparse and thin).

    The RGB pass uses it as a nearest-filtered, repeating opacity texture on the eyelash cards and
    the label pass looks up the same texels (``lash_opacity``), so both agree on which lash pixels
    are solid."""
    u = (np.arange(LASH_MASK_WIDTH) + 0.5) / LASH_MASK_WIDTH
    phase = (u * LASH_STRANDS + 0.25 * np.sin(u * 2 * np.pi * 7.0)) % 1.0
    upper = phase < 0.4
    lower = (phase < 0.2) & (np.floor(u * LASH_STRANDS) % 3 == 0)
    mask = np.stack([upper, lower]).astype(np.float32)
    mask.setflags(write=False)  # cached: shared by every caller
    return mask


def lash_opacity(uv: np.ndarray) -> np.ndarray:
    """(N,) opacity of the eyelash mask at (N, 2) texture coordinates (tiles repeat)."""
    col = np.floor(np.mod(uv[:, 0], 1.0) * LASH_MASK_WIDTH).astype(np.int64) % LASH_MASK_WIDTH
    row = (np.mod(uv[:, 1], 1.0) < 0.5).astype(np.int64)
    return lash_mask()[row, col]


def white_balance_gains(scene: Scene, tints: list[np.ndarray]) -> np.ndarray:
    """(3,) RGB gains of the camera's white balance: ``scene.white_balance`` of the way from none to
    neutralising the power-weighted mean light colour (as a camera's auto white balance does)."""
    mean = np.sum(tints, axis=0)
    mean = mean / max(float(mean @ LUMA), 1e-9)
    gains = 1.0 / np.maximum(mean, 1e-3)
    gains = gains / float(gains @ LUMA)
    return (1.0 + scene.white_balance * (gains - 1.0)).astype(np.float32)
