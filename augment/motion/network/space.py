"""Output space of the motion networks: per-vertex offsets from the canonical face ↔ coefficients.

``OutputSpace`` maps per-vertex offsets from the canonical face to the network's coefficients.
``direct``: all V×3 coordinates. ``basis``: coefficients of an orthonormal basis of
span(identity_basis ∪ expression_basis), computed by SVD from the rig when the model is built
(float64, sign-fixed, so it is the same on every load); exact for any rig-generated mesh, and it
keeps the identity encoder's input layer and the shape decoder's last layer small for ICT
(26,719 vertices). The basis lives in non-persistent buffers: checkpoints hold no rig geometry.
Coefficients are scaled so that ``sum(Δc²) = offset_scale² · mean_v |Δx_v|²`` in both modes.

Also the fixed whitening map of the identity encoder's input (``MotionConfig.identity_whiten``).
"""

from __future__ import annotations

import math
import weakref

import numpy as np
import torch
from torch import nn

from ...rig.model import FaceRig


class OutputSpace(nn.Module):
    """Offsets (..., V, 3) in metres ↔ coefficients (..., C) in network units; rig data as buffers."""

    def __init__(self, rig: FaceRig, mode: str, offset_scale: float, mix: np.ndarray | None = None) -> None:
        super().__init__()
        self.mode = mode
        self.n_vertices = rig.n_vertices
        self.offset_scale = float(offset_scale)
        self.register_buffer("canonical", torch.from_numpy(rig.canonical.astype(np.float32)), persistent=False)
        if mode not in ("basis", "direct"):
            raise ValueError(f"unknown output mode {mode!r}")
        basis, mix = rig_span_basis(rig, mix) if mode == "basis" else (None, np.zeros((0, 0)))  # (R, V*3) rows
        # The basis as combinations of the rig's own modes (R, K+E): saved with the weights so every
        # load rebuilds exactly this basis. A fresh eigendecomposition is not unique where singular
        # values repeat (mirror-symmetric L/R shapes) and then depends on the BLAS thread count.
        self.register_buffer("mix", torch.from_numpy(np.ascontiguousarray(mix, np.float64)))
        self.coeff_gain = self.offset_scale / math.sqrt(rig.n_vertices) if basis is not None else self.offset_scale
        self.register_buffer("basis", torch.from_numpy(basis.astype(np.float32)) if basis is not None else torch.zeros(0),
                             persistent=False)
        ident_c, expr_c = weight_tables(rig, basis, mix)
        # (K, C) and (E, C): rig weights straight to coefficients, so training never builds meshes.
        self.register_buffer("identity_coeffs", torch.from_numpy(ident_c * self.coeff_gain), persistent=False)
        self.register_buffer("expression_coeffs", torch.from_numpy(expr_c * self.coeff_gain), persistent=False)

    @property
    def n_coeffs(self) -> int:
        return int(self.identity_coeffs.shape[1])

    def encode(self, offsets: torch.Tensor) -> torch.Tensor:
        """(..., V, 3) metres → (..., C); the orthogonal projection onto the basis in ``basis`` mode."""
        flat = offsets.flatten(-2)
        if self.mode == "basis":
            flat = flat @ self.basis.T
        return flat * self.coeff_gain

    def decode(self, coeffs: torch.Tensor) -> torch.Tensor:
        """(..., C) → (..., V, 3) offsets in metres."""
        flat = coeffs.float() / self.coeff_gain
        if self.mode == "basis":
            flat = flat @ self.basis
        return flat.unflatten(-1, (self.n_vertices, 3))

    def sq_error(self, pred: torch.Tensor, target: torch.Tensor, metric: torch.Tensor | None = None
                 ) -> torch.Tensor:
        """(..., C) pair → (...) mean over vertices of the squared per-vertex distance, network units².
        ``metric`` (from ``vertex_metric``): the same mean with per-vertex weights."""
        d = pred.float() - target.float()
        if metric is None:
            sq = d.square().sum(-1)
        elif self.mode == "basis":
            sq = ((d @ metric) * d).sum(-1)  # Δc · (B W Bᵀ) Δc = Σ_v w_v |Δx_v|² (B orthonormal)
        else:
            sq = (d.square() * metric).sum(-1)
        return sq if self.mode == "basis" else sq / self.n_vertices

    def vertex_metric(self, weights: np.ndarray) -> torch.Tensor:
        """What ``sq_error`` needs to weight vertex v by ``weights`` (V,) / their mean: (C, C) B W Bᵀ in
        ``basis`` mode, the (V·3,) diagonal in ``direct`` mode. Exact for offsets inside the basis's span,
        which every training target is."""
        w = np.asarray(weights, np.float64)
        if w.shape != (self.n_vertices,) or not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
            raise ValueError(f"vertex weights must be ({self.n_vertices},), finite, >= 0 and not all 0")
        w3 = torch.from_numpy(np.repeat(w / w.mean(), 3)).to(self.identity_coeffs.device)
        if self.mode != "basis":
            return w3.float()
        basis = self.basis.double()
        return ((basis * w3) @ basis.T).float()


_BASIS_CACHE: "weakref.WeakKeyDictionary[FaceRig, tuple[np.ndarray, np.ndarray]]" = weakref.WeakKeyDictionary()


