"""Mesh sequences → blend weights: the paper's data conversion (bounded least squares per frame).

For frames ``v_t`` (T, V, 3) and a rig with expression deltas ``A`` (E, V*3) the fit solves

    min_e  sum_t |base + e_t A - v_t|^2  +  lam * sum_t |e_{t-1} - 2 e_t + e_{t+1}|^2,   0 <= e <= 1

where ``base`` is the canonical face plus the actor's identity offsets. With ``smooth == 0`` the
frames decouple: with ``H = A A^T`` (E, E) and ``g_t = A (v_t - base)`` each frame is the box QP
``min 0.5 e^T H e - g_t^T e``, which is exactly the least-squares problem (the normal equations
hold the whole geometry), solved batched by ``boxqp.solve_frames``. With smoothing the frames are
coupled by the second-difference penalty; that is one sparse (block-banded) box QP over all
T*E weights, solved exactly by ``boxqp.solve_sparse`` from the per-frame solution.
``lam = smooth * mean(diag(H))``, so ``smooth`` is dimensionless: at ``smooth = 1`` a unit second
difference costs as much as moving the average blend shape by one unit.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, Sequence

import numpy as np
import scipy.sparse

from ..errors import InputError
from ..io.npz import npz_format, read_typed_npz, write_typed_npz
from . import boxqp
from .performance import Performance

ACTOR_FORMAT = "augment-actor-basis"



class BlendShapeBasis(Protocol):
    """What the fit needs of a rig: ``FaceRig`` and ``ActorBasis`` both have it."""

    name: str
    canonical: np.ndarray  # (V, 3)
    identity_basis: np.ndarray  # (K, V, 3)
    expression_basis: np.ndarray  # (E, V, 3)
    expression_names: tuple[str, ...]


@dataclass(frozen=True)
class FitReport:
    """How well the weights reproduce the meshes (errors are per-vertex Euclidean distances)."""

    mean_error_mm: float
    """Mean over frames and fitted vertices of |fit - mesh|, in millimetres."""
    max_error_mm: float
    """Largest per-vertex distance over all frames, in millimetres."""
    frame_mean_error_mm: np.ndarray
    """(T,) mean per-vertex distance of each frame, in millimetres."""
    seconds: float
    """Wall time of the solve (normal equations, QP, error evaluation)."""
    n_frames: int
    """Frames fitted (T)."""
    n_vertices: int
    """Vertices fitted and measured per frame (all, or the region)."""
    smooth: float
    """The smoothing weight used (0 = independent frames)."""
    condition_number: float
    """Condition number of H = A A^T: how nearly collinear the blend shapes are."""
    at_bounds: float
    """Fraction of fitted weights that sit on a bound."""
    solver: dict[str, Any]
    """Solver statistics (steps, fallbacks, worst KKT violation)."""
    identity_weights: np.ndarray | None = None
    """(K,) identity weights fitted from the neutral frame, when one was given."""
    identity_error_mm: float | None = None
    """Mean per-vertex distance of the identity fit to the neutral frame, in millimetres."""

    @property
    def seconds_per_frame(self) -> float:
        return self.seconds / max(self.n_frames, 1)

    def as_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["frame_mean_error_mm"] = [round(float(v), 6) for v in self.frame_mean_error_mm]
        d["identity_weights"] = None if self.identity_weights is None else self.identity_weights.tolist()
        d["seconds_per_frame"] = self.seconds_per_frame
        return d


@dataclass(frozen=True, eq=False)
class ActorBasis:
    """Per-actor blend shapes built from a mesh sequence (no identity modes, no landmarks known)."""

    name: str
    """Actor or sequence name."""
    canonical: np.ndarray
    """(V, 3) the actor's neutral frame, metres."""
    expression_basis: np.ndarray
    """(E, V, 3) extreme frame minus neutral, metres."""
    expression_names: tuple[str, ...]
    """(E,) the names given in ``extremes``."""
    triangles: np.ndarray
    """(F, 3) int32 triangles of the meshes, or (0, 3) when the source had none."""
    source_frames: tuple[int, ...]
    """(E,) the frame each blend shape was taken from."""

    @property
    def identity_basis(self) -> np.ndarray:
        return np.zeros((0, *self.canonical.shape), dtype=np.float32)

    @property
    def n_expressions(self) -> int:
        return len(self.expression_names)


