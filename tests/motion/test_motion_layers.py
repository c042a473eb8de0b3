"""ALiBi against a loop reference, SiRen init and continuity, residual MLP shapes."""

from __future__ import annotations

import math

import numpy as np
import torch

from augment.motion.network.layers import SineLayer, SirenMLP, alibi_bias, alibi_slopes, attention_mask
from augment.motion.network.model import MotionConfig, TimeEncoder


def test_alibi_slopes_follow_the_paper():
    assert torch.allclose(alibi_slopes(4), torch.tensor([2 ** -2, 2 ** -4, 2 ** -6, 2 ** -8]))
    assert torch.allclose(alibi_slopes(8), torch.tensor([2.0 ** -(i + 1) for i in range(8)]))
    # 6 heads: the 4-head sequence, then every other slope of the 8-head one (reference implementation)
    assert torch.allclose(alibi_slopes(6), torch.tensor([2 ** -2, 2 ** -4, 2 ** -6, 2 ** -8, 2 ** -1, 2 ** -3]))


def test_alibi_bias_matches_a_loop_reference_with_a_global_token():
    rng = np.random.default_rng(3)
    b, n, h = 2, 7, 4
    positions = torch.from_numpy(np.sort(rng.uniform(0, 40, (b, n)), axis=1)).float()
    is_global = torch.zeros(b, n, dtype=torch.bool)
    is_global[:, -1] = True
    slopes = alibi_slopes(h)
    got = alibi_bias(positions, slopes, is_global)
    want = np.zeros((b, h, n, n))
    for bi in range(b):
        for hi in range(h):
            m = 2.0 ** (-8.0 * (hi + 1) / h)
            for i in range(n):
                for j in range(n):
                    if is_global[bi, i] or is_global[bi, j]:
                        want[bi, hi, i, j] = 0.0
                    else:
                        want[bi, hi, i, j] = -m * abs(float(positions[bi, i]) - float(positions[bi, j]))
    np.testing.assert_allclose(got.numpy(), want, atol=1e-5)


def test_attention_mask_blocks_padded_keys_only():
    bias = torch.zeros(1, 2, 3, 3)
    pad = torch.tensor([[False, False, True]])
    mask = attention_mask(bias, pad, 2)
    assert torch.isinf(mask[..., 2]).all() and torch.isfinite(mask[..., :2]).all()


def test_siren_initialisation_bounds():
    first, hidden = SineLayer(1, 64, 30.0, first=True), SineLayer(64, 64, 30.0, first=False)
    assert first.linear.weight.abs().max() <= 1.0 + 1e-6
    bound = math.sqrt(6 / 64) / 30.0
    assert hidden.linear.weight.abs().max() <= bound + 1e-7
    assert hidden.linear.weight.abs().max() > 0.8 * bound  # uniform over the whole range, not a narrower one


def test_time_encoding_is_continuous_in_t():
    torch.manual_seed(0)
    enc = TimeEncoder(MotionConfig())
    t = torch.linspace(0.0, 16.0, 2001)  # 4x the time unit: extrapolation range included
    with torch.no_grad():
        g = enc(t)
        g_eps = enc(t + 1e-4)
        g_2eps = enc(t + 2e-4)
    d1 = (g_eps - g).norm(dim=-1)
    d2 = (g_2eps - g).norm(dim=-1)
    scale = g.norm(dim=-1).mean()
    assert float(d1.max()) < 1e-2 * float(scale), "a 0.1 ms step moved γ(t) by more than 1 %"
    # Lipschitz-like: doubling Δt about doubles the change (no jumps hidden below float resolution)
    ratio = (d2 / d1.clamp_min(1e-9))[d1 > 1e-6]
    assert 1.7 < float(ratio.median()) < 2.3
    assert float(scale) > 0.1  # γ is not a constant


def test_siren_mlp_shapes():
    mlp = SirenMLP(16, 32, 3, 30.0, 1.0)
    assert mlp(torch.zeros(2, 5)).shape == (2, 5, 16)
