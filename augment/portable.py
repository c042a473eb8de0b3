"""Arithmetic that gives the same bits on every CPU, thread count and numpy/BLAS build.

Datasets must not depend on what computed them. ``a @ b`` goes to BLAS, whose kernels sum in an
order (and with or without fused multiply-add) that depends on the CPU (AVX2, AVX-512, NEON) and
the thread count; numpy's ``sin``/``cos``/``exp`` dispatch to SIMD code that differs between CPUs
in the last bit; reductions (``sum``, ``mean``) are pairwise in an order set by the SIMD width.
The functions here use only elementwise IEEE-754 operations (``+ - * /``, ``sqrt``, ``rint``,
``ldexp``, ``frexp``), each correctly rounded everywhere, applied in a fixed order, so their
results are bit-identical across machines. They work in float64 (the transcendental functions'
accuracy is within 2 ulp of the correctly rounded value on the ranges used here).

Used wherever geometry and labels are computed: rig evaluation, head-pose and camera rotations,
projections, face anchors, sampled scene values.
"""

from __future__ import annotations

import math
from decimal import Decimal, getcontext

import numpy as np

__all__ = ["matmul", "lincomb", "exact_matmul", "fixed_right_operand", "sum_axis", "total", "mean_axis", "norm",
           "cholesky_psd", "eigh_jacobi", "sin", "sin_approx", "cos", "tan", "exp", "log", "atan", "atan2", "asin",
           "power", "erf"]


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for (..., n, k) and (..., k, m) (or 1-D operands, as np.matmul), summed over k in
    ascending order. Meant for small inner sizes (3, 4): poses, rotations, projections."""
    a, b = np.asarray(a), np.asarray(b)
    vec_a, vec_b = a.ndim == 1, b.ndim == 1
    if vec_a:
        a = a[None, :]
    if vec_b:
        b = b[:, None]
    if a.shape[-1] != b.shape[-2]:
        raise ValueError(f"matmul: shapes {a.shape} and {b.shape} do not align")
    dtype = np.result_type(a, b, np.float32)
    out = a[..., :, 0:1].astype(dtype) * b[..., 0:1, :]
    for k in range(1, a.shape[-1]):
        out = out + a[..., :, k:k + 1] * b[..., k:k + 1, :]
    if vec_a:
        out = out[..., 0, :]
    if vec_b:
        out = out[..., 0]
    return out


def lincomb(weights: np.ndarray, basis: np.ndarray, dtype=np.float32) -> np.ndarray:
    """sum_k weights[..., k] * basis[k] → (..., *basis.shape[1:]), accumulated in ``dtype`` in
    ascending k. Terms whose weights are all zero are skipped (the same choice on every machine)."""
    w = np.asarray(weights)
    basis = np.asarray(basis)
    if w.shape[-1] != basis.shape[0]:
        raise ValueError(f"lincomb: {w.shape[-1]} weights for {basis.shape[0]} basis elements")
    lead, tail = w.shape[:-1], basis.shape[1:]
    out = np.zeros(lead + tail, dtype)
    tmp = np.empty_like(out)
    columns = np.ascontiguousarray(np.moveaxis(w.astype(dtype, copy=False), -1, 0))  # (K, ...)
    used = np.any(columns.reshape(columns.shape[0], -1) != 0, axis=1)
    for k in np.flatnonzero(used):
        np.multiply(columns[k].reshape(lead + (1,) * len(tail)), basis[k].astype(dtype, copy=False), out=tmp)
        np.add(out, tmp, out=out)
    return out


def _fixed_point(x: np.ndarray, bits: int) -> tuple[np.ndarray, float]:
    """(integers as float64 with |q| <= 2**bits, power-of-two scale) with x ≈ q * scale."""
    m = float(np.max(np.abs(x), initial=0.0))
    if m == 0.0 or not math.isfinite(m):
        if not math.isfinite(m):
            raise ValueError("portable.exact_matmul: operands must be finite")
        return np.zeros(x.shape), 1.0
    scale = math.ldexp(1.0, math.frexp(m)[1] - bits)
    return np.rint(np.asarray(x, np.float64) / scale), scale


def _bits(k: int) -> tuple[int, int]:
    """Significant bits of the left and right operands of a product over ``k`` terms."""
    budget = 53 - max(1, math.ceil(math.log2(max(k, 2))))
    return budget // 2, budget - budget // 2


def fixed_right_operand(b: np.ndarray) -> tuple[np.ndarray, float]:
    """``b`` (k, m) rounded for ``exact_matmul`` once, for a right operand used many times (weights)."""
    return _fixed_point(b, _bits(np.shape(b)[-2])[1])


def exact_matmul(a: np.ndarray, b: np.ndarray | tuple[np.ndarray, float]) -> np.ndarray:
    """``a @ b`` (float64) computed exactly on a fixed-point rounding of the operands, through BLAS.

    Each operand is rounded to integers times a power of two (``bits`` significant bits relative to
    its largest entry, ``bits_a + bits_b + log2(k) <= 53``). Every product and partial sum is then an
    integer below 2**53, exact in float64 whatever order, blocking or FMA the BLAS uses, so the
    result is the same bits everywhere, at BLAS speed. The rounding is the only error: about 2**-22
    of each operand's largest entry. ``b`` may be a ``fixed_right_operand``.
    """
    a = np.asarray(a)
    qb, sb = b if isinstance(b, tuple) else fixed_right_operand(b)
    qa, sa = _fixed_point(a, _bits(a.shape[-1])[0])
    return (qa @ qb) * (sa * sb)


def sum_axis(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """Sum along ``axis`` in index order (left to right)."""
    x = np.moveaxis(np.asarray(x), axis, 0)
    if x.shape[0] == 0:
        return np.zeros(x.shape[1:], x.dtype)
    out = x[0].copy()
    for i in range(1, x.shape[0]):
        out += x[i]
    return out


def total(x: np.ndarray) -> float:
    """Sum of every entry of ``x`` as float64, by pairwise halving in index order (elementwise adds:
    fast for large arrays, and the same tree on every machine)."""
    x = np.asarray(x, np.float64).ravel()
    if x.size == 0:
        return 0.0
    while x.size > 1:
        if x.size % 2:
            x = np.append(x, 0.0)
        x = x[0::2] + x[1::2]
    return float(x[0])


def mean_axis(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """Mean along ``axis``: ``sum_axis`` divided by the count."""
    x = np.asarray(x)
    return sum_axis(x, axis) / x.shape[axis]


def norm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Euclidean norm along ``axis`` (squares summed in index order, then sqrt)."""
    x = np.asarray(x)
    return np.sqrt(sum_axis(x * x, axis))


