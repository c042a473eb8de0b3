"""The paper's network (Chandran et al., SCA 2022): identity and performance codes → mesh sequences.

Time convention
---------------
``t_i`` is the time of output frame i in **seconds from the window start** (continuous; frame 0 at
``t = 0``). The network sees ``t / time_scale_s`` with a *fixed* ``time_scale_s`` (default 4 s, the
longest training window), never a per-sequence normalisation. So:

- retiming = the same duration with more (or fewer, or unevenly spaced) frames: ``t = linspace(0, D, n)``;
- extrapolation = times beyond the trained window: ``t = arange(0, 4 * D, 1 / fps)``.

The performance encoder sees the same times: γ(t) is added to its frame tokens
so z_perf can record *when* things happen in the window, which
ALiBi distances alone cannot tell it. Training may place each window at a random start time
(``TrainConfig.time_shift_max_s``, encoder and decoder shifted alike) so that γ(t) beyond one
window is seen; it is off by default because, from scratch, it slows learning the timing of motion,
and the shipped checkpoints were fine-tuned with it (see there).

Normalising each window to [0, 1] was rejected: a 2 s and an 8 s request would then map to the
same inputs, so extrapolation could not be expressed and playback speed would depend on length.

ALiBi positions of the performance encoder are the input frames' times × ``alibi_fps`` (frame units
at a reference rate), so takes of different frame rates see the same distances for the same motion.
The learned query token P sits at distance 0 from every frame (zero bias row and column): it
pools the whole sequence with no preference for its end, and it means the same thing for every
sequence length and padding.

The output space (rig-span basis or direct offsets) is in ``augment.motion.network.space``.
"""

from __future__ import annotations

import abc
from typing import Literal

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field
from torch import nn

from ...rig.model import FaceRig
from .layers import ResidualMLP, SirenMLP, StyledBlock, TransformerBlock, alibi_bias, alibi_slopes, attention_mask
from .space import OutputSpace, identity_whitening


class MotionConfig(BaseModel):
    """Network sizes and conventions (paper sizes by default). Stored as JSON in every checkpoint."""

    model_config = ConfigDict(frozen=True, extra="forbid", use_attribute_docstrings=True)

    kind: Literal["styled", "simple"] = "styled"
    """``styled``: the paper's style-modulated decoder; ``simple``: the ACTOR-like ablation baseline."""
    dim: int = Field(128, ge=8)
    """Token width; also the size of z_id and z_perf."""
    n_heads: int = Field(4, ge=1)
    """Attention heads in every transformer layer."""
    encoder_layers: int = Field(4, ge=1)
    """Transformer blocks of the performance encoder."""
    decoder_layers: int = Field(4, ge=1)
    """Style-modulated (or plain, for ``simple``) decoder layers."""
    ffn_hidden: int = Field(256, ge=8)
    """Hidden width of the transformer feed-forward blocks."""
    mlp_hidden: int = Field(256, ge=8)
    """Hidden width of the identity encoder and the shape decoder."""
    mlp_layers: int = Field(4, ge=1)
    """Residual layers of the identity encoder and of the shape decoder."""
    time_hidden: int = Field(128, ge=8)
    """Hidden width of the SiRen time encoder."""
    time_layers: int = Field(3, ge=1)
    """Sine layers of the SiRen time encoder."""
    siren_w0: float = Field(30.0, gt=0)
    """SiRen frequency factor of the first sine layer (Sitzmann et al.: 30)."""
    siren_w0_hidden: float = Field(1.0, gt=0)
    """SiRen frequency factor of the later sine layers."""
    time_scale_s: float = Field(4.0, gt=0)
    """Fixed time unit in seconds: the network sees t / time_scale_s (see the module docstring)."""
    alibi_fps: float = Field(30.0, gt=0)
    """Reference rate turning input frame times into ALiBi positions (frame units)."""
    output: Literal["basis", "direct"] = "basis"
    """Shape decoder output and identity encoder input: rig-span basis coefficients or all V×3 offsets."""
    offset_scale: float = Field(100.0, gt=0)
    """Network units per metre of offset (100: centimetres), so coefficients are O(1)."""
    identity_whiten: bool = True
    """Feed the identity encoder prior-whitened offsets: a fixed linear map (from the rig's identity
    modes) that gives every identity direction unit variance under the rig's prior, and leaves the
    directions outside the identity span at the largest mode's gain (no amplification). ICT's 100
    identity modes span a 60× range of sizes, so without it the small modes barely move the encoder's
    first layer (900 steps on ICT: 2.50 / 2.21 mm face / whole against 2.65 / 2.42). Off is the layout
    of checkpoints made before this option existed."""
    shape_identity: bool = True
    """``styled`` only: the shape decoder reads each frame's identity token (z_id + γ(t)) beside the
    decoder's output token. The decoder's stream is ``dim`` wide and must otherwise carry the
    identity and the expression at once: ICT needs 100 identity + 53 expression directions, more
    than 128, and a model trained without it drops its smallest identity modes (identity alone
    0.85 mm). 900 steps on ICT (whitened): 2.29 / 1.98 mm face / whole against 2.50 / 2.21; on the
    built-in head 1.55 / 1.10 against 1.55 / 1.11 (BENCHMARKS.md). Off is the layout of checkpoints
    made before this option existed."""
    simple_kl_weight: float = Field(1e-4, ge=0)
    """``simple`` only: weight of the KL term of the variational encoder."""
    simple_ffn_hidden: int | None = None
    """``simple`` only: feed-forward width; None picks the width matching the styled model's size."""


