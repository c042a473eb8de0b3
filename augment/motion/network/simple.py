"""The Simple baseline of the paper's ablation, after ACTOR (Petrovich et al., 2021).

Variational transformer encoder: learned μ and logσ tokens prepended to the embedded frames (with
sinusoidal positional encodings of the frame times); their outputs parameterise q(z_perf).
Standard transformer decoder: one query per output frame, the sinusoidal encoding of its time,
cross-attending to the two memory tokens [z_id, z_perf]. Identity encoder and shape decoder are
the same as the styled model's, so the ablation isolates the decoder design. Its feed-forward
width is chosen so that the parameter count is within 10 % of the styled model's (see
``matched_ffn_hidden``).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from ...rig.model import FaceRig
from .layers import TransformerBlock, attention_mask, sinusoidal_encoding
from .model import (IdentityEncoder, MotionBase, MotionConfig, MotionModel, ShapeDecoder,
                    count_parameters, styled_parts)
from .space import OutputSpace

_MAX_PERIOD = 10_000.0  # the transformer's positional-encoding period, in frame units


class VariationalEncoder(nn.Module):
    """(B, T, E) weights → (μ, logσ), each (B, D)."""

    def __init__(self, n_expressions: int, cfg: MotionConfig, ffn_hidden: int) -> None:
        super().__init__()
        self.dim, self.n_heads, self.fps = cfg.dim, cfg.n_heads, cfg.alibi_fps
        self.embed = nn.Linear(n_expressions, cfg.dim)
        self.dist_tokens = nn.Parameter(torch.randn(2, cfg.dim) * 0.02)  # μ and logσ queries
        self.blocks = nn.ModuleList(TransformerBlock(cfg.dim, cfg.n_heads, ffn_hidden) for _ in range(cfg.encoder_layers))
        self.norm = nn.LayerNorm(cfg.dim)

    def forward(self, weights: torch.Tensor, times: torch.Tensor, padding: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        b = weights.shape[0]
        frames = self.embed(weights) + sinusoidal_encoding(times * self.fps, self.dim, _MAX_PERIOD)
        h = torch.cat([self.dist_tokens.expand(b, -1, -1), frames], dim=1)  # (B, 2+T, D)
        key_pad = torch.cat([padding.new_zeros(b, 2), padding], dim=1)
        mask = attention_mask(None, key_pad, self.n_heads)
        for block in self.blocks:
            h = block(h, mask)
        h = self.norm(h)
        return h[:, 0], h[:, 1]


class QueryDecoder(nn.Module):
    """Sinusoidal time queries (B, T, D), self-attention + cross-attention to [z_id, z_perf] → (B, T, D)."""

    def __init__(self, cfg: MotionConfig, ffn_hidden: int) -> None:
        super().__init__()
        self.dim, self.fps = cfg.dim, cfg.alibi_fps
        self.layers = nn.ModuleList(
            nn.TransformerDecoderLayer(cfg.dim, cfg.n_heads, ffn_hidden, dropout=0.0, activation="gelu",
                                       batch_first=True, norm_first=True) for _ in range(cfg.decoder_layers))

    def forward(self, z_id: torch.Tensor, z_perf: torch.Tensor, times: torch.Tensor, padding: torch.Tensor
                ) -> torch.Tensor:
        h = sinusoidal_encoding(times * self.fps, self.dim, _MAX_PERIOD)
        memory = torch.stack([z_id, z_perf], dim=1)  # (B, 2, D)
        for layer in self.layers:
            h = layer(h, memory, tgt_key_padding_mask=padding)
        return h


def simple_parts(cfg: MotionConfig, n_coeffs: int, n_expressions: int, n_identity: int, ffn_hidden: int
                 ) -> dict[str, nn.Module]:
    return {"identity_encoder": IdentityEncoder(n_coeffs, n_identity, cfg),
            "performance_encoder": VariationalEncoder(n_expressions, cfg, ffn_hidden),
            "decoder": QueryDecoder(cfg, ffn_hidden),
            "shape_decoder": ShapeDecoder(n_coeffs, cfg)}


def matched_ffn_hidden(cfg: MotionConfig, n_coeffs: int, n_expressions: int, n_identity: int) -> int:
    """Feed-forward width making the Simple model's parameter count closest to the styled model's.

    Parameter count is affine in the width, so two meta-device builds give the exact solution.
    """
    with torch.device("meta"):
        target = count_parameters(*styled_parts(cfg, n_coeffs, n_expressions, n_identity).values())
        lo, hi = (count_parameters(*simple_parts(cfg, n_coeffs, n_expressions, n_identity, w).values())
                  for w in (8, 1032))
    per_unit = (hi - lo) / 1024
    return max(8, int(round(8 + (target - lo) / per_unit)))


class SimpleModel(MotionBase):
    """ACTOR-like baseline with the same interface as ``MotionModel`` (z_perf = μ at inference)."""

    def __init__(self, cfg: MotionConfig, rig: FaceRig, mix: np.ndarray | None = None) -> None:
        super().__init__()
        self.config = cfg
        self.space = OutputSpace(rig, cfg.output, cfg.offset_scale, mix)
        ffn = cfg.simple_ffn_hidden or matched_ffn_hidden(cfg, self.space.n_coeffs, rig.n_expressions, rig.n_identity)
        self.ffn_hidden = ffn
        for name, part in simple_parts(cfg, self.space.n_coeffs, rig.n_expressions, rig.n_identity, ffn).items():
            self.add_module(name, part)
        self.set_identity_whitening()

    def _posterior(self, weights, times, padding):
        if padding is None:
            padding = torch.zeros(weights.shape[:2], dtype=torch.bool, device=weights.device)
        return self.performance_encoder(weights, times, padding)

    def encode_performance(self, weights, times, padding=None):
        return self._posterior(weights, times, padding)[0]

    def decode_coeffs(self, z_id, z_perf, times, padding=None):
        if padding is None:
            padding = torch.zeros(times.shape, dtype=torch.bool, device=times.device)
        return self.shape_decoder(self.decoder(z_id, z_perf, times, padding))

    def reconstruct(self, neutral_coeffs, weights, times, padding, generator: torch.Generator | None = None,
                    decode_times: torch.Tensor | None = None):
        """Reparameterised sample of z_perf while training; returns (coefficients, weighted KL)."""
        z_id = self.encode_identity(neutral_coeffs)
        mu, log_sigma = self._posterior(weights, times, padding)
        z_perf = mu
        if self.training:
            eps = torch.randn(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
            z_perf = mu + log_sigma.exp() * eps
        kl = 0.5 * (mu.square() + (2 * log_sigma).exp() - 1 - 2 * log_sigma).sum(-1).mean()
        out_times = times if decode_times is None else decode_times
        return self.decode_coeffs(z_id, z_perf, out_times, padding), self.config.simple_kl_weight * kl


def build_model(cfg: MotionConfig, rig: FaceRig, mix: np.ndarray | None = None) -> MotionBase:
    """The model ``cfg.kind`` names, for ``rig`` (``mix``: a checkpoint's output-space mix, see OutputSpace)."""
    return MotionModel(cfg, rig, mix) if cfg.kind == "styled" else SimpleModel(cfg, rig, mix)