# ---- transcendental functions from elementwise operations -------------------------------------
getcontext().prec = 50
_PI_2 = Decimal("1.5707963267948966192313216916397514420985846996875529")
_LN2 = Decimal(2).ln()


def _split(value: Decimal, parts: int, bits: int) -> tuple[float, ...]:
    """``value`` as ``parts`` floats, each of the first ones with only ``bits`` significant bits, so
    that k * part is exact for |k| < 2**(53 - bits)."""
    out, rest = [], value
    for i in range(parts):
        f = float(rest)
        if i < parts - 1:
            m, e = math.frexp(f)
            f = math.ldexp(math.floor(m * 2.0 ** bits), e - bits)
        out.append(f)
        rest -= Decimal(f)
    return tuple(out)


_PIO2 = _split(_PI_2, 3, 30)
_LN2_PARTS = _split(_LN2, 2, 32)
_SIN_C = [(-1) ** i / math.factorial(2 * i + 1) for i in range(1, 10)]   # x^3 .. x^19
_COS_C = [(-1) ** i / math.factorial(2 * i) for i in range(1, 11)]        # x^2 .. x^20
_EXP_C = [1.0 / math.factorial(i) for i in range(15)]                      # x^0 .. x^14


def _horner(coeffs: list[float], x: np.ndarray) -> np.ndarray:
    out = np.full_like(x, coeffs[-1])
    for c in coeffs[-2::-1]:
        out = out * x + c
    return out


