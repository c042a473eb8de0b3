"""Padding invariance, the rig-span output basis, parameter matching of the Simple baseline."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from augment.errors import InputError

from augment.motion.network import space as space_module
from augment.motion.training.data import pad_windows
from augment.motion.network.model import MotionConfig, count_parameters
from augment.motion.network.space import OutputSpace, dense_whitening, identity_whitening, rig_span_basis
from augment.motion.network.simple import build_model


@pytest.mark.parametrize("options", [{"kind": "styled"}, {"kind": "styled", "shape_identity": False}, {"kind": "simple"}],
                         ids=["styled", "styled-without_shape_identity", "simple"])
def test_sequence_decodes_the_same_alone_and_padded_in_a_batch(options, motion_rig, motion_takes, tiny_config):
    torch.manual_seed(1)
    model = build_model(tiny_config.model_copy(update=options), motion_rig).eval()
    short = motion_takes["apfel"].window(100, 37)
    longer = motion_takes["alex_rom_3"].window(400, 90)
    rng = np.random.default_rng(0)
    ident = rng.standard_normal((2, motion_rig.n_identity))
    alone = pad_windows([short], ident[:1]).to_torch("cpu")
    both = pad_windows([short, longer], ident[[0, 1]]).to_torch("cpu")
    assert both["padding"][0].sum() == 90 - 37
    # make the padded frames garbage: the mask must hide them
    both["weights"][0, 37:] = 5.0
    with torch.no_grad():
        outs = []
        for t in (alone, both):
            z_id = model.encode_identity(t["identity"] @ model.space.identity_coeffs)
            z_perf = model.encode_performance(t["weights"], t["times"], t["padding"])
            outs.append((z_perf[0], model.decode_coeffs(z_id, z_perf, t["times"], t["padding"])[0, :37]))
    torch.testing.assert_close(outs[1][0], outs[0][0], atol=2e-5, rtol=1e-4)
    torch.testing.assert_close(outs[1][1], outs[0][1], atol=2e-5, rtol=1e-4)


def test_output_basis_is_orthonormal_exact_and_deterministic(motion_rig):
    basis, mix = rig_span_basis(motion_rig)
    assert basis.shape == (motion_rig.n_identity + motion_rig.n_expressions, motion_rig.n_vertices * 3)
    np.testing.assert_allclose(basis @ basis.T, np.eye(len(basis)), atol=1e-9)
    space_module._BASIS_CACHE.clear()  # recompute, not the cached array
    np.testing.assert_array_equal(basis, rig_span_basis(motion_rig)[0])
    # The stored mix rebuilds the same basis from the rig's modes (what a checkpoint load does).
    np.testing.assert_allclose(rig_span_basis(motion_rig, mix)[0], basis, atol=1e-12)
    space = OutputSpace(motion_rig, "basis", 100.0)
    rng = np.random.default_rng(2)
    a, e = rng.standard_normal((3, motion_rig.n_identity)), rng.uniform(0, 1, (3, motion_rig.n_expressions))
    offsets = torch.from_numpy(motion_rig.evaluate(a, e) - motion_rig.canonical)
    back = space.decode(space.encode(offsets))
    assert float((back - offsets).norm(dim=-1).max()) < 2e-6  # metres: exact for rig meshes (float32)
    # the weight→coefficient tables give the same coefficients as projecting the meshes
    coeffs = torch.from_numpy(a).float() @ space.identity_coeffs + torch.from_numpy(e).float() @ space.expression_coeffs
    torch.testing.assert_close(coeffs, space.encode(offsets), atol=1e-4, rtol=1e-4)


def test_squared_error_means_the_same_in_both_output_modes(motion_rig):
    basis, direct = OutputSpace(motion_rig, "basis", 100.0), OutputSpace(motion_rig, "direct", 100.0)
    rng = np.random.default_rng(5)
    x, y = (torch.from_numpy(motion_rig.evaluate(rng.standard_normal(motion_rig.n_identity), None)
                             - motion_rig.canonical) for _ in range(2))
    want = float((x - y).square().sum(-1).mean()) * 100.0 ** 2
    assert float(basis.sq_error(basis.encode(x), basis.encode(y))) == pytest.approx(want, rel=1e-3)
    assert float(direct.sq_error(direct.encode(x), direct.encode(y))) == pytest.approx(want, rel=1e-3)


def test_weighted_squared_error_is_the_weighted_vertex_mean_in_both_output_modes(motion_rig):
    """``TrainConfig.loss_emphasis``: the blink region weighs 10, the loss is still a mean over vertices."""
    from augment.motion.training.train import emphasis_weights

    weights = emphasis_weights(motion_rig, {"eyeBlink_L": 10.0, "eyeBlink_R": 10.0})
    names = list(motion_rig.expression_names)
    lids = [np.linalg.norm(motion_rig.expression_basis[names.index(n)], axis=-1) for n in ("eyeBlink_L", "eyeBlink_R")]
    assert all((weights[lid > 0.05 * lid.max()] == 10).all() for lid in lids)
    assert (weights[(lids[0] == 0) & (lids[1] == 0)] == 1).all()
    assert 0.01 < (weights == 10).mean() < 0.2  # the eyelids with their lashes, not the face
    rng = np.random.default_rng(6)
    x, y = (torch.from_numpy(motion_rig.evaluate(rng.standard_normal(motion_rig.n_identity),
                                                 rng.uniform(0, 1, motion_rig.n_expressions)) - motion_rig.canonical)
            for _ in range(2))
    w = torch.from_numpy(weights / weights.mean())
    want = float(((x - y).square().sum(-1).double() * w).mean()) * 100.0 ** 2
    for mode in ("basis", "direct"):
        space = OutputSpace(motion_rig, mode, 100.0)
        got = float(space.sq_error(space.encode(x), space.encode(y), space.vertex_metric(weights)))
        assert got == pytest.approx(want, rel=1e-3), mode
    with pytest.raises(InputError, match="loss_emphasis.*eyeBlink"):
        emphasis_weights(motion_rig, {"eyeBlinkLeft": 10.0})


def test_simple_baseline_parameter_count_is_matched(motion_rig):
    cfg = MotionConfig()
    styled, simple = build_model(cfg, motion_rig), build_model(cfg.model_copy(update={"kind": "simple"}), motion_rig)
    n_styled, n_simple = count_parameters(styled), count_parameters(simple)
    assert abs(n_simple - n_styled) / n_styled < 0.10, (n_styled, n_simple)
    assert n_styled > 1_000_000  # paper-sized, not a toy


def test_decode_shapes_and_any_length(motion_rig, tiny_config):
    model = build_model(tiny_config, motion_rig).eval()
    z = torch.zeros(1, tiny_config.dim)
    with torch.no_grad():
        for n in (1, 45, 600):
            verts = model.decode(z, z, torch.arange(n, dtype=torch.float32)[None] / 30.0)
            assert verts.shape == (1, n, motion_rig.n_vertices, 3)
            # the shape decoder starts at the canonical face
            torch.testing.assert_close(verts[0, 0], torch.from_numpy(motion_rig.canonical), atol=1e-6, rtol=0)


def _perturbed(model: torch.nn.Module, seed: int) -> torch.nn.Module:
    """Every parameter nudged (the zero-initialised modulations included), so every path is live."""
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.05 * torch.randn(p.shape, generator=gen))
    return model.eval()


def test_the_identity_tokens_modulate_the_performance_stream(tiny_config):
    from augment.motion.network.model import StyledDecoder

    torch.manual_seed(3)
    id_tok, perf_tok = torch.randn(2, 1, 9, tiny_config.dim).unbind(0)
    padding = torch.zeros(1, 9, dtype=torch.bool)
    dec = _perturbed(StyledDecoder(tiny_config), 0)

    def run(ident, perf):
        with torch.no_grad():
            return dec(ident, perf, padding)

    out = run(id_tok, perf_tok)
    assert float((run(id_tok * 0, perf_tok) - out).abs().max()) > 1e-4  # the identity tokens modulate
    for block in dec.blocks:  # without modulation only the performance stream is left
        block.modulation.weight.data.zero_(), block.modulation.bias.data.zero_()
    out = run(id_tok, perf_tok)
    torch.testing.assert_close(run(id_tok * 0, perf_tok), out)
    assert float((run(id_tok, perf_tok * 0) - out).abs().max()) > 1e-3


@pytest.mark.parametrize("shape_identity", [True, False])
def test_identity_reaches_the_shape_decoder_past_the_stream_only_with_shape_identity(shape_identity, motion_rig, tiny_config):
    torch.manual_seed(6)
    model = _perturbed(build_model(tiny_config.model_copy(update={"shape_identity": shape_identity}), motion_rig), 2)
    for block in model.decoder.blocks:  # cut the identity's only way into the decoder's stream
        block.modulation.weight.data.zero_(), block.modulation.bias.data.zero_()
    times = torch.arange(12, dtype=torch.float32)[None] / 30
    z_perf, z_id = torch.randn(2, 1, tiny_config.dim).unbind(0)
    with torch.no_grad():
        moved = float((model.decode_coeffs(z_id, z_perf, times) - model.decode_coeffs(z_id * 0, z_perf, times)).abs().max())
    assert moved > 1e-3 if shape_identity else moved < 1e-6, moved
    expected = 2 * tiny_config.dim if shape_identity else tiny_config.dim
    assert model.shape_decoder.mlp.inp.in_features == expected


def test_performance_code_sees_absolute_time(motion_rig, motion_takes, tiny_config):
    torch.manual_seed(2)
    model = _perturbed(build_model(tiny_config, motion_rig), 1)
    w = torch.from_numpy(motion_takes["apfel"].window(50, 40).weights)[None]
    t = torch.arange(40, dtype=torch.float32)[None] / 30
    with torch.no_grad():
        moved = float((model.encode_performance(w, t + 1.5) - model.encode_performance(w, t)).abs().max())
    # ALiBi reads only distances between frames; γ(t) adds where in time the window lies
    assert moved > 1e-3, moved


def test_identity_whitening_gives_unit_variance_inside_the_identity_span_only(motion_rig):
    a = OutputSpace(motion_rig, "basis", 100.0).identity_coeffs.numpy().astype(np.float64)  # (K, C)
    w = dense_whitening(*identity_whitening(a))
    # a ~ N(0, I) gives coefficients of covariance AᵀA; whitened: the projector onto span(A)
    cov = w.T @ (a.T @ a) @ w
    _, s, vt = np.linalg.svd(a, full_matrices=False)
    np.testing.assert_allclose(cov, vt.T @ vt, atol=1e-8)
    np.testing.assert_allclose(np.linalg.eigvalsh(cov)[-len(a):], 1.0, atol=1e-8)
    # outside the span: scaled like the largest identity mode, never amplified
    outside = np.random.default_rng(0).standard_normal(a.shape[1])
    outside -= vt.T @ (vt @ outside)
    np.testing.assert_allclose(outside @ w, outside / s[0], atol=1e-10)


def test_identity_whitening_reaches_the_encoder_of_both_kinds(motion_rig, tiny_config):
    dirs, gain, floor = identity_whitening(OutputSpace(motion_rig, "basis", 100.0).identity_coeffs.numpy())
    x = torch.from_numpy(np.random.default_rng(0).standard_normal((3, dirs.shape[0])).astype(np.float32))
    for kind in ("styled", "simple"):
        model = build_model(tiny_config.model_copy(update={"kind": kind, "identity_whiten": True}), motion_rig)
        enc = model.identity_encoder
        np.testing.assert_allclose(enc.whiten_dirs.numpy(), dirs, atol=1e-6)
        np.testing.assert_allclose(enc.whiten_gain.numpy(), gain, rtol=1e-6)
        # the factored map applied in the encoder equals the dense matrix
        with torch.no_grad():
            want = enc.mlp(torch.from_numpy((x.double().numpy() @ dense_whitening(dirs, gain, floor)).astype(np.float32)))
            np.testing.assert_allclose(enc(x).numpy(), want.numpy(), rtol=1e-4, atol=1e-5)
        plain = build_model(tiny_config.model_copy(update={"kind": kind, "identity_whiten": False}), motion_rig)
        assert plain.identity_encoder.whiten_dirs is None  # and nothing in the weights of checkpoints without it
        assert not [k for k in plain.state_dict() if "whiten" in k]


def test_identity_whitening_with_direct_output_stays_small(motion_rig, tiny_config):
    """Direct output has C = 3V coefficients (80,157 on ICT): a dense (C, C) map would be 25 GB."""
    model = build_model(tiny_config.model_copy(update={"output": "direct", "identity_whiten": True}), motion_rig)
    sizes = {k: v.numel() for k, v in model.state_dict().items() if "whiten" in k}
    assert sizes == {"identity_encoder.whiten_dirs": 3 * motion_rig.n_vertices * motion_rig.n_identity,
                     "identity_encoder.whiten_gain": motion_rig.n_identity, "identity_encoder.whiten_floor": 1}



def test_weight_tables_follow_the_basis_when_one_rig_serves_two_checkpoints(motion_rig):
    """Two checkpoints of one rig may hold different bases (signs, order of repeated modes); the cached
    mode coefficients must be those of each one's own basis, whichever was loaded first."""
    first = OutputSpace(motion_rig, "basis", 100.0)
    mix = first.mix.numpy().copy()
    mix[[0, 1]] = mix[[1, 0]]  # another valid orthonormal basis of the same span
    mix[2] *= -1
    second = OutputSpace(motion_rig, "basis", 100.0, mix)
    for space in (second, first, OutputSpace(motion_rig, "basis", 100.0, first.mix.numpy())):
        basis = space.basis.double().numpy()
        want = motion_rig.identity_basis.reshape(motion_rig.n_identity, -1).astype(np.float64) @ basis.T
        np.testing.assert_allclose(space.identity_coeffs.double().numpy(), want * space.coeff_gain, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(second.identity_coeffs[:, 0].numpy(), first.identity_coeffs[:, 1].numpy(), rtol=1e-6)