def rig_span_basis(rig: FaceRig, mix: np.ndarray | None = None, rel_tol: float = 1e-6
                   ) -> tuple[np.ndarray, np.ndarray]:
    """((R, V*3) float64 orthonormal basis of span(identity_basis ∪ expression_basis), (R, K+E) mix).

    ``basis = mix @ stacked modes``. With ``mix`` given (from a checkpoint) the basis is rebuilt
    from it exactly. Otherwise it is computed from the (K+E, K+E) Gram matrix (an SVD of the wide
    (K+E, V*3) matrix takes ~15 s for ICT; this ~0.5 s) with one re-orthonormalisation pass;
    directions whose singular value is below ``rel_tol`` × the largest are dropped, and each
    vector's sign is fixed so that its largest-magnitude entry is positive. Cached per rig.
    """
    stacked = np.concatenate([rig.identity_basis.reshape(rig.n_identity, -1),
                              rig.expression_basis.reshape(rig.n_expressions, -1)]).astype(np.float64)
    if mix is not None:
        mix = np.asarray(mix, np.float64)
        if mix.ndim != 2 or mix.shape[1] != stacked.shape[0]:
            raise ValueError(f"output-space mix must be (R, {stacked.shape[0]}), got {mix.shape}")
        return mix @ stacked, mix
    if rig in _BASIS_CACHE:
        return _BASIS_CACHE[rig]
    w1 = _orthonormal_mix(stacked, rel_tol)      # (R, K+E): w1 @ stacked is orthonormal
    w2 = _orthonormal_mix(w1 @ stacked, 1e-3)    # second pass: orthonormal to float64 round-off
    mix = w2 @ w1
    basis = mix @ stacked
    pivot = np.abs(basis).argmax(axis=1)
    sign = np.sign(basis[np.arange(len(basis)), pivot])[:, None]
    _BASIS_CACHE[rig] = (basis * sign, mix * sign)
    return _BASIS_CACHE[rig]


_TABLE_CACHE: "weakref.WeakKeyDictionary[FaceRig, dict[bytes, tuple[np.ndarray, np.ndarray]]]" = \
    weakref.WeakKeyDictionary()


def weight_tables(rig: FaceRig, basis: np.ndarray | None, mix: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(K, C) and (E, C) float32 unscaled coefficients of the identity and expression modes
    (their projections onto ``basis``, or the flat offsets when ``basis`` is None).

    Cached per rig *and* basis (keyed by ``mix``, which determines the basis): checkpoints of one
    rig may hold different bases (``rig_span_basis``), and one process may load several of them.
    Without ``mix`` nothing is cached.
    """
    ident = rig.identity_basis.reshape(rig.n_identity, -1)
    expr = rig.expression_basis.reshape(rig.n_expressions, -1)
    if basis is None:
        return ident.astype(np.float32), expr.astype(np.float32)
    key = None if mix is None else np.ascontiguousarray(mix, np.float64).tobytes()
    cached = _TABLE_CACHE.setdefault(rig, {})
    if key is None or key not in cached:
        tables = ((ident.astype(np.float64) @ basis.T).astype(np.float32),
                  (expr.astype(np.float64) @ basis.T).astype(np.float32))
        if key is None:
            return tables
        cached[key] = tables
    return cached[key]


def _orthonormal_mix(rows: np.ndarray, rel_tol: float) -> np.ndarray:
    """(R, N) W such that W @ rows is an orthonormal basis of the row span (principal directions first)."""
    vals, vecs = np.linalg.eigh(rows @ rows.T)
    order = np.argsort(vals)[::-1]
    vals, vecs = vals[order], vecs[:, order]
    keep = vals > (rel_tol ** 2) * vals[0]
    return (vecs[:, keep] / np.sqrt(vals[keep])).T


def identity_whitening(identity_coeffs: np.ndarray, rel_tol: float = 1e-6
                       ) -> tuple[np.ndarray, np.ndarray, float]:
    """The whitening map W of (K, C) identity coefficients A (rows: the coefficients of one unit
    identity weight each), in factors ``(dirs (C, K), gain (K,), floor)``:
    ``x @ W = floor * x + ((x @ dirs) * gain) @ dirs.T``. ``(a @ A) @ W`` has unit variance along
    every identity direction for a ~ N(0, I); directions outside span(A) are scaled by
    ``floor`` = 1 / (largest singular value), never amplified. Factors, not the (C, C) matrix, since
    C is 3V with direct output. Columns of modes below ``rel_tol`` of the largest have gain 0."""
    a = np.asarray(identity_coeffs, np.float64)
    _, s, vt = np.linalg.svd(a, full_matrices=False)   # s: (min(K, C),)
    keep = s > rel_tol * s[0]
    dirs = np.zeros((a.shape[1], a.shape[0]))
    gain = np.zeros(a.shape[0])
    dirs[:, :keep.sum()] = vt[keep].T
    gain[:keep.sum()] = 1.0 / s[keep] - 1.0 / s[0]
    return dirs, gain, float(1.0 / s[0])


def dense_whitening(dirs: np.ndarray, gain: np.ndarray, floor: float) -> np.ndarray:
    """(C, C) matrix of ``identity_whitening``'s factors (small C only: checks)."""
    return floor * np.eye(dirs.shape[0]) + (dirs * gain) @ dirs.T