class IdentityEncoder(nn.Module):
    """Residual MLP (GeLU) on the neutral-minus-canonical offsets (as coefficients) → z_id (B, D),
    optionally through a fixed whitening map first (``MotionConfig.identity_whiten``)."""

    def __init__(self, n_coeffs: int, n_identity: int, cfg: MotionConfig) -> None:
        super().__init__()
        self.mlp = ResidualMLP(n_coeffs, cfg.mlp_hidden, cfg.dim, cfg.mlp_layers)
        # factors of the map (``space.identity_whitening``: dirs (C, K), gain (K,), floor ()), filled from
        # the rig and saved with the weights; None when off, so checkpoints without it hold no such entry
        on = cfg.identity_whiten
        self.register_buffer("whiten_dirs", torch.zeros(n_coeffs, n_identity) if on else None)
        self.register_buffer("whiten_gain", torch.zeros(n_identity) if on else None)
        self.register_buffer("whiten_floor", torch.ones(()) if on else None)

    def forward(self, neutral_coeffs: torch.Tensor) -> torch.Tensor:
        """(B, C) → (B, D)."""
        x = neutral_coeffs
        if self.whiten_dirs is not None:
            x = x * self.whiten_floor + ((x @ self.whiten_dirs) * self.whiten_gain) @ self.whiten_dirs.T
        return self.mlp(x)


class PerformanceEncoder(nn.Module):
    """Blend weights (B, T, E) → z_perf (B, D): linear embedding, ALiBi transformer, query token P."""

    def __init__(self, n_expressions: int, cfg: MotionConfig) -> None:
        super().__init__()
        self.alibi_fps = cfg.alibi_fps
        self.n_heads = cfg.n_heads
        self.embed = nn.Linear(n_expressions, cfg.dim)
        self.query = nn.Parameter(torch.randn(cfg.dim) * 0.02)  # P, appended after the last frame
        self.blocks = nn.ModuleList(TransformerBlock(cfg.dim, cfg.n_heads, cfg.ffn_hidden) for _ in range(cfg.encoder_layers))
        self.norm = nn.LayerNorm(cfg.dim)
        self.out = nn.Linear(cfg.dim, cfg.dim)
        self.register_buffer("slopes", alibi_slopes(cfg.n_heads), persistent=False)

    def forward(self, weights: torch.Tensor, times: torch.Tensor, padding: torch.Tensor,
                gamma: torch.Tensor | None = None) -> torch.Tensor:
        """weights: (B, T, E); times: (B, T) seconds; padding: (B, T) bool, True at padded frames;
        gamma: (B, T, D) time encodings added to the frame tokens, or None."""
        b, t, _ = weights.shape
        frames = self.embed(weights) if gamma is None else self.embed(weights) + gamma
        tokens = torch.cat([frames, self.query.expand(b, 1, -1)], dim=1)  # (B, T+1, D)
        positions = torch.cat([times * self.alibi_fps, times.new_zeros(b, 1)], dim=1)  # P's value is unused
        is_global = torch.zeros(b, t + 1, dtype=torch.bool, device=weights.device)
        is_global[:, -1] = True
        key_pad = torch.cat([padding, padding.new_zeros(b, 1)], dim=1)
        mask = attention_mask(alibi_bias(positions.float(), self.slopes, is_global), key_pad, self.n_heads)
        h = tokens
        for block in self.blocks:
            h = block(h, mask)
        return self.out(self.norm(h[:, -1]))


