"""The blink process: rate and shapes of a long seeded draw against the real statistics it was
fitted to, determinism per seed, and eyes that close at every peak."""

from __future__ import annotations

import numpy as np
import pytest

from augment.errors import InputError
from augment.sampling.blinks import MIN_PEAK, blink_events, load_blink_statistics, sample_blinks
from augment.sampling.seeds import sequence_rng

FPS = 30.0


def _eyelid(track, base=0.05):
    return base + track.closure * (track.peak - base)


def test_shipped_statistics_are_the_real_takes():
    stats = load_blink_statistics()
    assert 14.0 < stats.blinks_per_min < 15.2  # issue 25 counted 14.6 per minute in the shared takes
    assert len(stats.sources) == 7 and stats.minutes > 8.5


def test_long_draw_matches_the_real_rate_and_shapes():
    stats = load_blink_statistics()
    times = np.arange(int(60 * 60 * FPS)) / FPS  # one hour
    track = sample_blinks(stats, np.random.default_rng(3), times)
    ev = blink_events(_eyelid(track), FPS)
    rate = len(ev) / 60.0
    # the renewal process keeps the real mean interval (within 10 %); a few blinks closer than the
    # 10-90 % detector separates merge
    assert abs(rate - stats.blinks_per_min) / stats.blinks_per_min < 0.10, (rate, stats.blinks_per_min)
    for col, name in ((0, "closing"), (2, "opening")):
        real = np.median(stats.shapes[:, col])
        drawn = np.median(ev[:, 1 + col])
        assert abs(drawn - real) / real < 0.2, (name, drawn, real)
    assert ev[:, 4].min() >= MIN_PEAK - 1e-6  # every blink closes the eyes
    assert np.isclose(track.closure.max(), 1.0) and track.closure.min() >= 0.0


def test_draws_are_fixed_by_the_seed():
    stats = load_blink_statistics()
    times = np.arange(300) / FPS
    a = sample_blinks(stats, sequence_rng(7, 2, "blinks"), times)
    b = sample_blinks(stats, sequence_rng(7, 2, "blinks"), times)
    c = sample_blinks(stats, sequence_rng(7, 3, "blinks"), times)
    assert np.array_equal(a.closure, b.closure) and np.array_equal(a.onsets_s, b.onsets_s)
    assert not np.array_equal(a.onsets_s, c.onsets_s)
    with pytest.raises(InputError, match="rate_scale"):
        sample_blinks(stats, np.random.default_rng(0), times, rate_scale=0.0)
