"""Key-frame projection with a ``simple`` checkpoint, the same bits on every CPU: the portable
gradient of its decoder (``SimpleDecodeGradient``) against torch autograd, ``project_portable``
against the torch projection, and a key-frame dataset across an emulated CPU and thread counts.

The checkpoint is ``test_portability``'s small random ``simple`` model (its read-out randomised, so
decodes are not the canonical face); the emulation is ``test_portability.other_cpu_env``.
"""

from __future__ import annotations

import copy
import os

import numpy as np
import pytest
import yaml

from augment.cli import main
from augment.rig.builtin import builtin_rig
from test_portability import (REPO, _arrays, _recipe, _run_elsewhere, _simple_checkpoint, keyframe_problem, other_cpu_env,
                              pulled_back)


@pytest.fixture(scope="module")
def simple_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("simple") / "ckpt"
    _simple_checkpoint(folder)
    return folder


@pytest.fixture(scope="module")
def simple_checkpoint(simple_folder):
    from augment.motion.training.checkpoint import load_checkpoint

    return load_checkpoint(simple_folder, builtin_rig())


def test_simple_decoder_gradient_matches_torch_autograd(simple_checkpoint):
    """Its forward is ``SimplePortableForward``'s (same bits); the pull-back of a random cotangent onto
    both codes equals torch float64 autograd within 1e-5 of the largest entry (measured 8e-7)."""
    import torch

    from augment.motion.network.portable_simple_backward import SimpleDecodeGradient

    gamma, coeffs, cot, d_id, d_perf, (z_id, z_perf) = pulled_back(SimpleDecodeGradient, simple_checkpoint.inference)
    model = copy.deepcopy(simple_checkpoint.model).double()
    zi, zp = (torch.tensor(z[None], requires_grad=True) for z in (z_id, z_perf))
    h, memory = torch.from_numpy(gamma), torch.stack([zi, zp], dim=1)  # the queries as the portable path makes them
    for layer in model.decoder.layers:
        h = layer(h, memory)
    ref = model.shape_decoder(h)[0]
    np.testing.assert_allclose(coeffs, ref.detach().numpy(), rtol=0, atol=1e-5 * float(np.abs(coeffs).max()))
    (ref * torch.from_numpy(cot)).sum().backward()
    for ours, theirs in ((d_id, zi.grad[0].numpy()), (d_perf, zp.grad[0].numpy())):
        assert float(np.abs(theirs).max()) > 0.1  # both codes really move the decode
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-5 * float(np.abs(theirs).max()))


def test_simple_portable_projection_matches_the_torch_projection(simple_checkpoint):
    """Key-frames of a rig sequence projected both ways: vertices within 1e-3 mm (measured 1.6e-4 mm),
    the loss curve to 1e-6 relative (measured 2e-7), and the loss falls."""
    from augment.motion.apps.edit_project import project
    from augment.motion.apps.project_portable import project_portable

    rig, ck = builtin_rig(), simple_checkpoint
    target, times, kw = keyframe_problem(rig, ck.latents, steps=12)
    ref = project(ck.model, rig, target, times, **kw)
    ours = project_portable(ck.inference, rig, target, times, **kw)
    assert ours.losses[-1] < 0.95 * ours.losses[0]
    np.testing.assert_allclose(ours.losses, ref.losses, rtol=1e-6, atol=0)
    assert 1e3 * float(np.abs(ours.vertices - ref.vertices).max()) < 1e-3  # millimetres
    np.testing.assert_allclose(ours.z_perf, ref.z_perf, rtol=0, atol=1e-4)
    np.testing.assert_allclose(ours.z_id, ref.z_id, rtol=0, atol=1e-4)
    assert abs(ours.observed_rms_mm - ref.observed_rms_mm) < 1e-3


@pytest.mark.slow
def test_simple_keyframe_dataset_does_not_depend_on_threads_or_the_cpu(tmp_path, perf_dir, simple_folder):
    """A ``keyframes`` dataset decoded by a ``simple`` checkpoint: geometry and every label bit for bit
    across 1 and 2 threads and an emulated plainer CPU."""
    recipe = _recipe(tmp_path, perf_dir, "keyframes")
    data = yaml.safe_load(recipe.read_text())
    recipe.write_text(yaml.safe_dump({**data, "checkpoint": str(simple_folder)}))
    assert main(["run", str(recipe), "--out", str(tmp_path / "here"), "--no-progress"]) == 0
    here = _arrays(tmp_path / "here" / "keyframes")
    one_thread = _arrays(_run_elsewhere(recipe, tmp_path / "t1", {**os.environ, "OPENBLAS_NUM_THREADS": "1",
                                                                  "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}, 1))
    other_cpu = _arrays(_run_elsewhere(recipe, tmp_path / "cpu", other_cpu_env(), 2))
    codes = [k for k in here if k.endswith(":z_perf")]
    assert codes and here.keys() == one_thread.keys() == other_cpu.keys()
    for key, value in here.items():
        assert np.array_equal(value, one_thread[key]), f"{key} differs with one thread"
        assert np.array_equal(value, other_cpu[key]), f"{key} differs on another CPU"
