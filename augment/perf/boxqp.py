"""Solvers for box-constrained convex quadratic programs (pure numpy/scipy functions).

Both solve ``min_x 0.5 x^T Q x - b^T x  subject to  lo <= x <= hi`` with ``Q`` positive definite, by
Bertsekas' projected Newton method (1982): variables at a bound whose gradient pushes outward
(the epsilon-binding set) take a scaled-gradient step, the others an exact Newton step on their
block of ``Q``, and an Armijo search runs along the projection arc. Once the binding set is the
optimal active set the Newton step lands on the exact minimiser, so the methods stop on a KKT
check (relative violation <= tol, ~1e-10) rather than on an iteration count. The simpler
primal-dual active-set method was tried first and cycles on ICT's normal equations (they are not
an M-matrix; cond ~7e4), which is why the line search is there.

- ``solve_frames``: many independent E-dim problems sharing ``Q`` (one per frame), batched; the rare
  frame not converged in ``_MAX_STEPS`` is re-solved exactly by scipy's BVLS.
- ``solve_sparse``: one large problem with a sparse ``Q`` (frames coupled by temporal smoothing);
  each Newton step is one sparse LU solve. Not converged in ``_MAX_STEPS`` → L-BFGS-B polishes it
  (approximate; reported in the stats as ``fallback``).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg

_MAX_STEPS = 50


def kkt_violation(x: np.ndarray, grad: np.ndarray, lo: float, hi: float, scale: float) -> np.ndarray:
    """Per-row worst violation of the KKT conditions, relative to ``scale`` (gradient ``Qx - b``)."""
    at_lo = x <= lo + 1e-12
    at_hi = x >= hi - 1e-12
    wrong = np.where(at_lo, np.maximum(-grad, 0.0), np.where(at_hi, np.maximum(grad, 0.0), np.abs(grad)))
    infeasible = np.maximum(lo - x, 0.0) + np.maximum(x - hi, 0.0)
    return (wrong / scale + infeasible).reshape(x.shape[0], -1).max(axis=1)


def _binding(x: np.ndarray, grad: np.ndarray, lo: float, hi: float, scale: float) -> np.ndarray:
    """Bertsekas' epsilon-binding set: at (or within eps of) a bound with the gradient pushing out."""
    step = np.clip(x - grad / scale, lo, hi) - x
    eps = np.minimum(1e-3, np.abs(step).max(axis=-1, keepdims=True))
    return ((x <= lo + eps) & (grad > 0)) | ((x >= hi - eps) & (grad < 0))


def solve_frames(Q: np.ndarray, B: np.ndarray, lo: float = 0.0, hi: float = 1.0, tol: float = 1e-10
                 ) -> tuple[np.ndarray, dict]:
    """(N, E) minimisers for right-hand sides ``B`` (N, E) sharing the (E, E) matrix ``Q``.

    Bertsekas' projected Newton method, batched over frames: a Newton step on the free variables,
    a scaled-gradient step on the binding ones, and an Armijo search along the projection arc.
    Returns the solution and stats: steps taken, frames that needed the scipy fallback, and the
    worst KKT violation (gradient relative to mean diag(Q)).
    """
    n, e = B.shape
    scale = float(np.abs(np.diag(Q)).mean())
    diag = np.diag(Q)
    x = np.clip(scipy.linalg.cho_solve(scipy.linalg.cho_factor(Q), B.T).T, lo, hi)
    todo = np.arange(n)
    steps = 0
    alphas = 0.5 ** np.arange(30)  # (S,) step sizes tried at once
    for _ in range(_MAX_STEPS):
        xt, bt = x[todo], B[todo]
        grad = xt @ Q - bt
        done = kkt_violation(xt, grad, lo, hi, scale) <= tol
        todo, xt, bt, grad = todo[~done], xt[~done], bt[~done], grad[~done]
        if todo.size == 0:
            break
        bind = _binding(xt, grad, lo, hi, scale)
        direction = np.where(bind, -grad / diag, _newton_free(Q, grad, bind))
        x[todo] = _armijo_frames(Q, xt, grad, direction, bind, lo, hi, alphas)
    grad = x @ Q - B
    bad = np.flatnonzero(kkt_violation(x, grad, lo, hi, scale) > tol)
    for i in bad:  # rare: not converged in _MAX_STEPS; bounded least squares on Q = L L^T is exact
        x[i] = _bvls(Q, B[i], lo, hi)
    worst = float(kkt_violation(x, x @ Q - B, lo, hi, scale).max()) if n else 0.0
    return x, {"steps": steps, "fallback_frames": int(bad.size), "kkt_violation": worst}


