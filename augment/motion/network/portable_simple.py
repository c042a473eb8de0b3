"""Portable inference of the ``simple`` baseline (``network.simple.SimpleModel``).

As ``PortableForward`` for the paper's model: float64, exact fixed-point products, portable
transcendental functions, rounded once to float32, so its decode is the same bits on every CPU
and thread count. The identity encoder and shape decoder are the styled model's (inherited); the
variational encoder's μ token and the query decoder (``nn.TransformerDecoderLayer``, pre-norm,
GELU: self-attention over the time queries, cross-attention to [z_id, z_perf], feed-forward) are
written out here. The sinusoidal encodings are computed in float64 (torch's are float32, about
1e-5 rad off at a hundred frames), which bounds the agreement with torch (tested).

Shapes: B batch, T frames, H heads, D width, M memory tokens (2).
"""

from __future__ import annotations

import math

import numpy as np

from ... import portable as P
from .portable_forward import (PortableForward, _attention, _ffn, _gelu, _key_padding, _layer_norm, _linear,
                               _residual_mlp, _softmax_last)
from .simple import _MAX_PERIOD, SimpleModel


def _sinusoidal(t: np.ndarray, dim: int) -> np.ndarray:
    """(...) times in frame units → (..., dim) [sin, cos] features (``layers.sinusoidal_encoding``)."""
    half = dim // 2
    freqs = P.exp(-math.log(_MAX_PERIOD) * np.arange(half, dtype=np.float64) / half)
    ang = np.asarray(t, np.float64)[..., None] * freqs
    return np.concatenate([P.sin(ang), P.cos(ang)], axis=-1)


def _mha(p: dict, name: str, x: np.ndarray, memory: np.ndarray, n_heads: int) -> np.ndarray:
    """``nn.MultiheadAttention`` (batch first, no mask): queries from x (B, T, D), keys and values
    from memory (B, M, D) → (B, T, D)."""
    b, t, d = x.shape
    dh = d // n_heads
    q = P.exact_matmul(x, p[f"{name}.in_q.T"]) + p[f"{name}.in_proj_bias"][:d]
    kv = P.exact_matmul(memory, p[f"{name}.in_kv.T"]) + p[f"{name}.in_proj_bias"][d:]
    q = q.reshape(b, t, n_heads, dh).transpose(0, 2, 1, 3)                            # (B, H, T, Dh)
    kv = kv.reshape(b, memory.shape[1], 2, n_heads, dh).transpose(2, 0, 3, 1, 4)       # (2, B, H, M, Dh)
    scores = P.exact_matmul(q, np.swapaxes(kv[0], -1, -2)) / math.sqrt(dh)
    y = P.exact_matmul(_softmax_last(scores), kv[1]).transpose(0, 2, 1, 3).reshape(b, t, d)
    return _linear(p, f"{name}.out_proj", y)


class SimplePortableForward(PortableForward):
    """Drop-in for a ``SimpleModel`` at inference (z_perf = μ), as ``PortableForward`` is for the
    paper's model."""

    covers = SimpleModel

    def __init__(self, model: SimpleModel) -> None:
        super().__init__(model)
        for name in list(self.p):
            if name.endswith(".in_proj_weight"):
                w, stem = self.p[name], name.removesuffix(".in_proj_weight")
                d = w.shape[1]
                self.p[f"{stem}.in_q.T"] = P.fixed_right_operand(w[:d].T)
                self.p[f"{stem}.in_kv.T"] = P.fixed_right_operand(w[d:].T)

    def _performance(self, weights: np.ndarray, times: np.ndarray, padding: np.ndarray) -> np.ndarray:
        """(B, T, E) weights at (B, T) seconds → μ (B, D) (``simple.VariationalEncoder``)."""
        cfg, p = self.config, self.p
        b = weights.shape[0]
        frames = _linear(p, "performance_encoder.embed", weights) + _sinusoidal(times * cfg.alibi_fps, cfg.dim)
        tokens = np.broadcast_to(p["performance_encoder.dist_tokens"], (b, 2, cfg.dim))
        h = np.concatenate([tokens, frames], axis=1)                                   # (B, 2+T, D)
        mask = _key_padding(np.concatenate([np.zeros((b, 2), bool), padding], axis=1), cfg.n_heads)
        for i in range(cfg.encoder_layers):
            name = f"performance_encoder.blocks.{i}"
            h = h + _attention(p, f"{name}.attn", _layer_norm(p, f"{name}.norm", h), mask, cfg.n_heads)
            h = h + _ffn(p, f"{name}.ffn", h)
        return _layer_norm(p, "performance_encoder.norm", h[:, 0])

    def _decode_coeffs(self, z_id: np.ndarray, z_perf: np.ndarray, times: np.ndarray) -> np.ndarray:
        """Codes (B, D), (B, D) at (B, T) seconds → (B, T, C) (``simple.QueryDecoder`` + shape decoder)."""
        cfg, p = self.config, self.p
        h = _sinusoidal(times * cfg.alibi_fps, cfg.dim)
        memory = np.stack([z_id, z_perf], axis=1)                                      # (B, 2, D)
        for i in range(cfg.decoder_layers):
            name = f"decoder.layers.{i}"
            x = _layer_norm(p, f"{name}.norm1", h)
            h = h + _mha(p, f"{name}.self_attn", x, x, cfg.n_heads)
            h = h + _mha(p, f"{name}.multihead_attn", _layer_norm(p, f"{name}.norm2", h), memory, cfg.n_heads)
            ff = _linear(p, f"{name}.linear2", _gelu(_linear(p, f"{name}.linear1", _layer_norm(p, f"{name}.norm3", h))))
            h = h + ff
        return _residual_mlp(p, "shape_decoder.mlp", h, cfg.mlp_layers)
