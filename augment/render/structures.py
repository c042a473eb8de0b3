"""Where the brows and the inner lips are in a label pass's segmentation (pure numpy).

These find the visible structures that 2D annotators click, in a (H, W) uint8 segmentation image
(``render.labels`` classes), in pixel coordinates (pixel centres at integer + 0.5):

- the lips' inner edge: every pixel edge between a lips pixel (class 2) and a mouth pixel (teeth 6,
  gums and tongue 7, mouth interior 8);
- the brow's centre line: in a pixel column, the midpoint between the top edge and the bottom edge of
  a run of eyebrow-strand pixels (class 13). Strand brows are often sparse, so a run bridges gaps of
  up to ``BROW_GAP_PX`` non-brow pixels.

Both are integer searches over the image followed by one halving, so their results are the same bits
on every machine.
"""

from __future__ import annotations

import numpy as np

LIPS, MOUTH, BROW = 2, (6, 7, 8), 13
BROW_GAP_PX = 2
"""Non-brow pixels a brow run may bridge within one column (strands leave skin between them)."""


def lip_edge_points(seg: np.ndarray) -> np.ndarray:
    """(M, 2) midpoints of the pixel edges between a lips pixel and a mouth pixel of ``seg`` (H, W)."""
    lips, mouth = seg == LIPS, np.isin(seg, MOUTH)
    pts = [np.zeros((0, 2))]
    for a, b in ((lips, mouth), (mouth, lips)):
        ys, xs = np.nonzero(a[:, :-1] & b[:, 1:])
        pts.append(np.stack([xs + 1.0, ys + 0.5], 1))
        ys, xs = np.nonzero(a[:-1, :] & b[1:, :])
        pts.append(np.stack([xs + 0.5, ys + 1.0], 1))
    return np.concatenate(pts)


def column_runs(column: np.ndarray, gap: int = 0) -> list[tuple[int, int]]:
    """[(first row, last row + 1)] of the runs of True in the (H,) bool ``column``, top first, runs
    closer than ``gap`` + 1 rows joined."""
    rows = np.flatnonzero(column)
    if len(rows) == 0:
        return []
    breaks = np.flatnonzero(np.diff(rows) > gap + 1)
    starts = np.concatenate([[rows[0]], rows[breaks + 1]])
    ends = np.concatenate([rows[breaks], [rows[-1]]]) + 1
    return [(int(s), int(e)) for s, e in zip(starts, ends)]


def brow_centre_rows(seg: np.ndarray, points: np.ndarray, reach_px: float) -> np.ndarray:
    """(N,) row coordinate of the brow's centre line in the column of each of the (N, 2) ``points``:
    the middle of the brow run (class 13) in that column nearest to the point, among runs whose
    middle lies within ``reach_px`` of it; NaN where there is none (no strand brows, or off image)."""
    h, w = seg.shape
    out = np.full(len(points), np.nan)
    for i, (u, v) in enumerate(np.asarray(points, np.float64)):
        col = int(np.floor(u))
        if not (0 <= col < w):
            continue
        mids = [0.5 * (s + e) for s, e in column_runs(seg[:, col] == BROW, BROW_GAP_PX)]
        near = [m for m in mids if abs(m - v) <= reach_px]
        if near:
            out[i] = min(near, key=lambda m: abs(m - v))
    return out