def _armijo_frames(Q: np.ndarray, x: np.ndarray, grad: np.ndarray, direction: np.ndarray, bind: np.ndarray,
                   lo: float, hi: float, alphas: np.ndarray) -> np.ndarray:
    """(n, E) next iterates: the first step size in ``alphas`` passing Armijo along the projection arc.

    The full step is tried for every row first; only rows that fail it try all the shorter ones.
    """
    def trial_and_ok(xs, gs, ds, bs, steps):  # (m, E) rows × (S,) steps → (m, S, E) trials, (m, S) ok
        trial = np.clip(xs[:, None, :] + steps[None, :, None] * ds[:, None, :], lo, hi)
        d = trial - xs[:, None, :]
        gain = -((gs[:, None, :] + 0.5 * (d @ Q)) * d).sum(-1)  # f(x) - f(trial), free of cancellation
        model = np.where(bs[:, None, :], -gs[:, None, :] * d, -steps[None, :, None] * gs[:, None, :] * ds[:, None, :])
        return trial, gain >= 1e-4 * model.sum(-1)

    trial, ok = trial_and_ok(x, grad, direction, bind, alphas[:1])
    out = trial[:, 0]
    retry = np.flatnonzero(~ok[:, 0])
    if retry.size:
        trial, ok = trial_and_ok(x[retry], grad[retry], direction[retry], bind[retry], alphas[1:])
        first = np.where(ok.any(axis=1), ok.argmax(axis=1), len(alphas) - 2)
        out[retry] = trial[np.arange(retry.size), first]
    return out


def _newton_free(Q: np.ndarray, grad: np.ndarray, bind: np.ndarray) -> np.ndarray:
    """(n, E) Newton direction -Q_FF^-1 g_F on each row's free set F (zero elsewhere), batched."""
    free = ~bind
    M = Q[None] * (free[:, :, None] & free[:, None, :])  # Q on free rows/cols, identity on binding ones
    idx = np.arange(Q.shape[0])
    M[:, idx, idx] += bind
    return np.linalg.solve(M, np.where(free, -grad, 0.0)[..., None])[..., 0]


def _bvls(Q: np.ndarray, b: np.ndarray, lo: float, hi: float) -> np.ndarray:
    L = np.linalg.cholesky(Q)
    target = scipy.linalg.solve_triangular(L, b, lower=True)
    res = scipy.optimize.lsq_linear(L.T, target, bounds=(lo, hi), method="bvls", tol=1e-14)
    return np.clip(res.x, lo, hi)


def solve_sparse(Q: scipy.sparse.spmatrix, b: np.ndarray, x0: np.ndarray, lo: float = 0.0, hi: float = 1.0,
                 tol: float = 1e-10) -> tuple[np.ndarray, dict]:
    """Minimiser of one n-dim problem with a sparse ``Q`` (e.g. banded: frames coupled in time), from ``x0``.

    The same projected Newton method as ``solve_frames``; each Newton step is one sparse LU solve
    (SuperLU in the given order, no pivoting: ``Q`` is positive definite) on the free variables.
    """
    Q = scipy.sparse.csc_matrix(Q)
    Q.eliminate_zeros()  # kron() stores explicit zeros
    diag = Q.diagonal()
    scale = float(np.abs(diag).mean())
    x = np.clip(x0.astype(np.float64), lo, hi)
    alphas = 0.5 ** np.arange(30)
    steps = 0
    for _ in range(_MAX_STEPS):
        grad = Q @ x - b
        if kkt_violation(x[None], grad[None], lo, hi, scale)[0] <= tol:
            break
        bind = _binding(x[None], grad[None], lo, hi, scale)[0]
        free = np.flatnonzero(~bind)
        direction = -grad / diag
        if free.size:
            lu = scipy.sparse.linalg.splu(Q[free][:, free].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0)
            direction[free] = lu.solve(-grad[free])
        for alpha in alphas:
            trial = np.clip(x + alpha * direction, lo, hi)
            d = trial - x
            gain = -(grad @ d + 0.5 * d @ (Q @ d))  # f(x) - f(trial), exact and free of cancellation
            model = np.where(bind, grad * (x - trial), -alpha * grad * direction).sum()
            if gain >= 1e-4 * model:
                break
        x = trial
    grad = Q @ x - b
    worst = float(kkt_violation(x[None], grad[None], lo, hi, scale)[0])
    fallback = worst > tol
    if fallback:  # not converged in _MAX_STEPS: a quasi-Newton bound-constrained solver polishes it
        x = _lbfgsb(Q, b, lo, hi, x)
        worst = float(kkt_violation(x[None], (Q @ x - b)[None], lo, hi, scale)[0])
    return x, {"steps": steps, "fallback": bool(fallback), "kkt_violation": worst}


def _lbfgsb(Q: scipy.sparse.csr_matrix, b: np.ndarray, lo: float, hi: float, x0: np.ndarray) -> np.ndarray:
    """Fallback: ``minimize`` with L-BFGS-B on the quadratic (exact gradient), from the PDAS iterate."""
    res = scipy.optimize.minimize(lambda x: (0.5 * x @ (Q @ x) - b @ x, Q @ x - b), np.clip(x0, lo, hi),
                                  jac=True, method="L-BFGS-B", bounds=[(lo, hi)] * len(b),
                                  options={"maxiter": 20000, "ftol": 1e-15, "gtol": 1e-12})
    return np.clip(res.x, lo, hi)
