"""Motion applications (augment.motion.apps.edit / edit_project) on the built-in head and real held-out windows.

The checkpoint is small and briefly trained (``edit_support.tiny_checkpoint``): these tests check that
each operation does what it says (codes kept or changed, times honoured, masks respected, an exact
solution recovered), not the model's quality, which ``benchmarks/motion/motion_applications.py`` measures.
"""

from __future__ import annotations

import numpy as np
import pytest

from augment.errors import InputError
from augment.motion.apps import edit
from augment.motion.apps.edit_project import (ProjectionConfig, blend_target, gap_mask, keyframe_mask, linear_fill,
                                         project)
from edit_support import held_out_window, identity, tiny_checkpoint


@pytest.fixture(scope="module")
def ckpt(perf_dir):
    from augment.motion.training.checkpoint import load_checkpoint

    folder, rig = tiny_checkpoint(perf_dir)
    return load_checkpoint(folder, rig), rig


@pytest.fixture(scope="module")
def window(ckpt, perf_dir):
    return held_out_window(perf_dir, ckpt[1])


def _mm(a, b):
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1).mean() * 1e3)


def test_retarget_keeps_performance_and_changes_identity(ckpt, window):
    ck, rig = ckpt
    model = ck.model
    ids = np.stack([identity(rig, 1), identity(rig, 2)])
    z_ids = edit.encode_identities(model, ids)
    out = edit.retarget(model, window.weights, window.times, z_ids)  # (2, T, V, 3)
    assert out.shape == (2, window.n_frames, rig.n_vertices, 3)
    z_perf = edit.encode_performance(model, window.weights, window.times)
    for i in range(2):  # the same z_perf decoded on each z_id
        np.testing.assert_allclose(out[i], edit.decode(model, z_ids[i], z_perf, window.times), atol=1e-6)
    rest_gap = _mm(out[0, 0], out[1, 0])
    assert rest_gap > 0.1  # mm: the faces differ (the briefly trained encoder gets part of the 3.6 mm the rig has)
    # the motion (offsets from each sequence's first frame) is nearly the same on both identities
    motion = [o - o[:1] for o in out]
    assert _mm(motion[0], motion[1]) < 0.5 * _mm(motion[0], 0)


def test_retime_twice_the_frames_matches_at_shared_times(ckpt, window):
    ck, rig = ckpt
    z_id = edit.encode_identities(ck.model, identity(rig)[None])[0]
    z_perf = edit.encode_performance(ck.model, window.weights, window.times)
    base = edit.decode(ck.model, z_id, z_perf, window.times)
    playback, source = edit.retime_times(window.duration, 60.0)  # same duration, 2x the frames
    assert len(playback) == 2 * window.n_frames - 1
    dense = edit.decode(ck.model, z_id, z_perf, source)
    err = np.linalg.norm(dense[::2] - base, axis=-1) * 1e3
    assert err.max() < 0.05, err.max()  # mm; the decoder is continuous in time
    assert np.linalg.norm(base - base[:1], axis=-1).max() * 1e3 > 20 * err.max()  # and it does move


def test_retime_speed_and_warp_times():
    playback, source = edit.retime_times(2.0, 30.0, speed=2.0)
    assert len(playback) == 31 and abs(playback[-1] - 1.0) < 1e-6
    np.testing.assert_allclose(source, 2.0 * playback, atol=1e-6)
    _, warped = edit.retime_times(2.0, 30.0, warp=edit.power_warp(2.0))
    assert abs(warped[-1] - 2.0) < 1e-5 and warped[30] == pytest.approx(0.5, abs=1e-5)  # (1/2)² of 2 s
    with pytest.raises(InputError, match="non-decreasing"):
        edit.retime_times(2.0, 30.0, warp=lambda u: 1.0 - u)


def test_extrapolate_four_times_stays_bounded(ckpt, window):
    ck, rig = ckpt
    z_id = edit.encode_identities(ck.model, identity(rig)[None])[0]
    z_perf = edit.encode_performance(ck.model, window.weights, window.times)
    times, verts = edit.extrapolate(ck.model, z_id, z_perf, window.duration, 4.0, 30.0)
    assert len(times) == 4 * (window.n_frames - 1) + 1 and abs(times[-1] - 4 * window.duration) < 1e-4
    assert np.isfinite(verts).all()
    offsets = np.linalg.norm(verts - rig.canonical, axis=-1)
    assert offsets.max() < 0.05  # metres: no blow-up (the largest rig shape moves a few cm)


def test_interpolate_ends_are_the_two_takes(ckpt, window, perf_dir):
    ck, rig = ckpt
    other = held_out_window(perf_dir, rig, 900, 45)  # a different length
    z_id = edit.encode_identities(ck.model, identity(rig)[None])[0]
    times = edit.frame_times(50, 30.0)
    out = edit.interpolate(ck.model, (window.weights, window.times), (other.weights, other.times), [0, 0.5, 1],
                           times, z_id)
    za = edit.encode_performance(ck.model, window.weights, window.times)
    zb = edit.encode_performance(ck.model, other.weights, other.times)
    np.testing.assert_allclose(out[0], edit.decode(ck.model, z_id, za, times), atol=1e-6)
    np.testing.assert_allclose(out[2], edit.decode(ck.model, z_id, zb, times), atol=1e-6)
    np.testing.assert_allclose(edit.interpolate_codes(za, zb, [0.5])[0], 0.5 * (za + zb), atol=1e-6)


