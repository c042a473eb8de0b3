"""Decoded motion brought into the rig's bounded expression space (``performance.bounded``) and to the
real takes' per-channel dynamics (``performance.dynamics``).

Each decoded frame is read back as expression weights by least squares about the identity's rest face
(``e_ls``); ``sampling.dynamics.DynamicsFilter`` may reshape those trajectories; the result is then
projected onto the box [0, 1] in the metric of the rig's shapes plus a weight-space term
(``e_b``: the bounded weights whose mesh is nearest to the target's, with ``BOX_RIDGE``; a box QP
solved by coordinate descent), and the mesh is moved by
``A (e_b - e_ls)``. What the decode holds outside the expression space (the least-squares residual,
orthogonal to every shape) is kept, so a fit of the result gives ``e_b`` back.

Portable: the normal equations go through ``portable.exact_matmul`` (exact integer sums), the
Cholesky factor and its triangular solves, the coordinate-descent sweeps and the mesh update are
elementwise operations in a fixed order, with a fixed number of sweeps: the same bits on every CPU
and thread count.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from .. import portable
from ..rig.model import FaceRig
from ..sampling.dynamics import DynamicsFilter, load_dynamics_statistics

SWEEPS = 200
"""Coordinate-descent sweeps over all shapes of the box QP (started from the clipped target)."""
RIDGE = 1e-9
"""Relative ridge of the normal equations: the built-in head's eyeLookIn/Out are exact opposites."""
BOX_RIDGE = 1.0
"""Weight-space term of the box QP, × the mean diagonal of H. Without it the projection makes up for
a clipped shape with correlated ones frame by frame (jawLeft/jawRight then jitter at 2-4x the real
velocity, issue 25); with it a clipped channel mostly stays clipped (0.02 mm more mesh change on an
ICT sample)."""
CHUNK = 256
"""Frames per pass over the meshes (memory stays bounded on long sequences)."""


@dataclass(frozen=True, eq=False)
class WeightLayerResult:
    """What the layer did to one sequence."""

    vertices: np.ndarray
    """(T, V, 3) float32 meshes."""
    decoded_weights: np.ndarray
    """(T, E) float64 least-squares expression weights of the decoded meshes."""
    weights: np.ndarray
    """(T, E) float64 weights of the output meshes (bounded when the layer bounds)."""
    change_mm: np.ndarray
    """(T,) mean per-vertex distance between decoded and output meshes, millimetres."""
    gains: np.ndarray | None = None
    """(B, E) the dynamics filter's overall band gains (``DynamicsFilter.filter``), None without it."""


def normal_matrix(rig: FaceRig) -> np.ndarray:
    """(E, E) float64 H = A Aᵀ of the rig's expression deltas A (E, 3V), plus ``RIDGE`` × mean diag."""
    a = np.asarray(rig.expression_basis, np.float64).reshape(rig.n_expressions, -1)
    h = portable.exact_matmul(a, a.T)
    return h + RIDGE * float(portable.mean_axis(np.diag(h))) * np.eye(len(h))


def box_matrix(h: np.ndarray) -> np.ndarray:
    """(E, E) metric of the box QP: ``h`` plus ``BOX_RIDGE`` × its mean diagonal."""
    return h + BOX_RIDGE * float(portable.mean_axis(np.diag(h))) * np.eye(len(h))


