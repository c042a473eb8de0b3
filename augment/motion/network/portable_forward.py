"""Inference of the motion network with ``augment.portable`` arithmetic: the same bits on every CPU.

torch's CPU kernels (matrix products, GELU, softmax, sin) sum and round in orders that depend on
the instruction set (AVX2, AVX-512, NEON) and the thread count, so the same checkpoint decodes to
vertices that differ in the last bits between machines. ``PortableForward`` evaluates a
``MotionModel``'s encoders and decoder from its weights in float64, with exact fixed-point matrix
products (``portable.exact_matmul``) and portable transcendental functions, then rounds once to
float32. It matches the torch forward to
float32 precision (tested) and is what dataset generation decodes with; training stays in torch,
and the key-frame projection's gradient is ``portable_backward``. ``portable_simple`` and
``portable_simple_backward`` do the same for the ``simple`` baseline.

Shapes: B batch, T frames, N tokens, H heads, D width, C output coefficients, V vertices.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from ... import portable as P
from .model import MotionModel

_LN_EPS = 1e-5  # torch.nn.LayerNorm's default, used by every LayerNorm of the model


def _linear(p: dict[str, np.ndarray], name: str, x: np.ndarray) -> np.ndarray:
    """(..., in) → (..., out): ``x @ W.T + b`` (``portable.exact_matmul``)."""
    return P.exact_matmul(x, p[f"{name}.weight.T"]) + p[f"{name}.bias"]


def _layer_norm(p: dict[str, np.ndarray], name: str | None, x: np.ndarray) -> np.ndarray:
    mean = P.sum_axis(x, -1)[..., None] / x.shape[-1]
    centred = x - mean
    var = P.sum_axis(centred * centred, -1)[..., None] / x.shape[-1]
    y = centred / np.sqrt(var + _LN_EPS)
    return y if name is None else y * p[f"{name}.weight"] + p[f"{name}.bias"]


def _gelu(x: np.ndarray) -> np.ndarray:
    return 0.5 * x * (1.0 + P.erf(x / math.sqrt(2.0)))


def _softmax_last(x: np.ndarray) -> np.ndarray:
    """Softmax over the last axis; -inf entries (padded keys) get weight 0."""
    m = np.max(x, axis=-1, keepdims=True)
    z = x - m
    e = np.where(z < -700.0, 0.0, P.exp(np.maximum(z, -700.0)))
    return e / P.sum_axis(e, -1)[..., None]


def _attention(p: dict[str, np.ndarray], name: str, x: np.ndarray, mask: np.ndarray | None, n_heads: int) -> np.ndarray:
    """x: (B, N, D); mask: (B, H, N, N) additive or None → (B, N, D) (``layers.SelfAttention``)."""
    b, n, d = x.shape
    qkv = _linear(p, f"{name}.qkv", x).reshape(b, n, 3, n_heads, d // n_heads).transpose(2, 0, 3, 1, 4)
    q, k, v = qkv[0], qkv[1], qkv[2]                      # (B, H, N, Dh)
    scores = P.exact_matmul(q, np.swapaxes(k, -1, -2)) / math.sqrt(d // n_heads)
    if mask is not None:
        scores = scores + mask
    y = P.exact_matmul(_softmax_last(scores), v)           # (B, H, N, Dh)
    return _linear(p, f"{name}.out", y.transpose(0, 2, 1, 3).reshape(b, n, d))


def _ffn(p: dict[str, np.ndarray], name: str, h: np.ndarray) -> np.ndarray:
    x = _layer_norm(p, f"{name}.net.0", h)
    return _linear(p, f"{name}.net.3", _gelu(_linear(p, f"{name}.net.1", x)))


def _residual_mlp(p: dict[str, np.ndarray], name: str, x: np.ndarray, n_layers: int) -> np.ndarray:
    h = _linear(p, f"{name}.inp", x)
    for i in range(n_layers):
        h = h + _linear(p, f"{name}.blocks.{i}.2", _gelu(_layer_norm(p, f"{name}.blocks.{i}.0", h)))
    return _linear(p, f"{name}.out", h)


def _key_padding(padding: np.ndarray, n_heads: int) -> np.ndarray:
    """(B, N) bool → (B, H, N, N) additive mask: -inf at padded keys."""
    pad = np.where(padding, -np.inf, 0.0)[:, None, None, :]
    return np.broadcast_to(pad, (padding.shape[0], n_heads, padding.shape[1], padding.shape[1]))


class PortableForward:
    """Drop-in for a ``MotionModel`` at inference (``encode_identity``, ``encode_performance``,
    ``decode`` take and return torch tensors, as ``motion.edit`` calls them)."""

    covers: type = MotionModel
    """The torch model class whose forward this class re-implements."""

    def __init__(self, model: MotionModel) -> None:
        if not isinstance(model, self.covers):
            raise TypeError(f"{type(self).__name__} covers {self.covers.__name__}, not {type(model).__name__}")
        self.torch_model = model
        self.config = model.config
        self.space = model.space
        tensors = dict(model.named_parameters()) | dict(model.named_buffers())
        self.p: dict = {k: v.detach().cpu().double().numpy() for k, v in tensors.items() if v is not None}
        # weights rounded for exact_matmul once (the transposed right operands of every Linear)
        self.p.update({f"{k}.T": P.fixed_right_operand(v.T) for k, v in list(self.p.items())
                       if k.endswith(".weight") and v.ndim == 2})
        self.basis = P.fixed_right_operand(self.space.basis.double().numpy()) if self.space.mode == "basis" else None

    # ---- parts -----------------------------------------------------------------------------------
    def _time(self, times: np.ndarray) -> np.ndarray:
        """(B, T) seconds → (B, T, D) γ(t) (``TimeEncoder``)."""
        cfg, p = self.config, self.p
        x = (times / cfg.time_scale_s)[..., None]
        for i in range(cfg.time_layers):
            w0 = cfg.siren_w0 if i == 0 else cfg.siren_w0_hidden
            x = P.sin(w0 * _linear(p, f"time_encoder.siren.layers.{i}.linear", x))
        return _linear(p, "time_encoder.siren.readout", x)

    def _identity(self, coeffs: np.ndarray) -> np.ndarray:
        cfg, p = self.config, self.p
        x = coeffs
        if cfg.identity_whiten:
            dirs, gain = p["identity_encoder.whiten_dirs"], p["identity_encoder.whiten_gain"]
            x = x * p["identity_encoder.whiten_floor"] + P.exact_matmul(P.exact_matmul(x, dirs) * gain, dirs.T)
        return _residual_mlp(p, "identity_encoder.mlp", x, cfg.mlp_layers)

    def _performance(self, weights: np.ndarray, times: np.ndarray, padding: np.ndarray) -> np.ndarray:
        cfg, p = self.config, self.p
        b, t, _ = weights.shape
        frames = _linear(p, "performance_encoder.embed", weights) + self._time(times)
        query = np.broadcast_to(p["performance_encoder.query"], (b, 1, cfg.dim))
        h = np.concatenate([frames, query], axis=1)                                  # (B, T+1, D)
        pos = np.concatenate([times * cfg.alibi_fps, np.zeros((b, 1))], axis=1)
        dist = np.abs(pos[:, :, None] - pos[:, None, :])
        dist[:, -1, :] = 0.0                                                          # the query is global
        dist[:, :, -1] = 0.0
        mask = -p["performance_encoder.slopes"][None, :, None, None] * dist[:, None]
        key_pad = np.concatenate([padding, np.zeros((b, 1), bool)], axis=1)
        mask = mask + _key_padding(key_pad, cfg.n_heads)
        for i in range(cfg.encoder_layers):
            name = f"performance_encoder.blocks.{i}"
            h = h + _attention(p, f"{name}.attn", _layer_norm(p, f"{name}.norm", h), mask, cfg.n_heads)
            h = h + _ffn(p, f"{name}.ffn", h)
        return _linear(p, "performance_encoder.out", _layer_norm(p, "performance_encoder.norm", h[:, -1]))

    def _decode_coeffs(self, z_id: np.ndarray, z_perf: np.ndarray, times: np.ndarray) -> np.ndarray:
        cfg, p = self.config, self.p
        gamma = self._time(times)
        id_tokens, h = z_id[:, None] + gamma, z_perf[:, None] + gamma
        mask = _key_padding(np.zeros(times.shape, bool), cfg.n_heads)
        for i in range(cfg.decoder_layers):
            name = f"decoder.blocks.{i}"
            mod = _linear(p, f"{name}.modulation", id_tokens)
            scale, shift = mod[..., :cfg.dim], mod[..., cfg.dim:]
            x = _layer_norm(p, None, _linear(p, f"{name}.expression", h)) * (1.0 + scale) + shift
            h = h + _attention(p, f"{name}.attn", x, mask, cfg.n_heads)
            h = h + _ffn(p, f"{name}.ffn", h)
        inp = np.concatenate([h, id_tokens], axis=-1) if cfg.shape_identity else h
        return _residual_mlp(p, "shape_decoder.mlp", inp, cfg.mlp_layers)

    # ---- the MotionModel interface -------------------------------------------------------------
    @staticmethod
    def _np(x: torch.Tensor) -> np.ndarray:
        return x.detach().cpu().double().numpy()

    def encode_identity(self, neutral_coeffs: torch.Tensor) -> torch.Tensor:
        """(B, C) → z_id (B, D)."""
        return torch.from_numpy(self._identity(self._np(neutral_coeffs)).astype(np.float32))

    def encode_performance(self, weights: torch.Tensor, times: torch.Tensor, padding: torch.Tensor | None = None
                           ) -> torch.Tensor:
        """(B, T, E) weights at (B, T) seconds → z_perf (B, D)."""
        pad = np.zeros(tuple(weights.shape[:2]), bool) if padding is None else padding.cpu().numpy()
        return torch.from_numpy(self._performance(self._np(weights), self._np(times), pad).astype(np.float32))

    def decode(self, z_id: torch.Tensor, z_perf: torch.Tensor, times: torch.Tensor, padding: torch.Tensor | None = None
               ) -> torch.Tensor:
        """Codes (B, D), (B, D) at (B, T) seconds → vertices (B, T, V, 3) float32 metres."""
        if padding is not None and bool(padding.any()):
            raise ValueError("portable decode takes unpadded batches")
        coeffs = self._decode_coeffs(self._np(z_id), self._np(z_perf), self._np(times)).astype(np.float32)
        offsets = coeffs / np.float32(self.space.coeff_gain)
        if self.space.mode == "basis":
            offsets = P.exact_matmul(offsets, self.basis).astype(np.float32)
        out = self.space.canonical.numpy() + offsets.reshape(offsets.shape[:-1] + (self.space.n_vertices, 3))
        return torch.from_numpy(out.astype(np.float32))