# ---- the fit -------------------------------------------------------------------------------------
def _base_face(rig: BlendShapeBasis, vertices: np.ndarray, identity: np.ndarray | None,
               neutral_frame: int | None) -> tuple[np.ndarray, np.ndarray | None, float | None]:
    """(V, 3) float64 canonical + identity offsets; fitted identity weights and their error (mm)."""
    canonical = rig.canonical.astype(np.float64)
    k = rig.identity_basis.shape[0]
    if identity is not None and neutral_frame is not None:
        raise InputError("fit_weights: give identity or neutral_frame, not both")
    if identity is None and neutral_frame is None:
        return canonical, None, None
    if identity is not None:
        identity = np.asarray(identity, dtype=np.float64)
        if identity.shape == (k,):
            return canonical + np.tensordot(identity, rig.identity_basis, axes=1), None, None
        if identity.shape == canonical.shape:
            return canonical + identity, None, None
        raise InputError(f"fit_weights: identity must be ({k},) weights or {canonical.shape} offsets, got {identity.shape}")
    if not 0 <= neutral_frame < vertices.shape[0]:
        raise InputError(f"fit_weights: neutral_frame {neutral_frame} outside the {vertices.shape[0]} frames")
    if k == 0:
        return vertices[neutral_frame].astype(np.float64), None, None  # no modes: the frame is the identity
    basis = rig.identity_basis.reshape(k, -1).astype(np.float64)  # (K, V*3)
    target = (vertices[neutral_frame].astype(np.float64) - canonical).ravel()
    weights = np.linalg.solve(basis @ basis.T, basis @ target)  # identity modes are few and well spread
    base = canonical + (weights @ basis).reshape(canonical.shape)
    err = np.linalg.norm(base - vertices[neutral_frame], axis=-1).mean() * 1e3
    return base, weights, float(err)


