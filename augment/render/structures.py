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


def opening_columns(seg: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(8,) bool: the pixel column of inner-lip point 60 + i of the (68, 2) ``uv`` holds mouth pixels
    (6, 7, 8) between the outer lips' top (51) and bottom (57) rows, i.e. the mouth is open there."""
    top, bottom = int(np.floor(uv[51, 1])), int(np.ceil(uv[57, 1])) + 1
    cols = np.floor(uv[60:68, 0]).astype(int)
    band = np.isin(seg[max(top, 0):max(bottom, 0)], MOUTH)
    return np.array([0 <= c < seg.shape[1] and bool(band[:, c].any()) for c in cols])


BROW_REACH_IOD = 0.15
"""How far (a fraction of the image IOD, outer eye corners 36-45) a brow point looks up or down its
column for the brow's centre line."""
MOUTH_REACH_IOD = 0.15
"""How far an inner-lip pair's midpoint looks up or down for the mouth opening."""
LIP_PAIRS = ((61, 67), (62, 66), (63, 65))
"""Upper and lower inner-lip points that meet on the seam when the mouth is closed."""


def _mouth_run(seg: np.ndarray, col: int, mid: float, reach: float) -> tuple[int, int] | None:
    """The run of mouth pixels in column ``col`` that overlaps ``mid`` ± ``reach`` rows with its middle
    nearest to ``mid``, or None."""
    if not (0 <= col < seg.shape[1]):
        return None
    runs = [r for r in column_runs(np.isin(seg[:, col], MOUTH)) if r[0] <= mid + reach and r[1] >= mid - reach]
    return min(runs, key=lambda r: abs(0.5 * (r[0] + r[1]) - mid)) if runs else None


def on_structures(uv: np.ndarray, fixed: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """(68, 2) float32 2D-convention landmarks ``uv`` with the brows and the inner lips moved onto
    what the (H, W) segmentation ``seg`` shows; ``fixed`` (68, 2) are the fixed vertices' pixels.

    - brow points 17-26 go up or down their column onto the brow's centre line where strand brows
      (class 13) are drawn; painted brows are centred on the landmarks already (``regions.brow_weight``);
    - an upper inner-lip point (61-63) whose column crosses the mouth opening goes to the opening's
      top edge, a lower one (65-67) to its bottom edge; where neither point of a pair sees an opening
      (the lips meet) both go to their midpoint, on the seam;
    - a corner (60, 64) whose column crosses the opening goes to the nearest lips/mouth pixel edge.
    """
    out = np.array(uv, np.float32)
    d = fixed[36].astype(np.float64) - fixed[45].astype(np.float64)
    iod = float(np.sqrt(d[0] * d[0] + d[1] * d[1]))
    rows = brow_centre_rows(seg, out[17:27], BROW_REACH_IOD * iod)
    ok = np.isfinite(rows)
    out[17:27, 1][ok] = rows[ok]
    reach = MOUTH_REACH_IOD * iod
    for up, lo in LIP_PAIRS:
        mid = 0.5 * (float(uv[up, 1]) + float(uv[lo, 1]))
        runs = [_mouth_run(seg, int(np.floor(uv[i, 0])), mid, reach) for i in (up, lo)]
        if runs[0] is None and runs[1] is None:
            out[up] = out[lo] = 0.5 * (uv[up].astype(np.float64) + uv[lo].astype(np.float64))
            continue
        if runs[0] is not None:
            out[up, 1] = runs[0][0]
        if runs[1] is not None:
            out[lo, 1] = runs[1][1]
    edge = lip_edge_points(seg)
    for i in (60, 64):
        mid = float(uv[i, 1])
        if len(edge) and _mouth_run(seg, int(np.floor(uv[i, 0])), mid, reach) is not None:
            gap = (edge[:, 0] - uv[i, 0]) ** 2 + (edge[:, 1] - uv[i, 1]) ** 2
            out[i] = edge[int(np.argmin(gap))]
    return out
