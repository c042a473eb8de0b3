"""Reverse-mode derivative of the ``simple`` baseline's decoder with ``augment.portable`` arithmetic.

``DecodeGradient`` (``portable_backward``) for ``SimplePortableForward``: the key-frame projection
moves z_id and z_perf, which enter the ``simple.QueryDecoder`` only as its two memory tokens; the
time queries are the sinusoidal encoding of the frame times (held fixed). The forward pass is
``SimplePortableForward._decode_coeffs`` written with the same helpers (so the same bits); each
pre-norm ``nn.TransformerDecoderLayer`` (self-attention, cross-attention to [z_id, z_perf], GELU
feed-forward) and the shape decoder are pulled back by hand, in float64 with every matrix product
through ``portable.exact_matmul``. Weights are frozen: only the inputs' derivatives are formed.

Shapes: T frames, M memory tokens (2), D width, C coefficients, H heads; a batch of one (1, T, D).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ... import portable as P
from .portable_backward import Back, _gelu_f, _layer_norm_f, _linear_f, _residual_mlp_f, _sdpa_f, _Weights
from .portable_simple import SimplePortableForward, _sinusoidal

PairBack = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def _mha_f(w: _Weights, name: str, x: np.ndarray, memory: np.ndarray, n_heads: int) -> tuple[np.ndarray, PairBack]:
    """``portable_simple._mha``: queries from x (1, T, D), keys and values from memory (1, M, D) →
    (1, T, D); its back gives (d x, d memory)."""
    b, t, d = x.shape
    m, dh = memory.shape[1], d // n_heads
    q = P.exact_matmul(x, w.p[f"{name}.in_q.T"]) + w.p[f"{name}.in_proj_bias"][:d]
    kv = P.exact_matmul(memory, w.p[f"{name}.in_kv.T"]) + w.p[f"{name}.in_proj_bias"][d:]
    q = q.reshape(b, t, n_heads, dh).transpose(0, 2, 1, 3)                           # (1, H, T, Dh)
    kv = kv.reshape(b, m, 2, n_heads, dh).transpose(2, 0, 3, 1, 4)                     # (2, 1, H, M, Dh)
    y, back_sdpa = _sdpa_f(q, kv[0], kv[1])
    out, back_out = _linear_f(w, f"{name}.out_proj", y.transpose(0, 2, 1, 3).reshape(b, t, d))

    def back(dout: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dq, dk, dv = back_sdpa(back_out(dout).reshape(b, t, n_heads, dh).transpose(0, 2, 1, 3))
        dq = dq.transpose(0, 2, 1, 3).reshape(b, t, d)
        dkv = np.stack([dk, dv]).transpose(1, 3, 0, 2, 4).reshape(b, m, 2 * d)
        key = f"{name}.in_proj_weight"
        return P.exact_matmul(dq, w.rows(key, slice(0, d))), P.exact_matmul(dkv, w.rows(key, slice(d, None)))
    return out, back


def _decoder_layer_f(w: _Weights, name: str, h: np.ndarray, memory: np.ndarray, n_heads: int, first: bool
                     ) -> tuple[np.ndarray, PairBack]:
    """One pre-norm ``nn.TransformerDecoderLayer`` (GELU); its back gives (d h, d memory). In the
    ``first`` layer h is the fixed time encoding: its self-attention is not pulled back (d h = 0)."""
    x, back_n1 = _layer_norm_f(w, f"{name}.norm1", h)
    a, back_sa = _mha_f(w, f"{name}.self_attn", x, x, n_heads)
    h1 = h + a
    x2, back_n2 = _layer_norm_f(w, f"{name}.norm2", h1)
    c, back_ca = _mha_f(w, f"{name}.multihead_attn", x2, memory, n_heads)
    h2 = h1 + c
    x3, back_n3 = _layer_norm_f(w, f"{name}.norm3", h2)
    u, back_l1 = _linear_f(w, f"{name}.linear1", x3)
    g, back_g = _gelu_f(u)
    f, back_l2 = _linear_f(w, f"{name}.linear2", g)
    ffn: list[Back] = [back_l2, back_g, back_l1, back_n3]

    def back(dout: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        df = dout
        for step in ffn:
            df = step(df)
        dh2 = dout + df
        dx2, dmem = back_ca(dh2)
        dh1 = dh2 + back_n2(dx2)
        if first:
            return np.zeros_like(dh1), dmem
        dxq, dxkv = back_sa(dh1)
        return dh1 + back_n1(dxq + dxkv), dmem
    return h2 + f, back


class SimpleDecodeGradient:
    """``DecodeGradient``'s interface for a ``SimplePortableForward``: coefficients of a decode at
    fixed times and their pull-back onto the codes."""

    def __init__(self, fwd: SimplePortableForward) -> None:
        self.fwd, self.w = fwd, _Weights(fwd)

    def time_encoding(self, times: np.ndarray) -> np.ndarray:
        """(T,) seconds → (1, T, D) time queries, the same bits as the forward's."""
        return _sinusoidal(np.asarray(times, np.float64)[None] * self.fwd.config.alibi_fps, self.fwd.config.dim)

    def coeffs(self, z_id: np.ndarray, z_perf: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, PairBack]:
        """Codes (D,), (D,) and the queries (1, T, D) → (coefficients (T, C), back: d coefficients
        (T, C) → (d z_id (D,), d z_perf (D,)))."""
        cfg = self.fwd.config
        memory = np.stack([np.asarray(z_id, np.float64), np.asarray(z_perf, np.float64)])[None]  # (1, 2, D)
        h, backs = gamma, []
        for i in range(cfg.decoder_layers):
            h, back = _decoder_layer_f(self.w, f"decoder.layers.{i}", h, memory, cfg.n_heads, i == 0)
            backs.append(back)
        out, back_mlp = _residual_mlp_f(self.w, "shape_decoder.mlp", h, cfg.mlp_layers)

        def back(dcoeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            dh = back_mlp(np.asarray(dcoeffs, np.float64)[None])
            dmem = np.zeros_like(memory)
            for b in reversed(backs):
                dh, dm = b(dh)
                dmem = dmem + dm
            return dmem[0, 0], dmem[0, 1]
        return out[0], back