def _reduce_pio2(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x = k π/2 + r with |r| <= π/4 (Cody-Waite, three parts of π/2; exact for |x| < 1e7)."""
    k = np.rint(x / float(_PI_2))
    r = x - k * _PIO2[0]
    r = r - k * _PIO2[1]
    r = r - k * _PIO2[2]
    return r, k


def _sin_cos_reduced(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r2 = r * r
    s = r + r * r2 * _horner(_SIN_C, r2)
    c = 1.0 + r2 * _horner(_COS_C, r2)
    return s, c


def _check_range(x: np.ndarray, limit: float, what: str) -> None:
    if np.any(np.abs(x[np.isfinite(x)]) > limit):
        raise ValueError(f"portable.{what}: argument beyond ±{limit:g}")


def _sine_quadrant(x: np.ndarray, quarter_turns: int, what: str) -> np.ndarray:
    """sin(x + quarter_turns · π/2), float64; |x| < 1e7 (cos is a quarter turn on)."""
    x = np.asarray(x, np.float64)
    _check_range(x, 1e7, what)
    r, k = _reduce_pio2(x)
    s, c = _sin_cos_reduced(r)
    q = np.mod(k + quarter_turns, 4)
    return np.where(q == 0, s, np.where(q == 1, c, np.where(q == 2, -s, -c)))


def sin(x: np.ndarray) -> np.ndarray:
    """sin(x), float64; |x| < 1e7."""
    return _sine_quadrant(x, 0, "sin")


_SIN_APPROX_C = _SIN_C[:7]  # x^3 .. x^15 on |r| <= pi/2: within 2e-11


def sin_approx(x: np.ndarray) -> np.ndarray:
    """sin(x) for noise and patterns over millions of texels, where the same bits on every machine
    matter and the last digits do not; |x| < 1e6. One reduction by 2 pi (in float64), a fold into
    [-pi/2, pi/2] and an odd polynomial. float64 in: within 2e-11, a third of ``sin``'s time; float32
    in: the fold and polynomial in float32, within 1e-6, in about half that time."""
    x = np.asarray(x)
    single = x.dtype == np.float32
    x64 = x.astype(np.float64, copy=False)
    if x64.size and not (-1e6 <= x64.min() and x64.max() <= 1e6):
        raise ValueError("portable.sin_approx: argument beyond ±1e6")
    r = x64 - np.rint(x64 * (0.5 / math.pi)) * (2.0 * math.pi)
    if single:
        r = r.astype(np.float32)
    half_pi, pi = r.dtype.type(0.5 * math.pi), r.dtype.type(math.pi)
    r = np.where(np.abs(r) > half_pi, np.copysign(pi, r) - r, r)
    r2 = r * r
    return r + r * r2 * _horner(_SIN_APPROX_C, r2)


def cos(x: np.ndarray) -> np.ndarray:
    """cos(x), float64; |x| < 1e7."""
    return _sine_quadrant(x, 1, "cos")


def tan(x: np.ndarray) -> np.ndarray:
    """tan(x) = sin / cos, float64."""
    return sin(x) / cos(x)


def exp(x: np.ndarray) -> np.ndarray:
    """e**x, float64; |x| <= 700."""
    x = np.asarray(x, np.float64)
    _check_range(x, 700.0, "exp")
    k = np.rint(x / float(_LN2))
    r = (x - k * _LN2_PARTS[0]) - k * _LN2_PARTS[1]
    return np.ldexp(_horner(_EXP_C, r), k.astype(np.int64))


def log(x: np.ndarray) -> np.ndarray:
    """Natural log of x > 0, float64: x = m 2**e with m in [√½, √2), log m = 2 atanh((m-1)/(m+1))."""
    x = np.asarray(x, np.float64)
    if np.any(~(x > 0)):
        raise ValueError("portable.log: argument must be > 0")
    m, e = np.frexp(x)
    small = m < math.sqrt(0.5)
    m = np.where(small, m * 2.0, m)
    e = np.where(small, e - 1, e).astype(np.float64)
    s = (m - 1.0) / (m + 1.0)
    s2 = s * s
    series = _horner([2.0 / (2 * i + 1) for i in range(16)], s2)
    return (e * _LN2_PARTS[0] + (s * series + e * _LN2_PARTS[1]))


def power(x: np.ndarray, e: float) -> np.ndarray:
    """x ** e for x >= 0 and a real exponent, float64, as exp(e log x) (0 ** e is 0 for e > 0, inf for e < 0)."""
    x = np.asarray(x, np.float64)
    if np.any(x < 0):
        raise ValueError("portable.power: base must be >= 0")
    pos = x > 0
    out = np.where(pos, 0.0, 0.0 if e > 0 else (1.0 if e == 0 else np.inf))
    if pos.any():
        out[pos] = exp(e * log(x[pos]))
    return out


def atan(x: np.ndarray) -> np.ndarray:
    """arctan(x), float64: |x| > 1 folds to π/2 - atan(1/x), then two half-angle steps
    (atan x = 2 atan(x / (1 + sqrt(1 + x²)))) bring |x| below tan(π/16) for the series."""
    x = np.asarray(x, np.float64)
    big = np.abs(x) > 1.0
    y = np.where(big, 1.0 / np.where(x == 0, 1.0, x), x)
    for _ in range(2):
        y = y / (1.0 + np.sqrt(1.0 + y * y))
    y2 = y * y
    a = 4.0 * (y * _horner([(-1) ** i / (2 * i + 1) for i in range(15)], y2))
    half_pi = float(_PI_2)
    return np.where(big, np.where(x > 0, half_pi - a, -half_pi - a), a)


def atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """arctan2(y, x), float64, with numpy's quadrant conventions for finite arguments."""
    y, x = np.broadcast_arrays(np.asarray(y, np.float64), np.asarray(x, np.float64))
    pi = 2.0 * float(_PI_2)
    base = atan(y / np.where(x == 0, 1.0, x))
    out = np.where(x > 0, base, np.where(y >= 0, base + pi, base - pi))
    return np.where(x == 0, np.where(y > 0, float(_PI_2), np.where(y < 0, -float(_PI_2), 0.0)), out)


def asin(x: np.ndarray) -> np.ndarray:
    """arcsin(x) for |x| <= 1, float64."""
    x = np.asarray(x, np.float64)
    return atan2(x, np.sqrt(np.maximum(0.0, (1.0 - x) * (1.0 + x))))


def cholesky_psd(cov: np.ndarray, rel_tol: float = 1e-12) -> np.ndarray:
    """(D, D) lower-triangular L with L Lᵀ = cov for a symmetric positive semi-definite ``cov``.

    Unlike an eigen-factor (whose vectors' signs and order are up to LAPACK) the Cholesky factor is
    unique, and here it is computed in a fixed order, so codes drawn as ``mean + L eps`` are the
    same on every machine. Pivots below ``rel_tol`` × the largest diagonal entry (a rank-deficient
    covariance) leave their column zero.
    """
    a = np.array(cov, np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"cholesky_psd: cov must be square, got {a.shape}")
    n = a.shape[0]
    tol = rel_tol * max(float(np.max(np.diag(a), initial=0.0)), 0.0)
    low = np.zeros_like(a)
    for j in range(n):
        col = a[j:, j].copy()
        for k in range(j):
            col -= low[j:, k] * low[j, k]
        if col[0] <= tol:
            continue
        d = np.sqrt(col[0])
        low[j, j] = d
        low[j + 1:, j] = col[1:] / d
    return low


def eigh_jacobi(sym: np.ndarray, max_sweeps: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """(eigenvalues (D,), eigenvectors (D, D) as columns) of a symmetric (D, D) matrix, float64.

    LAPACK's ``eigh`` differs between CPUs and thread counts in its last bits (and, for repeated
    eigenvalues, in its vectors); Jacobi's method with the round-robin pair order is only
    elementwise operations and ``sqrt`` in a fixed order. Each round rotates D/2 disjoint pairs at
    once; sweeps run until the off-diagonal part is below 1e-15 of the whole (unsorted output).
    """
    a = np.array(sym, np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"eigh_jacobi: matrix must be square, got {a.shape}")
    n = a.shape[0]
    vecs = np.eye(n)
    off_mask = 1.0 - vecs
    players = list(range(n + n % 2))  # index n (odd n) sits out its round
    half = len(players) // 2
    for _ in range(max_sweeps):
        if total(a * a * off_mask) <= 1e-30 * max(total(np.diag(a) ** 2), 1e-300):
            break
        for _ in range(len(players) - 1):
            pairs = [(p, q) for p, q in zip(players[:half], players[half:][::-1]) if p < n and q < n]
            p, q = (np.array(v) for v in zip(*pairs)) if pairs else (np.zeros(0, int),) * 2
            _rotate(a, vecs, p, q)
            players = [players[0], players[-1]] + players[1:-1]
    return np.diag(a).copy(), vecs


def _rotate(a: np.ndarray, vecs: np.ndarray, p: np.ndarray, q: np.ndarray) -> None:
    """One Jacobi rotation per (p, q) pair in place: a ← Jᵀ a J, vecs ← vecs J, zeroing a[p, q]."""
    apq = a[p, q]
    live = apq != 0.0
    with np.errstate(over="ignore"):  # a huge tau (a tiny a[p, q]) takes the t = 1/(2 tau) branch
        tau = (a[q, q] - a[p, p]) / (2.0 * np.where(live, apq, 1.0))
        big = ~(np.abs(tau) <= 1e150)
        tau_small = np.where(big, 0.0, tau)
        t = np.where(tau >= 0, 1.0, -1.0) / (np.abs(tau_small) + np.sqrt(1.0 + tau_small * tau_small))
        t = np.where(big, 0.5 / np.where(big, tau, 1.0), t)
    t = np.where(live, t, 0.0)
    c = 1.0 / np.sqrt(1.0 + t * t)
    s = t * c
    rp, rq = a[p, :].copy(), a[q, :].copy()
    a[p, :], a[q, :] = c[:, None] * rp - s[:, None] * rq, s[:, None] * rp + c[:, None] * rq
    for m in (a, vecs):
        cp, cq = m[:, p].copy(), m[:, q].copy()
        m[:, p], m[:, q] = cp * c - cq * s, cp * s + cq * c


_ERF_C = [(-1) ** n / (math.factorial(n) * (2 * n + 1)) for n in range(45)]  # x^(2n+1) terms, / √π·2


def erf(x: np.ndarray) -> np.ndarray:
    """erf(x), float64: its Taylor series for |x| <= 2, 1 - erfc by a continued fraction beyond."""
    x = np.asarray(x, np.float64)
    ax = np.minimum(np.abs(x), 27.0)  # erf is ±1 to double precision past 6
    two_over_sqrt_pi = 2.0 / math.sqrt(math.pi)
    small = np.minimum(ax, 2.0)
    series = two_over_sqrt_pi * small * _horner(_ERF_C, small * small)
    big = np.maximum(ax, 2.0)
    t = big.copy()
    for k in range(60, 0, -1):  # erfc(x) = e^(-x²)/√π / (x + (1/2)/(x + 1/(x + (3/2)/(x + ...))))
        t = big + (k / 2.0) / t
    tail = 1.0 - exp(-big * big) / (math.sqrt(math.pi) * t)
    return np.sign(x) * np.where(ax <= 2.0, series, tail)