class TimeEncoder(nn.Module):
    """γ(t): SiRen MLP of t / time_scale_s (t in seconds from the window start) → (..., D)."""

    def __init__(self, cfg: MotionConfig) -> None:
        super().__init__()
        self.time_scale_s = cfg.time_scale_s
        self.siren = SirenMLP(cfg.dim, cfg.time_hidden, cfg.time_layers, cfg.siren_w0, cfg.siren_w0_hidden)

    def forward(self, times: torch.Tensor) -> torch.Tensor:
        return self.siren(times.float() / self.time_scale_s)


class StyledDecoder(nn.Module):
    """Performance tokens z_perf + γ(t) modulated per layer by identity tokens z_id + γ(t) → (B, T, D)."""

    def __init__(self, cfg: MotionConfig) -> None:
        super().__init__()
        self.n_heads = cfg.n_heads
        self.blocks = nn.ModuleList(StyledBlock(cfg.dim, cfg.n_heads, cfg.ffn_hidden) for _ in range(cfg.decoder_layers))

    def forward(self, id_tokens: torch.Tensor, perf_tokens: torch.Tensor, padding: torch.Tensor) -> torch.Tensor:
        """id_tokens, perf_tokens: (B, T, D); padding: (B, T) bool → (B, T, D)."""
        mask = attention_mask(None, padding, self.n_heads)
        h = perf_tokens
        for block in self.blocks:
            h = block(h, id_tokens, mask)
        return h


class ShapeDecoder(nn.Module):
    """Residual MLP per frame (B, T, D) → offset coefficients (B, T, C); starts at the canonical face.

    ``n_in`` = D, or 2D when it also reads the frame's identity token (``MotionConfig.shape_identity``)."""

    def __init__(self, n_coeffs: int, cfg: MotionConfig, n_in: int | None = None) -> None:
        super().__init__()
        self.mlp = ResidualMLP(n_in or cfg.dim, cfg.mlp_hidden, n_coeffs, cfg.mlp_layers)
        nn.init.zeros_(self.mlp.out.weight)
        nn.init.zeros_(self.mlp.out.bias)

    def forward(self, h: torch.Tensor, id_tokens: torch.Tensor | None = None) -> torch.Tensor:
        """h: (B, T, D); id_tokens: (B, T, D) when the decoder reads them, else None → (B, T, C)."""
        return self.mlp(h if id_tokens is None else torch.cat([h, id_tokens], dim=-1))