def test_sampling_is_seeded_and_temperature_scales_spread(ckpt):
    ck, rig = ckpt
    a = edit.sample_performance_codes(ck.latents, np.random.default_rng(3), 4)
    b = edit.sample_performance_codes(ck.latents, np.random.default_rng(3), 4)
    np.testing.assert_array_equal(a, b)
    zero = edit.sample_performance_codes(ck.latents, np.random.default_rng(4), 3, temperature=0.0)
    np.testing.assert_allclose(zero, np.repeat(ck.latents["z_perf"].mean[None], 3, 0), atol=1e-5)
    z_id, ident = edit.sample_identity_codes(ck.model, np.random.default_rng(5), 2, "prior")
    assert ident.shape == (2, rig.n_identity)
    np.testing.assert_allclose(z_id, edit.encode_identities(ck.model, ident), atol=1e-6)
    z_g, none = edit.sample_identity_codes(ck.model, np.random.default_rng(5), 2, "gaussian", latents=ck.latents)
    assert none is None and z_g.shape == z_id.shape
    with pytest.raises(InputError, match="latents"):
        edit.sample_performance_codes(None, np.random.default_rng(0), 1)


def test_projection_recovers_a_model_decoded_sequence(ckpt, window, perf_dir):
    ck, rig = ckpt
    model = ck.model
    z_id = edit.encode_identities(model, identity(rig)[None])[0]
    other = held_out_window(perf_dir, rig, 900, window.n_frames)
    z_true = edit.encode_performance(model, other.weights, other.times)
    target = edit.decode(model, z_id, z_true, window.times)  # an exact solution exists
    mask = keyframe_mask(window.n_frames, 10)
    start = (z_id, ck.latents["z_perf"].mean.astype(np.float32))  # start away from it
    before = edit.decode(model, z_id, start[1], window.times)
    res = project(model, rig, target, window.times, frame_mask=mask, init=start,
                  config=ProjectionConfig(steps=60, prior_weight=0.0, optimise_identity=False))
    err_before, err_after = _mm(before[~mask], target[~mask]), _mm(res.vertices[~mask], target[~mask])
    assert err_after < 0.02 and err_after < 0.5 * err_before, (err_before, err_after)  # mm
    assert res.losses[-1] <= res.losses[0] and res.observed_rms_mm < 0.03


def test_projection_ignores_masked_entries(ckpt, window):
    ck, rig = ckpt
    truth = rig.evaluate(identity(rig), window.weights)
    frames = gap_mask(window.n_frames, 20, 20)
    verts = np.ones(rig.n_vertices, bool)
    verts[rig.part_vertices("lips")] = False
    cfg = ProjectionConfig(steps=5)
    a = truth.copy()
    a[~frames] = np.nan
    a[:, ~verts] = np.nan
    b = truth.copy()
    b[~frames] += 0.01  # anything at unobserved entries
    b[:, ~verts] -= 0.02
    ra = project(ck.model, rig, a, window.times, frames, verts, ck.latents, cfg, identity_weights=identity(rig))
    rb = project(ck.model, rig, b, window.times, frames, verts, ck.latents, cfg, identity_weights=identity(rig))
    np.testing.assert_allclose(ra.vertices, rb.vertices, atol=1e-6)
    assert len(ra.losses) == 6
    with pytest.raises(InputError, match="NaN"):
        project(ck.model, rig, a, window.times, None, verts, ck.latents, cfg)


def test_masks_fill_and_blend_helpers():
    mask = keyframe_mask(21, 10)
    assert np.flatnonzero(mask).tolist() == [0, 10, 20]
    assert gap_mask(10, 3, 4).tolist() == [True] * 3 + [False] * 4 + [True] * 3
    values = np.arange(21, dtype=np.float32)[:, None] ** 2
    filled = linear_fill(values, np.arange(21) / 30.0, mask)
    assert filled[5, 0] == pytest.approx(50.0) and filled[10, 0] == pytest.approx(100.0)
    target, free = blend_target(np.zeros((3, 2, 3)), np.ones((4, 2, 3)), 2)
    assert target.shape == (9, 2, 3) and free.tolist() == [True] * 3 + [False] * 2 + [True] * 4
    assert np.isnan(target[3:5]).all()
    with pytest.raises(InputError):
        gap_mask(10, 8, 5)


def test_projection_fits_a_time_shift(ckpt, window):
    ck, rig = ckpt
    z_id = edit.encode_identities(ck.model, identity(rig)[None])[0]
    z_perf = edit.encode_performance(ck.model, window.weights, window.times)
    target = edit.decode(ck.model, z_id, z_perf, window.times + 0.15)  # the same motion, 0.15 s later
    cfg = ProjectionConfig(steps=60, lr=0.0, prior_weight=0.0, optimise_identity=False, optimise_time_shift=True,
                           time_shift_lr=0.01)
    res = project(ck.model, rig, target, window.times, init=(z_id, z_perf), config=cfg)
    assert abs(res.time_shift_s - 0.15) < 0.01 and res.observed_rms_mm < 0.01
