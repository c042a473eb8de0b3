"""The project's OIDN denoiser: same result as pyoidn's own call, on the thread count it is given."""

from __future__ import annotations

import numpy as np
import pytest

pyoidn = pytest.importorskip("pyoidn")

from augment.io.files import read_linear_rgb  # noqa: E402
from augment.render.denoise import Denoiser  # noqa: E402


@pytest.fixture(scope="module")
def noisy_and_clean(hdri_dir):
    """A real HDR photograph (a 96 x 128 crop) and a copy with Poisson-like noise, as a low-spp render has."""
    clean = read_linear_rgb(hdri_dir / "brown_photostudio_02_1k.hdr", "hdri")[200:296, 300:428]
    rng = np.random.default_rng(0)
    noisy = clean * rng.gamma(4.0, 0.25, clean.shape).astype(np.float32)  # mean 1, 50 % relative noise
    return np.ascontiguousarray(noisy, np.float32), clean


@pytest.mark.parametrize("threads", [1, 2])
def test_matches_pyoidn_and_removes_noise(noisy_and_clean, threads):
    noisy, clean = noisy_and_clean
    out = Denoiser(threads)(noisy)
    reference = pyoidn.denoise(noisy, hdr=True)
    np.testing.assert_allclose(out, reference, atol=1e-6)
    assert out.shape == noisy.shape and out.dtype == np.float32
    before, after = np.abs(noisy - clean).mean(), np.abs(out - clean).mean()
    assert after < 0.5 * before, (before, after)


def test_keeps_one_filter_per_size_and_leaves_its_input_alone(noisy_and_clean):
    noisy, _ = noisy_and_clean
    d = Denoiser(1)
    kept = noisy.copy()
    first = d(noisy)
    small = d(noisy[:48, :64].copy())
    again = d(noisy)
    assert np.array_equal(first, again) and small.shape == (48, 64, 3)
    assert len(d._filters) == 2
    assert np.array_equal(noisy, kept)