class MotionBase(nn.Module, abc.ABC):
    """What every motion model offers: encode identity/performance, decode codes at times → meshes."""

    config: MotionConfig
    space: OutputSpace

    def set_identity_whitening(self) -> None:
        """Fill the identity encoder's whitening map from the rig (``MotionConfig.identity_whiten``)."""
        if self.config.identity_whiten:
            dirs, gain, floor = identity_whitening(self.space.identity_coeffs.numpy())
            enc = self.identity_encoder
            enc.whiten_dirs.copy_(torch.from_numpy(dirs.astype(np.float32)))
            enc.whiten_gain.copy_(torch.from_numpy(gain.astype(np.float32)))
            enc.whiten_floor.fill_(floor)

    def encode_identity(self, neutral_coeffs: torch.Tensor) -> torch.Tensor:
        """(B, C) neutral offsets as coefficients (``space.encode``) → z_id (B, D)."""
        return self.identity_encoder(neutral_coeffs)

    @abc.abstractmethod
    def encode_performance(self, weights: torch.Tensor, times: torch.Tensor, padding: torch.Tensor | None = None
                           ) -> torch.Tensor:
        """(B, T, E) weights at (B, T) times (seconds) → z_perf (B, D) (the mean code for ``simple``)."""

    @abc.abstractmethod
    def decode_coeffs(self, z_id: torch.Tensor, z_perf: torch.Tensor, times: torch.Tensor,
                      padding: torch.Tensor | None = None) -> torch.Tensor:
        """Codes (B, D), (B, D) and output times (B, T) in seconds → coefficients (B, T, C)."""

    def decode(self, z_id: torch.Tensor, z_perf: torch.Tensor, times: torch.Tensor,
               padding: torch.Tensor | None = None) -> torch.Tensor:
        """Codes and times (B, T) → vertices (B, T, V, 3) in metres."""
        return self.space.canonical + self.space.decode(self.decode_coeffs(z_id, z_perf, times, padding))

    def reconstruct(self, neutral_coeffs: torch.Tensor, weights: torch.Tensor, times: torch.Tensor,
                    padding: torch.Tensor, generator: torch.Generator | None = None,
                    decode_times: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Training forward: (B, T, C) coefficients and a (scalar) regulariser (0 for ``styled``).

        ``generator`` feeds the variational sampling of ``simple``; the styled model draws nothing.
        ``decode_times`` (B, T): the output times, when they differ from the input's (time-shift
        augmentation); default ``times``.
        """
        z_id = self.encode_identity(neutral_coeffs)
        out_times = times if decode_times is None else decode_times
        # a shifted window is one that starts later: the encoder's γ(t) moves with the decoder's
        z_perf = self.encode_performance(weights, out_times, padding)
        return self.decode_coeffs(z_id, z_perf, out_times, padding), z_perf.new_zeros(())


def styled_parts(cfg: MotionConfig, n_coeffs: int, n_expressions: int, n_identity: int) -> dict[str, nn.Module]:
    """The trainable parts of ``MotionModel`` (built on the meta device to count parameters cheaply)."""
    return {"identity_encoder": IdentityEncoder(n_coeffs, n_identity, cfg),
            "performance_encoder": PerformanceEncoder(n_expressions, cfg),
            "time_encoder": TimeEncoder(cfg),
            "decoder": StyledDecoder(cfg),
            "shape_decoder": ShapeDecoder(n_coeffs, cfg, 2 * cfg.dim if cfg.shape_identity else cfg.dim)}


class MotionModel(MotionBase):
    """The paper's model: identity encoder, ALiBi performance encoder, SiRen time, styled decoder."""

    def __init__(self, cfg: MotionConfig, rig: FaceRig, mix: np.ndarray | None = None) -> None:
        super().__init__()
        self.config = cfg
        self.space = OutputSpace(rig, cfg.output, cfg.offset_scale, mix)
        for name, part in styled_parts(cfg, self.space.n_coeffs, rig.n_expressions, rig.n_identity).items():
            self.add_module(name, part)
        self.set_identity_whitening()

    def encode_performance(self, weights, times, padding=None):
        if padding is None:
            padding = torch.zeros(weights.shape[:2], dtype=torch.bool, device=weights.device)
        return self.performance_encoder(weights, times, padding, self.time_encoder(times))

    def decode_coeffs(self, z_id, z_perf, times, padding=None):
        if padding is None:
            padding = torch.zeros(times.shape, dtype=torch.bool, device=times.device)
        gamma = self.time_encoder(times)  # (B, T, D)
        id_tokens = z_id[:, None] + gamma
        h = self.decoder(id_tokens, z_perf[:, None] + gamma, padding)
        return self.shape_decoder(h, id_tokens if self.config.shape_identity else None)


def count_parameters(*modules: nn.Module) -> int:
    return sum(p.numel() for m in modules for p in m.parameters())