def projections(rig: FaceRig, vertices: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """(T, E) float64 G = (v_t - rest) Aᵀ for (T, V, 3) meshes about the (V, 3) rest face."""
    a_t = portable.fixed_right_operand(np.asarray(rig.expression_basis, np.float64).reshape(rig.n_expressions, -1).T)
    rest = np.asarray(rest, np.float64).reshape(-1)
    out = np.empty((len(vertices), rig.n_expressions))
    for s in range(0, len(vertices), CHUNK):
        off = np.asarray(vertices[s:s + CHUNK], np.float64).reshape(-1, rest.size) - rest
        out[s:s + CHUNK] = portable.exact_matmul(off, a_t)
    return out


def solve_normal(h: np.ndarray, g: np.ndarray) -> np.ndarray:
    """(T, E) solutions e of e H = g_t for each row of (T, E) ``g`` (Cholesky, fixed-order substitution)."""
    low = portable.cholesky_psd(h, rel_tol=0.0)
    n = len(h)
    y = np.empty_like(g)
    for i in range(n):
        acc = g[:, i].copy()
        for k in range(i):
            acc -= low[i, k] * y[:, k]
        y[:, i] = acc / low[i, i]
    x = np.empty_like(g)
    for i in range(n - 1, -1, -1):
        acc = y[:, i].copy()
        for k in range(i + 1, n):
            acc -= low[k, i] * x[:, k]
        x[:, i] = acc / low[i, i]
    return x


def box_project(h: np.ndarray, target: np.ndarray, lo: float = 0.0, hi: float = 1.0, sweeps: int = SWEEPS
                ) -> np.ndarray:
    """(T, E) weights in [lo, hi] minimising (e - target) H (e - target)ᵀ per frame, for (T, E) ``target``.

    Coordinate descent from the clipped target, shapes in index order, ``sweeps`` times; the gradient
    (e - target) H is kept up to date one column at a time, so every step is elementwise. Frames
    already inside the box are their own solution and are left out of the sweeps.
    """
    e = np.clip(target, lo, hi)
    rows = np.flatnonzero(np.any(e != target, axis=1))
    if len(rows):
        e[rows] = _descend(h, target[rows], e[rows], lo, hi, sweeps)
    return e


def _descend(h: np.ndarray, target: np.ndarray, e: np.ndarray, lo: float, hi: float, sweeps: int) -> np.ndarray:
    grad = portable.exact_matmul(e - target, h)  # (T, E)
    diag = np.diag(h).copy()
    for _ in range(sweeps):
        for i in range(h.shape[0]):
            new = np.clip(e[:, i] - grad[:, i] / diag[i], lo, hi)
            step = new - e[:, i]
            e[:, i] = new
            grad += step[:, None] * h[i][None, :]
    return e


def move_meshes(rig: FaceRig, vertices: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((T, V, 3) float32 ``vertices`` + Σ_e delta_te A_e, (T,) mean per-vertex move in mm)."""
    out = np.empty(np.shape(vertices), np.float32)
    moved = np.empty(len(vertices))
    for s in range(0, len(vertices), CHUNK):
        d = portable.lincomb(delta[s:s + CHUNK], rig.expression_basis, dtype=np.float64)  # (t, V, 3)
        out[s:s + CHUNK] = (np.asarray(vertices[s:s + CHUNK], np.float64) + d).astype(np.float32)
        moved[s:s + CHUNK] = portable.mean_axis(portable.norm(d, axis=-1), axis=1) * 1e3
    return out, moved


def apply_weight_layer(rig: FaceRig, vertices: np.ndarray, rest: np.ndarray, bounded: bool,
                       dynamics: DynamicsFilter | None = None, fps: float = 30.0, hold: np.ndarray | None = None
                       ) -> WeightLayerResult:
    """(T, V, 3) meshes with bounded weights (``bounded``) and/or filtered dynamics (``dynamics``: a
    ``sampling.dynamics.DynamicsFilter``, or None to keep the decoded trajectories), with the (E,)
    weights ``hold`` added to every frame before the bound (``sampling.expression_hold``); see the module."""
    h = normal_matrix(rig)
    decoded = solve_normal(h, projections(rig, vertices, rest))
    target, gains = (decoded, None) if dynamics is None else dynamics.filter(decoded, fps)
    if hold is not None:
        target = target + np.asarray(hold, np.float64)[None, :]
    weights = box_project(box_matrix(h), target) if bounded else target
    out, moved = move_meshes(rig, vertices, weights - decoded)
    return WeightLayerResult(out, decoded, weights, moved, gains)


def dynamics_filter(rig: FaceRig) -> DynamicsFilter:
    """The shipped real dynamics, for the rig's expression channels."""
    return DynamicsFilter(tuple(rig.expression_names), _statistics())


@lru_cache(maxsize=1)
def _statistics() -> Any:
    return load_dynamics_statistics()


def weight_summary(result: WeightLayerResult | None, bounded: bool, dynamics: DynamicsFilter | None
                   ) -> dict[str, Any] | None:
    """JSON-ready record of the layer for meta.json (None: the decoded meshes were kept)."""
    if result is None:
        return None
    w = result.decoded_weights
    return {"bounded": bounded, "dynamics": None if dynamics is None else dynamics.summary(result.gains),
            "decoded_inside_m0_02_1_02": round(float(np.mean((w >= -0.02) & (w <= 1.02))), 6),
            "change_mm_mean": round(float(portable.mean_axis(result.change_mm)), 5),
            "change_mm_max": round(float(np.max(result.change_mm)), 5)}