def _normal_equations(basis: np.ndarray, vertices: np.ndarray, base: np.ndarray, region: np.ndarray | None,
                      chunk: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """H = A A^T (E, E) and G = (v_t - base) A^T (T, E) in float64, over ``region`` vertices."""
    sel = slice(None) if region is None else region
    A = basis[:, sel].reshape(basis.shape[0], -1).astype(np.float64)  # (E, n*3)
    H = A @ A.T
    b = base[sel].reshape(-1)
    G = np.empty((vertices.shape[0], A.shape[0]))
    for s in range(0, vertices.shape[0], chunk):
        frames = vertices[s:s + chunk][:, sel].reshape(-1, A.shape[1]).astype(np.float64)
        G[s:s + chunk] = (frames - b) @ A.T
    return H, G


def _second_difference(t: int) -> scipy.sparse.csr_matrix:
    """(T-2, T) rows [1, -2, 1]: the discrete second derivative of a sequence."""
    n = max(t - 2, 0)
    return scipy.sparse.diags([np.ones(n), -2 * np.ones(n), np.ones(n)], [0, 1, 2], shape=(n, t), format="csr")


RIDGE = 1e-9
"""Relative ridge added when shapes are linearly dependent (the built-in head's eyeLookIn/Out are
exact opposites): it picks the smallest-weight minimiser and changes the fit by ~1e-9 of its scale."""


def _definite(H: np.ndarray) -> np.ndarray:
    """H itself when it is positive definite, else H + RIDGE * mean(diag H) * I (which is)."""
    try:
        np.linalg.cholesky(H)
        return H
    except np.linalg.LinAlgError:
        return H + RIDGE * float(np.diag(H).mean()) * np.eye(H.shape[0])


def solve_weights(H: np.ndarray, G: np.ndarray, smooth: float, bounds: tuple[float, float]
                  ) -> tuple[np.ndarray, dict[str, Any]]:
    """(T, E) weights from the normal equations; exact bounded least squares (see module doc)."""
    lo, hi = bounds
    H = _definite(H)
    weights, stats = boxqp.solve_frames(H, G, lo, hi)
    if smooth > 0 and G.shape[0] > 2:
        t, e = G.shape
        lam = smooth * float(np.diag(H).mean())
        D = _second_difference(t)
        Q = scipy.sparse.kron(scipy.sparse.identity(t), H) + lam * scipy.sparse.kron(D.T @ D, scipy.sparse.identity(e))
        x, coupled = boxqp.solve_sparse(Q, G.ravel(), weights.ravel(), lo, hi)
        weights = x.reshape(t, e)
        stats = {"per_frame": stats, "coupled": coupled, "lambda": lam}
    return weights, stats


def fit_weights(rig: BlendShapeBasis, vertices: np.ndarray, identity: np.ndarray | None = None,
                smooth: float = 0.0, bounds: tuple[float, float] = (0.0, 1.0), neutral_frame: int | None = None,
                region: Sequence[int] | np.ndarray | None = None) -> tuple[np.ndarray, FitReport]:
    """Blend weights (T, E) float32 that reproduce ``vertices`` (T, V, 3, metres) on ``rig``, and a report.

    identity: the actor's (K,) identity weights or (V, 3) offsets from the canonical face; or
    neutral_frame: index of an expression-neutral frame to fit identity weights to first (least
    squares on the identity modes; a rig without modes takes that frame as its base).
    region: vertex indices to fit and measure on (default: all vertices).
    """
    vertices = np.asarray(vertices)
    v = rig.canonical.shape[0]
    if vertices.ndim != 3 or vertices.shape[1:] != (v, 3):
        raise InputError(f"fit_weights: vertices must be (T, {v}, 3) for rig {rig.name!r}, got {vertices.shape}")
    if not np.isfinite(vertices).all():
        raise InputError("fit_weights: vertices have NaN or infinite values")
    if smooth < 0 or bounds[0] >= bounds[1]:
        raise InputError(f"fit_weights: need smooth >= 0 and bounds low < high, got {smooth}, {bounds}")
    t0 = time.perf_counter()
    region_idx = None if region is None else np.asarray(region, dtype=np.int64)
    base, id_weights, id_err = _base_face(rig, vertices, identity, neutral_frame)
    H, G = _normal_equations(rig.expression_basis, vertices, base, region_idx)
    t1 = time.perf_counter()
    weights, stats = solve_weights(H, G, smooth, bounds)
    t2 = time.perf_counter()
    errors = fit_errors(rig, vertices, base, weights, region_idx)  # (T, n) metres
    seconds = time.perf_counter() - t0
    stats["seconds"] = {"normal_equations": t1 - t0, "qp": t2 - t1, "errors": seconds - (t2 - t0)}
    eig = np.linalg.eigvalsh(H)
    report = FitReport(
        mean_error_mm=float(errors.mean() * 1e3), max_error_mm=float(errors.max() * 1e3),
        frame_mean_error_mm=errors.mean(axis=1) * 1e3, seconds=seconds, n_frames=int(vertices.shape[0]),
        n_vertices=int(errors.shape[1]), smooth=float(smooth), condition_number=float(eig[-1] / max(eig[0], 1e-300)),
        at_bounds=float(np.mean((weights <= bounds[0]) | (weights >= bounds[1]))), solver=stats,
        identity_weights=id_weights, identity_error_mm=id_err)
    return weights.astype(np.float32), report


def fit_errors(rig: BlendShapeBasis, vertices: np.ndarray, base: np.ndarray, weights: np.ndarray,
               region: np.ndarray | None = None, chunk: int = 256) -> np.ndarray:
    """(T, n) per-vertex distances in metres between ``base + weights A`` and ``vertices``.

    float32 is enough here (the meshes are float32: ~1e-8 m resolution) and twice as fast.
    """
    sel = slice(None) if region is None else region
    basis = rig.expression_basis[:, sel]
    A = basis.reshape(basis.shape[0], -1).astype(np.float32, copy=False)  # (E, n*3)
    b = base[sel].reshape(-1).astype(np.float32)
    out = []
    for s in range(0, vertices.shape[0], chunk):
        diff = weights[s:s + chunk].astype(np.float32) @ A  # (c, n*3)
        diff += b
        diff -= vertices[s:s + chunk][:, sel].reshape(diff.shape)
        np.square(diff, out=diff)
        out.append(np.sqrt(diff.reshape(diff.shape[0], -1, 3).sum(-1)))
    return np.concatenate(out)


def weights_to_performance(weights: np.ndarray, rig: BlendShapeBasis, fps: float, source: str) -> Performance:
    """A Performance of fitted weights at a fixed rate, tied to the rig's fingerprint when it has one."""
    fingerprint = rig.fingerprint() if hasattr(rig, "fingerprint") else None
    times = np.arange(weights.shape[0], dtype=np.float64) / fps
    return Performance(weights=np.asarray(weights, np.float32), names=tuple(rig.expression_names), times=times,
                       fps=float(fps), source=source, rig_fingerprint=fingerprint)


# ---- per-actor blend shapes ------------------------------------------------------------------------
def build_blendshapes_from_extremes(vertices: np.ndarray, extremes: dict[str, int], neutral_frame: int = 0,
                                    name: str = "actor", triangles: np.ndarray | None = None) -> ActorBasis:
    """Per-actor blend shapes when no rig exists (COMA-style): shape ``k`` = frame ``extremes[k]`` - neutral.

    vertices: (T, V, 3) metres; extremes: {shape name: frame index}, e.g. {"jawOpen": 40}.
    Fitting the sequence with the result gives weight 1 on each chosen frame by construction and
    in-between weights elsewhere.
    """
    vertices = np.asarray(vertices)
    t = vertices.shape[0]
    if vertices.ndim != 3 or vertices.shape[2] != 3:
        raise InputError(f"build_blendshapes_from_extremes: vertices must be (T, V, 3), got {vertices.shape}")
    if not extremes:
        raise InputError("build_blendshapes_from_extremes: extremes is empty; expected {shape name: frame index}")
    bad = {k: f for k, f in extremes.items() if not isinstance(f, (int, np.integer)) or not 0 <= f < t}
    if bad or not 0 <= neutral_frame < t:
        raise InputError(f"build_blendshapes_from_extremes: frame indices {bad or neutral_frame} are not in 0..{t - 1}")
    if neutral_frame in extremes.values():
        raise InputError(f"build_blendshapes_from_extremes: the neutral frame {neutral_frame} is also an extreme")
    neutral = vertices[neutral_frame].astype(np.float32)
    names = tuple(extremes)
    deltas = np.stack([vertices[extremes[n]].astype(np.float32) - neutral for n in names])
    flat = deltas.reshape(len(names), -1).astype(np.float64)
    gram = flat @ flat.T
    if np.linalg.matrix_rank(gram, tol=1e-12 * max(float(np.trace(gram)), 1e-30)) < len(names):
        raise InputError(f"build_blendshapes_from_extremes: the extreme frames {dict(extremes)} are linearly "
                         "dependent (a repeated or neutral-looking frame?)")
    tri = np.zeros((0, 3), np.int32) if triangles is None else np.asarray(triangles, np.int32)
    return ActorBasis(name=name, canonical=neutral, expression_basis=deltas, expression_names=names,
                      triangles=tri, source_frames=tuple(int(extremes[n]) for n in names))


def save_actor_basis(basis: ActorBasis, path: Path | str) -> Path:
    """Write an ActorBasis as one ``.npz`` (plain arrays + JSON header), atomically."""
    header = {"format": ACTOR_FORMAT, "version": 1, "name": basis.name,
              "expression_names": list(basis.expression_names), "source_frames": list(basis.source_frames)}
    arrays = {"canonical": basis.canonical, "expression_basis": basis.expression_basis, "triangles": basis.triangles}
    return write_typed_npz(path, header, arrays, "actor basis file")


def load_actor_basis(path: Path | str) -> ActorBasis:
    """An ActorBasis written by ``save_actor_basis``; errors name the file and what is wrong."""
    header, data = read_typed_npz(path, ACTOR_FORMAT, 1, "actor basis file")
    return ActorBasis(name=header["name"], canonical=data["canonical"], expression_basis=data["expression_basis"],
                      expression_names=tuple(header["expression_names"]), triangles=data["triangles"],
                      source_frames=tuple(header["source_frames"]))


def is_actor_basis(path: Path | str) -> bool:
    """Whether ``path`` is an ``.npz`` written by ``save_actor_basis`` (rather than a native rig)."""
    return npz_format(path) == ACTOR_FORMAT
