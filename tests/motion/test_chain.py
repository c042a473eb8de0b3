"""Sequences past the training window decoded as cross-faded segments (real takes, a tiny checkpoint)."""

from __future__ import annotations

import numpy as np
import pytest

from augment.motion.apps.chain import decode_segments, segment_codes
from augment.motion.training.checkpoint import load_checkpoint
from augment.motion.apps.edit import decode, encode_identities, encode_performance, frame_times
from augment.perf.livelink import import_take
from augment.sampling.segments import blend_weights, segment_frames, segment_starts
from edit_support import HELD_OUT, identity, tiny_checkpoint


@pytest.fixture(scope="module")
def tiny(perf_dir):
    folder, rig = tiny_checkpoint(perf_dir)
    return load_checkpoint(folder, rig), rig


def test_window_is_the_longest_training_window(tiny):
    ckpt, _ = tiny
    assert ckpt.window_s == pytest.approx(90 / 30)  # max_frames / fps of its training config


def test_segments_decode_at_local_times_and_cross_fade(tiny):
    ckpt, rig = tiny
    model, window, overlap = ckpt.model, ckpt.window_s, 0.8
    times = frame_times(241, 30.0)  # 8 s, past the 3 s window
    starts = segment_starts(float(times[-1]), window, overlap)
    assert len(starts) == 4
    z_id = encode_identities(model, identity(rig)[None])[0]
    z_perfs = ckpt.latents["z_perf"].sample(np.random.default_rng(0), len(starts))
    out = decode_segments(model, z_id, z_perfs, times, starts, window, overlap)
    assert out.shape == (241, rig.n_vertices, 3) and np.isfinite(out).all()
    w = blend_weights(times, starts, window, overlap)
    own = []  # each segment decoded over its whole window, at times local to it
    for k, frames in enumerate(segment_frames(times, starts, window)):
        own.append(dict(zip(frames, decode(model, z_id, z_perfs[k], (times[frames] - starts[k]).astype(np.float32)))))
        assert min(times[frames] - starts[k]) >= -1e-6 and max(times[frames] - starts[k]) <= window + 1e-6
        alone = frames[w[k, frames] == 1.0]
        assert alone.size > 0
        np.testing.assert_allclose(out[alone], np.stack([own[k][f] for f in alone]), atol=2e-6)
    # in a cross-fade the blend is the weighted sum of the two segments' own decodes
    mid = int(np.flatnonzero((w[0] > 0.3) & (w[1] > 0.3))[0])
    np.testing.assert_allclose(out[mid], w[0, mid] * own[0][mid] + w[1, mid] * own[1][mid], atol=2e-6)


def test_one_segment_is_the_plain_decode(tiny):
    ckpt, rig = tiny
    times = frame_times(61, 30.0)
    z_id = encode_identities(ckpt.model, identity(rig)[None])[0]
    z_perf = ckpt.latents["z_perf"].mean
    out = decode_segments(ckpt.model, z_id, z_perf[None], times, np.zeros(1), ckpt.window_s, 1.0)
    np.testing.assert_array_equal(out, decode(ckpt.model, z_id, z_perf, times))


def test_take_codes_are_each_segments_own_window(tiny, perf_dir):
    ckpt, rig = tiny
    take = import_take(perf_dir / HELD_OUT, rig, 30.0).window(100, 181)  # 6 s
    times = take.times - take.times[0]
    starts = segment_starts(float(times[-1]), ckpt.window_s, 1.0)
    codes = segment_codes(ckpt.model, take.weights, times, starts, ckpt.window_s)
    assert codes.shape == (len(starts), ckpt.config.dim) and len(starts) == 3
    for k, frames in enumerate(segment_frames(times, starts, ckpt.window_s)):
        np.testing.assert_allclose(codes[k], encode_performance(ckpt.model, take.weights[frames], times[frames]),
                                   atol=1e-6)
