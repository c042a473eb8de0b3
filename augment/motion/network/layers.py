"""Building blocks of the motion networks: ALiBi bias, biased attention, SiRen, style modulation, MLPs.

Pure functions for the math (``alibi_slopes``, ``alibi_bias``, ``attention_mask``); modules only hold
parameters. Shapes: B batch, N tokens, T frames, H heads, D model width.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F


# ---- ALiBi ---------------------------------------------------------------------------------------
def alibi_slopes(n_heads: int) -> torch.Tensor:
    """(H,) head slopes of Press et al. (2022): the geometric sequence 2^(-8 i / H), i = 1..H.

    For a head count that is not a power of two, the sequence of the next lower power of two is
    extended with every other slope of the next higher one, as in the reference implementation.
    """
    def pow2(n: int) -> list[float]:
        start = 2.0 ** (-8.0 / n)
        return [start ** (i + 1) for i in range(n)]

    if math.log2(n_heads).is_integer():
        return torch.tensor(pow2(n_heads))
    lower = 2 ** math.floor(math.log2(n_heads))
    return torch.tensor(pow2(lower) + pow2(2 * lower)[0::2][: n_heads - lower])


def alibi_bias(positions: torch.Tensor, slopes: torch.Tensor, is_global: torch.Tensor | None = None) -> torch.Tensor:
    """(B, H, N, N) additive attention bias ``-slope_h * |p_i - p_j|``.

    positions: (B, N) token positions (frame units; they may be fractional).
    slopes: (H,). is_global: (B, N) bool; a global token (the performance query P) sits at distance 0
    from every token, so its bias row and column are zero: it summarises the whole sequence with no
    preference for any part of it, whatever the sequence length.
    """
    dist = (positions[:, :, None] - positions[:, None, :]).abs()  # (B, N, N)
    if is_global is not None:
        either = is_global[:, :, None] | is_global[:, None, :]
        dist = dist.masked_fill(either, 0.0)
    return -slopes.to(dist)[None, :, None, None] * dist[:, None]


def attention_mask(bias: torch.Tensor | None, key_padding: torch.Tensor | None, n_heads: int) -> torch.Tensor | None:
    """Float mask for ``scaled_dot_product_attention``: bias plus -inf at padded keys.

    bias: (B, H, N, N) or None; key_padding: (B, N) bool, True where the token is padding.
    Every sequence holds at least one real token, so no query row is fully masked.
    """
    if key_padding is None:
        return bias
    pad = torch.zeros(key_padding.shape, dtype=torch.float32, device=key_padding.device)
    pad = pad.masked_fill(key_padding, float("-inf"))[:, None, None, :]  # (B, 1, 1, N)
    if bias is None:
        return pad.expand(-1, n_heads, key_padding.shape[1], -1)
    return bias + pad


# ---- attention and blocks ------------------------------------------------------------------------
class SelfAttention(nn.Module):
    """Multi-head self-attention taking an additive float mask (bias and padding)."""

    def __init__(self, dim: int, n_heads: int) -> None:
        super().__init__()
        if dim % n_heads:
            raise ValueError(f"width {dim} is not divisible by {n_heads} heads")
        self.n_heads = n_heads
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """x: (B, N, D); mask: (B, H, N, N) float or None → (B, N, D)."""
        b, n, d = x.shape
        q, k, v = self.qkv(x).view(b, n, 3, self.n_heads, d // self.n_heads).permute(2, 0, 3, 1, 4)
        if mask is not None:
            mask = mask.to(q.dtype)
        y = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)  # (B, H, N, Dh)
        return self.out(y.transpose(1, 2).reshape(b, n, d))


class FeedForward(nn.Module):
    """LayerNorm → Linear → GeLU → Linear (used inside a residual)."""

    def __init__(self, dim: int, hidden: int) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.LayerNorm(dim), nn.Linear(dim, hidden), nn.GELU(), nn.Linear(hidden, dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class TransformerBlock(nn.Module):
    """Pre-LayerNorm transformer block: h + Attn(LN(h)), then h + FFN(h)."""

    def __init__(self, dim: int, n_heads: int, ffn_hidden: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.attn = SelfAttention(dim, n_heads)
        self.ffn = FeedForward(dim, ffn_hidden)

    def forward(self, h: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """h: (B, N, D); mask: (B, H, N, N) float or None."""
        h = h + self.attn(self.norm(h), mask)
        return h + self.ffn(h)


class StyledBlock(nn.Module):
    """Style-modulated transformer layer of the decoder (the paper's identity-modulated performance decoder).

    The running tokens are the performance tokens. An affine map turns each into this layer's
    expression token ``e``, which the same frame's identity token ``s`` modulates, StyleGAN-like,
    before the Q/K/V projections: ``x = LN(e) * (1 + scale(s)) + shift(s)``; then ``h + Attn(x)``
    and ``h + FFN(h)``. The feed-forward blocks thus see each frame's performance token
    z_perf + γ(t) directly and can shape motion per frame. The scale starts at 1 (zero-initialised);
    the shift keeps PyTorch's default initialisation, since identity reaches the stream only through
    the modulation.
    """

    def __init__(self, dim: int, n_heads: int, ffn_hidden: int) -> None:
        super().__init__()
        self.expression = nn.Linear(dim, dim)  # performance token → layer-specific expression token
        self.modulation = nn.Linear(dim, 2 * dim)  # style token → (scale, shift)
        with torch.no_grad():
            self.modulation.weight[:dim].zero_()
            self.modulation.bias.zero_()
        self.norm = nn.LayerNorm(dim, elementwise_affine=False)
        self.attn = SelfAttention(dim, n_heads)
        self.ffn = FeedForward(dim, ffn_hidden)

    def forward(self, h: torch.Tensor, style_tokens: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """h: (B, T, D) performance tokens; style_tokens: (B, T, D) identity tokens; mask: (B, H, T, T) or None."""
        scale, shift = self.modulation(style_tokens).chunk(2, dim=-1)
        x = self.norm(self.expression(h)) * (1.0 + scale) + shift
        h = h + self.attn(x, mask)
        return h + self.ffn(h)


# ---- SiRen ---------------------------------------------------------------------------------------
class SineLayer(nn.Module):
    """``sin(w0 * (W x + b))`` with the SiRen initialisation of Sitzmann et al. (2020).

    First layer: W ~ U(-1/in, 1/in); later layers: W ~ U(-sqrt(6/in)/w0, sqrt(6/in)/w0), which keeps
    the pre-activations of every layer distributed like those of the first one.
    """

    def __init__(self, n_in: int, n_out: int, w0: float, first: bool) -> None:
        super().__init__()
        self.w0 = w0
        self.linear = nn.Linear(n_in, n_out)
        bound = 1.0 / n_in if first else math.sqrt(6.0 / n_in) / w0
        with torch.no_grad():
            self.linear.weight.uniform_(-bound, bound)
            self.linear.bias.uniform_(-bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.sin(self.w0 * self.linear(x))


class SirenMLP(nn.Module):
    """Continuous scalar → (D,) feature map: ``n_layers`` sine layers then a linear read-out."""

    def __init__(self, dim: int, hidden: int, n_layers: int, w0_first: float, w0_hidden: float) -> None:
        super().__init__()
        layers = [SineLayer(1, hidden, w0_first, first=True)]
        layers += [SineLayer(hidden, hidden, w0_hidden, first=False) for _ in range(n_layers - 1)]
        self.layers = nn.Sequential(*layers)
        self.readout = nn.Linear(hidden, dim)
        bound = math.sqrt(6.0 / hidden) / w0_hidden
        with torch.no_grad():
            self.readout.weight.uniform_(-bound, bound)

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        """t: (...) float → (..., D)."""
        return self.readout(self.layers(t.unsqueeze(-1)))


# ---- MLPs ----------------------------------------------------------------------------------------
class ResidualMLP(nn.Module):
    """Input projection, ``n_layers`` residual blocks ``h + Linear(GeLU(LN(h)))``, output projection ``Linear(h)``
    (no LayerNorm before it: the stream keeps its magnitude, which linear identity and expression
    offsets need)."""

    def __init__(self, n_in: int, hidden: int, n_out: int, n_layers: int) -> None:
        super().__init__()
        self.inp = nn.Linear(n_in, hidden)
        self.blocks = nn.ModuleList(
            nn.Sequential(nn.LayerNorm(hidden), nn.GELU(), nn.Linear(hidden, hidden)) for _ in range(n_layers))
        self.out = nn.Linear(hidden, n_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x: (..., n_in) → (..., n_out)."""
        h = self.inp(x)
        for block in self.blocks:
            h = h + block(h)
        return self.out(h)


def sinusoidal_encoding(t: torch.Tensor, dim: int, max_period: float) -> torch.Tensor:
    """(...) times → (..., dim) fixed sin/cos features (the transformer's positional encoding).

    Angular frequencies are geometric from 1 down to 1/max_period rad per unit of t.
    """
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, device=t.device, dtype=torch.float32) / half)
    ang = t.float().unsqueeze(-1) * freqs
    return torch.cat([torch.sin(ang), torch.cos(ang)], dim=-1)
