"""Segment layout of sequences longer than the training window: coverage, overlaps, blend weights."""

from __future__ import annotations

import numpy as np
import pytest

from augment.errors import InputError
from augment.sampling.segments import blend_weights, segment_frames, segment_starts

WINDOW, OVERLAP = 4.0, 1.0


@pytest.mark.parametrize("duration", [0.5, 4.0, 4.01, 5.0, 7.1, 10.0, 31.3, 120.0])
def test_segments_are_full_windows_covering_the_sequence_with_enough_overlap(duration):
    starts = segment_starts(duration, WINDOW, OVERLAP)
    if duration <= WINDOW:
        assert starts.tolist() == [0.0]
        return
    assert starts[0] == 0.0 and starts[-1] + WINDOW == pytest.approx(duration, abs=1e-12)
    gaps = np.diff(starts)
    assert (gaps > 0).all() and (gaps <= WINDOW - OVERLAP + 1e-9).all()
    assert np.allclose(gaps, gaps[0])  # evenly spaced
    # no more segments than needed: one fewer could not keep the overlap
    n = len(starts)
    assert (n - 2) * (WINDOW - OVERLAP) < duration - WINDOW


@pytest.mark.parametrize("fps", [4.0, 24.0, 30.0, 59.94])
@pytest.mark.parametrize("duration", [4.3, 5.0, 7.1, 10.0, 31.3, 120.0])
def test_with_a_frame_rate_every_segment_starts_on_a_frame(duration, fps):
    times = np.arange(int(round(duration * fps)) + 1) / fps
    starts = segment_starts(float(times[-1]), WINDOW, OVERLAP, fps)
    assert len(starts) > 1 and starts[0] == 0.0 and starts[-1] + WINDOW >= times[-1]
    assert set(starts.tolist()) <= set(times.tolist())  # exactly frame times: local time 0 is a frame
    assert (np.diff(starts) > 0).all() and (np.diff(starts) <= WINDOW - OVERLAP + 1e-9).all()
    frames = segment_frames(times, starts, WINDOW)
    w = blend_weights(times, starts, WINDOW, OVERLAP)
    np.testing.assert_allclose(w.sum(0), 1.0, atol=1e-12)
    for k, inside in enumerate(frames):
        assert times[inside[0]] == starts[k]
        assert (w[k, np.setdiff1d(np.arange(len(times)), inside)] == 0).all()


@pytest.mark.parametrize("fps", [None, 30.0])
@pytest.mark.parametrize("duration", [4.01, 5.0, 7.1, 10.0, 31.3])
def test_blend_weights_are_a_smooth_partition_of_unity_inside_each_window(duration, fps):
    rate = fps or 30.0
    times = np.arange(int(round(duration * rate)) + 1) / rate
    times[-1] = min(times[-1], duration)
    starts = segment_starts(float(times[-1]), WINDOW, OVERLAP, fps)
    w = blend_weights(times, starts, WINDOW, OVERLAP)
    assert w.shape == (len(starts), len(times)) and (w >= 0).all()
    np.testing.assert_allclose(w.sum(0), 1.0, atol=1e-12)
    frames = segment_frames(times, starts, WINDOW)
    for k, inside in enumerate(frames):
        outside = np.setdiff1d(np.arange(len(times)), inside)
        assert (w[k, outside] == 0).all()  # only times local to the segment's own window are decoded
    # a smoothstep over the overlap: the steepest change is 1.5 / overlap per second
    assert np.abs(np.diff(w, axis=1)).max() <= 1.5 / (OVERLAP * rate) + 1e-9
    # each segment is alone (weight 1) somewhere
    assert all((row == 1).any() for row in w)


def test_one_segment_has_weight_one_everywhere():
    times = np.linspace(0, 3, 31)
    np.testing.assert_array_equal(blend_weights(times, segment_starts(3.0, WINDOW, OVERLAP), WINDOW, OVERLAP),
                                  np.ones((1, 31)))


@pytest.mark.parametrize("window, overlap", [(4.0, 1.5), (0.0, 0.0), (4.0, -0.1)])
def test_bad_window_or_overlap_is_a_clear_error(window, overlap):
    with pytest.raises(InputError, match="overlap_s <= window_s / 3"):
        segment_starts(10.0, window, overlap)
