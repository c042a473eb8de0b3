"""Reverse-mode derivative of the motion network's decoder with ``augment.portable`` arithmetic.

The key-frame projection (``motion.apps.project_portable``) moves the codes z_id and z_perf by
gradient descent on a decode; for datasets to be the same bits on every CPU, that gradient must be
too. ``DecodeGradient`` evaluates ``PortableForward``'s decoder (codes → output coefficients, the
time encoding γ(t) held fixed) and its vector-Jacobian product by hand: float64, every matrix
product through ``portable.exact_matmul``, the derivatives of LayerNorm, GELU, softmax and
attention from elementwise IEEE operations and ``portable.erf``/``portable.exp``. The forward pass is
``PortableForward._decode_coeffs`` (the same helper functions, so the same bits). Weights are frozen:
only the inputs' derivatives are formed.

Each ``_f`` function returns ``(output, back)``, where ``back`` maps the output's gradient to the
input's. Shapes: T frames, D width, C coefficients, H heads; a batch of one sequence (1, T, D).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ... import portable as P
from .portable_forward import _LN_EPS, PortableForward, _gelu, _linear, _softmax_last

Back = Callable[[np.ndarray], np.ndarray]
_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)


class _Weights:
    """The Linear weights (out, in) rounded once as ``exact_matmul`` right operands of ``dy @ W``."""

    def __init__(self, fwd: PortableForward) -> None:
        self.p = fwd.p
        self._fixed: dict[str, tuple[np.ndarray, float]] = {}

    def back(self, name: str) -> tuple[np.ndarray, float]:
        return self.rows(f"{name}.weight", slice(None))

    def rows(self, key: str, rows: slice) -> tuple[np.ndarray, float]:
        """``p[key][rows]`` (out, in) as a right operand of ``dy @ W``, rounded once."""
        tag = f"{key}[{rows.start}:{rows.stop}]"
        if tag not in self._fixed:
            self._fixed[tag] = P.fixed_right_operand(self.p[key][rows])
        return self._fixed[tag]


def _linear_f(w: _Weights, name: str, x: np.ndarray) -> tuple[np.ndarray, Back]:
    return _linear(w.p, name, x), lambda dy: P.exact_matmul(dy, w.back(name))


def _layer_norm_f(w: _Weights, name: str | None, x: np.ndarray) -> tuple[np.ndarray, Back]:
    """LayerNorm over the last axis (affine when ``name``), as ``portable_forward._layer_norm``."""
    n = x.shape[-1]
    centred = x - P.sum_axis(x, -1)[..., None] / n
    std = np.sqrt(P.sum_axis(centred * centred, -1)[..., None] / n + _LN_EPS)
    y = centred / std
    gain = None if name is None else w.p[f"{name}.weight"]
    out = y if gain is None else y * gain + w.p[f"{name}.bias"]

    def back(dout: np.ndarray) -> np.ndarray:
        dy = dout if gain is None else dout * gain
        return (dy - P.sum_axis(dy, -1)[..., None] / n - y * (P.sum_axis(dy * y, -1)[..., None] / n)) / std
    return out, back


def _gelu_f(x: np.ndarray) -> tuple[np.ndarray, Back]:
    """Exact GELU x Φ(x); its derivative Φ(x) + x φ(x)."""
    slope = 0.5 * (1.0 + P.erf(x / math.sqrt(2.0))) + x * (_INV_SQRT_2PI * P.exp(np.maximum(-0.5 * x * x, -700.0)))
    return _gelu(x), lambda dy: dy * slope


def _sdpa_f(q: np.ndarray, k: np.ndarray, v: np.ndarray
            ) -> tuple[np.ndarray, Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]]:
    """Unmasked softmax(q kᵀ / √Dh) v per head: q (1, H, T, Dh), k and v (1, H, M, Dh) → (1, H, T, Dh);
    its back gives (d q, d k, d v)."""
    scale = math.sqrt(q.shape[-1])
    attn = _softmax_last(P.exact_matmul(q, np.swapaxes(k, -1, -2)) / scale)  # (1, H, T, M)

    def back(dy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        dv = P.exact_matmul(np.swapaxes(attn, -1, -2), dy)
        da = P.exact_matmul(dy, np.swapaxes(v, -1, -2))
        ds = attn * (da - P.sum_axis(da * attn, -1)[..., None]) / scale
        return P.exact_matmul(ds, k), P.exact_matmul(np.swapaxes(ds, -1, -2), q), dv
    return P.exact_matmul(attn, v), back


def _attention_f(w: _Weights, name: str, x: np.ndarray, n_heads: int) -> tuple[np.ndarray, Back]:
    """Unmasked self-attention (``layers.SelfAttention``): x (1, T, D) → (1, T, D)."""
    b, n, d = x.shape
    dh = d // n_heads
    qkv, back_qkv = _linear_f(w, f"{name}.qkv", x)
    qkv = qkv.reshape(b, n, 3, n_heads, dh).transpose(2, 0, 3, 1, 4)
    y, back_sdpa = _sdpa_f(qkv[0], qkv[1], qkv[2])                           # (1, H, T, Dh)
    out, back_out = _linear_f(w, f"{name}.out", y.transpose(0, 2, 1, 3).reshape(b, n, d))

    def back(dout: np.ndarray) -> np.ndarray:
        dq, dk, dv = back_sdpa(back_out(dout).reshape(b, n, n_heads, dh).transpose(0, 2, 1, 3))
        dqkv = np.stack([dq, dk, dv]).transpose(1, 3, 0, 2, 4).reshape(b, n, 3 * d)
        return back_qkv(dqkv)
    return out, back


def _ffn_f(w: _Weights, name: str, h: np.ndarray) -> tuple[np.ndarray, Back]:
    """LayerNorm → Linear → GELU → Linear (``layers.FeedForward``)."""
    x, b0 = _layer_norm_f(w, f"{name}.net.0", h)
    u, b1 = _linear_f(w, f"{name}.net.1", x)
    g, b2 = _gelu_f(u)
    out, b3 = _linear_f(w, f"{name}.net.3", g)
    return out, lambda dy: b0(b1(b2(b3(dy))))


def _residual_mlp_f(w: _Weights, name: str, x: np.ndarray, n_layers: int) -> tuple[np.ndarray, Back]:
    """``layers.ResidualMLP``: Linear, residual blocks h + Linear(GELU(LN(h))), Linear."""
    h, back_in = _linear_f(w, f"{name}.inp", x)
    blocks = []
    for i in range(n_layers):
        a, b0 = _layer_norm_f(w, f"{name}.blocks.{i}.0", h)
        g, b1 = _gelu_f(a)
        y, b2 = _linear_f(w, f"{name}.blocks.{i}.2", g)
        h = h + y
        blocks.append((b0, b1, b2))
    out, back_out = _linear_f(w, f"{name}.out", h)

    def back(dout: np.ndarray) -> np.ndarray:
        dh = back_out(dout)
        for b0, b1, b2 in reversed(blocks):
            dh = dh + b0(b1(b2(dh)))
        return back_in(dh)
    return out, back


def _styled_block_f(w: _Weights, name: str, h: np.ndarray, id_tokens: np.ndarray, dim: int, n_heads: int
                    ) -> tuple[np.ndarray, Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]]:
    """``layers.StyledBlock``; its back gives (d h, d id_tokens)."""
    mod, back_mod = _linear_f(w, f"{name}.modulation", id_tokens)
    scale, shift = mod[..., :dim], mod[..., dim:]
    e, back_e = _linear_f(w, f"{name}.expression", h)
    normed, back_norm = _layer_norm_f(w, None, e)
    a, back_attn = _attention_f(w, f"{name}.attn", normed * (1.0 + scale) + shift, n_heads)
    h1 = h + a
    f, back_ffn = _ffn_f(w, f"{name}.ffn", h1)

    def back(dout: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dh1 = dout + back_ffn(dout)
        dx = back_attn(dh1)
        d_id = back_mod(np.concatenate([dx * normed, dx], axis=-1))
        return dh1 + back_e(back_norm(dx * (1.0 + scale))), d_id
    return h1 + f, back


class DecodeGradient:
    """Coefficients of a decode at fixed times and their pull-back onto the codes."""

    def __init__(self, fwd: PortableForward) -> None:
        cfg = fwd.config
        if cfg.shape_identity:
            raise ValueError("the portable decoder gradient covers shape_identity=False models")
        self.fwd, self.w = fwd, _Weights(fwd)

    def time_encoding(self, times: np.ndarray) -> np.ndarray:
        """(T,) seconds → (1, T, D) γ(t), the same bits as the forward's."""
        return self.fwd._time(np.asarray(times, np.float64)[None])

    def coeffs(self, z_id: np.ndarray, z_perf: np.ndarray, gamma: np.ndarray
               ) -> tuple[np.ndarray, Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]]:
        """Codes (D,), (D,) and γ (1, T, D) → (coefficients (T, C), back: d coefficients (T, C) →
        (d z_id (D,), d z_perf (D,)))."""
        cfg = self.fwd.config
        id_tokens = np.asarray(z_id, np.float64)[None, None] + gamma
        h = np.asarray(z_perf, np.float64)[None, None] + gamma
        backs = []
        for i in range(cfg.decoder_layers):
            h, back = _styled_block_f(self.w, f"decoder.blocks.{i}", h, id_tokens, cfg.dim, cfg.n_heads)
            backs.append(back)
        out, back_mlp = _residual_mlp_f(self.w, "shape_decoder.mlp", h, cfg.mlp_layers)

        def back(dcoeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            dh = back_mlp(np.asarray(dcoeffs, np.float64)[None])
            d_id = np.zeros_like(dh)
            for b in reversed(backs):
                dh, di = b(dh)
                d_id = d_id + di
            return P.sum_axis(d_id[0], 0), P.sum_axis(dh[0], 0)
        return out[0], back
