"""Exact save/load round trip, wrong-rig refusal, latent Gaussians."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch

from augment.errors import InputError, RigMismatchError
from augment.motion.training.checkpoint import load_checkpoint, save_checkpoint
from augment.motion.training.latents import Gaussian, fit_latents
from augment.motion.network.simple import build_model


@pytest.fixture(params=[{}, {"identity_whiten": False, "shape_identity": False}],
                ids=["default", "without_whiten_and_shape_identity"])
def trained_folder(request, tmp_path, motion_rig, motion_takes, tiny_config):
    with torch.random.fork_rng():
        torch.manual_seed(4)
        model = build_model(tiny_config.model_copy(update=request.param), motion_rig)
    takes = [motion_takes["apfel"], motion_takes["S07-001"]]
    latents = fit_latents(model, takes, np.random.default_rng(0), 16, 16, 30, 60)
    save_checkpoint(tmp_path / "ckpt", model, motion_rig, 7, {"note": "test"}, latents)
    return tmp_path / "ckpt", model, latents


def test_save_load_round_trip_is_exact(trained_folder, motion_rig, motion_takes):
    folder, model, latents = trained_folder
    ckpt = load_checkpoint(folder, motion_rig)
    assert ckpt.step == 7 and ckpt.train_config == {"note": "test"} and ckpt.config == model.config
    a, b = model.state_dict(), ckpt.model.state_dict()
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    for name in ("z_perf", "z_id"):
        np.testing.assert_array_equal(ckpt.latents[name].mean, latents[name].mean)
        np.testing.assert_array_equal(ckpt.latents[name].cov, latents[name].cov)
    w = torch.from_numpy(motion_takes["apfel"].window(0, 40).weights)[None]
    t = torch.arange(40, dtype=torch.float32)[None] / 30
    model.eval()
    with torch.no_grad():
        z = torch.zeros(1, model.config.dim)
        assert torch.equal(model.decode(z, model.encode_performance(w, t), t),
                           ckpt.model.decode(z, ckpt.model.encode_performance(w, t), t))


def test_checkpoint_holds_no_rig_geometry(trained_folder, motion_rig):
    from safetensors.torch import load_file

    folder, _, _ = trained_folder
    state = load_file(str(folder / "weights.safetensors"))
    # Only the output space's mix is stored: (R, K+E) combination weights of the rig's own modes.
    assert [k for k in state if k.startswith("space.")] == ["space.mix"]
    assert state["space.mix"].shape[1] == motion_rig.n_identity + motion_rig.n_expressions
    biggest = max(v.numel() for v in state.values())
    assert biggest < motion_rig.n_vertices * 3  # nothing vertex-sized is stored
    meta = json.loads((folder / "config.json").read_text())
    assert meta["rig"]["fingerprint"] == motion_rig.fingerprint()


def test_loading_with_another_rig_is_a_clear_error(trained_folder, motion_rig):
    folder, _, _ = trained_folder
    moved = dataclasses.replace(motion_rig, canonical=motion_rig.canonical + np.float32(0.001))
    with pytest.raises(RigMismatchError, match="made for rig 'ict'"):
        load_checkpoint(folder, moved)


def test_loading_a_non_checkpoint_names_the_folder(tmp_path, motion_rig):
    with pytest.raises(InputError, match="no config.json"):
        load_checkpoint(tmp_path, motion_rig)


def test_gaussian_fit_and_temperature():
    rng = np.random.default_rng(0)
    cov = np.array([[2.0, 0.6], [0.6, 0.5]])
    x = rng.multivariate_normal([1.0, -2.0], cov, size=20000)
    g = Gaussian.fit(x)
    np.testing.assert_allclose(g.mean, [1.0, -2.0], atol=0.05)
    np.testing.assert_allclose(g.cov, cov, atol=0.06)
    s = g.sample(np.random.default_rng(1), 20000, temperature=0.5)
    np.testing.assert_allclose(np.cov(s, rowvar=False), 0.25 * cov, atol=0.03)
    np.testing.assert_array_equal(s, g.sample(np.random.default_rng(1), 20000, temperature=0.5))




def test_gaussian_factor_is_computed_once_and_samples_are_unchanged(monkeypatch):
    """Planning draws codes per sequence: the covariance's Cholesky factor is computed once per
    Gaussian, and the codes are those of a factor computed afresh."""
    from augment import portable
    from augment.motion.training.latents import Gaussian

    rng = np.random.default_rng(0)
    a = rng.standard_normal((200, 16))
    g = Gaussian.fit(a @ rng.standard_normal((16, 16)))
    fresh = Gaussian(g.mean, g.cov)
    calls = []
    real = portable.cholesky_psd
    monkeypatch.setattr(portable, "cholesky_psd", lambda cov: calls.append(1) or real(cov))
    draws = [g.sample(np.random.default_rng(i), 2, 0.7) for i in range(50)]
    assert len(calls) == 1
    expect = fresh.mean + 0.7 * portable.matmul(np.random.default_rng(49).standard_normal((2, 16)), real(fresh.cov).T)
    assert np.array_equal(draws[49], expect.astype(np.float32))
