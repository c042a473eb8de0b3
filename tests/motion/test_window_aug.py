"""Training-window augmentation on the real takes: mirroring, playback speed, gain, pose offset, and the config."""

from __future__ import annotations

import numpy as np
import pydantic
import pytest

from augment.errors import InputError
from augment.motion.training.data import sample_batch
from augment.motion.training.train import TrainConfig
from augment.motion.training.window_aug import (WindowAugmentation, augmented_window, mirror_permutation,
                                                pose_offset, window_at_speed)


def test_mirror_pairs_every_left_channel_with_its_right_twin(motion_rig):
    names = motion_rig.expression_names
    perm = mirror_permutation(names)
    assert np.array_equal(perm[perm], np.arange(len(names)))
    pairs = {names[i]: names[j] for i, j in enumerate(perm)}
    assert pairs["eyeBlink_L"] == "eyeBlink_R" and pairs["mouthSmile_R"] == "mouthSmile_L"
    assert pairs["jawLeft"] == "jawRight" and pairs["mouthRight"] == "mouthLeft"
    assert pairs["jawOpen"] == "jawOpen" and pairs["mouthFunnel"] == "mouthFunnel"
    # ICT's 53 channels: 22 left/right pairs (2 of them Left/Right words) and 9 unpaired ones
    assert sum(i != j for i, j in enumerate(perm)) == 44


def test_mirror_refuses_names_that_do_not_pair_one_to_one():
    with pytest.raises(InputError, match="pair up"):
        mirror_permutation(["aLeft_L", "aRight_L", "aLeft_R"])  # two channels claim aLeft_L as their twin
    assert list(mirror_permutation(["a_L", "a_R", "a_Left"])) == [1, 0, 2]
    assert list(mirror_permutation(["x_L", "y"])) == [0, 1]  # a missing twin leaves the channel alone


def test_window_at_speed_reads_the_take_by_linear_interpolation(motion_takes):
    take = motion_takes["apfel"]
    rng = np.random.default_rng(3)
    for speed in (0.8, 1.25, 2.0):
        state = rng.bit_generator.state
        win = window_at_speed(take, rng, 30, 120, speed)
        # redraw the same length and start to know where the window was read
        rng2 = np.random.default_rng()
        rng2.bit_generator.state = state
        length = int(rng2.integers(30, 121))
        start = rng2.uniform(0.0, take.n_frames - 1 - (length - 1) * speed)
        src = start + speed * np.arange(length)
        expected = np.stack([np.interp(src, np.arange(take.n_frames), take.weights[:, c])
                             for c in range(take.weights.shape[1])], 1)
        assert win.n_frames == length and win.fps == take.fps
        np.testing.assert_allclose(win.weights, expected, atol=1e-6)
        np.testing.assert_allclose(win.times, np.arange(length) / take.fps, atol=1e-12)


def test_window_at_speed_caps_the_length_to_fit_the_take(motion_takes):
    short = motion_takes["apfel"].window(0, 50)
    rng = np.random.default_rng(0)
    lengths = {window_at_speed(short, rng, 20, 120, 2.0).n_frames for _ in range(50)}
    assert max(lengths) <= 25 and min(lengths) >= 20  # (25 - 1) * 2 = 48 source frames at most
    with pytest.raises(InputError, match="too few"):
        window_at_speed(short, rng, 30, 120, 2.0)


def test_augmented_window_mirrors_and_gains_within_bounds(motion_takes):
    take = motion_takes["alex_rom_3"]
    mirror = mirror_permutation(take.names)
    always = WindowAugmentation(mirror_prob=1.0)
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    mirrored = augmented_window(take, rng_a, 60, 60, always, mirror)
    plain = augmented_window(take, rng_b, 60, 60, WindowAugmentation(), mirror)
    np.testing.assert_array_equal(mirrored.weights, plain.weights[:, mirror])
    gained = augmented_window(take, np.random.default_rng(1), 60, 120, WindowAugmentation(gain_std=0.5), mirror)
    assert gained.weights.min() >= 0.0 and gained.weights.max() <= 1.0
    assert gained.weights.dtype == np.float32


def test_pose_offset_adds_a_share_of_one_real_frame_to_every_frame(motion_takes):
    takes = [motion_takes["apfel"], motion_takes["alex_rom_3"]]
    aug = WindowAugmentation(pose_offset_max=0.6)
    rng_a, rng_b = np.random.default_rng(11), np.random.default_rng(11)
    offset_win = augmented_window(takes[1], rng_a, 60, 60, aug, pose_takes=takes)
    plain = augmented_window(takes[1], rng_b, 60, 60, WindowAugmentation())
    offset = pose_offset(takes, rng_b, 0.6)  # the draws that follow the window's
    np.testing.assert_allclose(offset_win.weights, np.clip(plain.weights + offset, 0, 1), atol=1e-6)
    assert (offset_win.weights >= plain.weights - 1e-7).all() and offset_win.weights.max() <= 1.0
    # the offset is u × one frame of the takes, u in [0, 0.6]
    frames = np.concatenate([t.weights for t in takes]).astype(np.float64)
    share = frames @ offset / np.maximum((frames * frames).sum(1), 1e-12)
    residual = np.abs(frames * share[:, None] - offset).max(1)
    best = int(np.argmin(residual))
    assert residual[best] < 1e-6 and 0.0 <= share[best] <= 0.6 and np.abs(offset).max() > 0
    shares = [float(np.abs(pose_offset(takes, np.random.default_rng(s), 0.6)).max()) for s in range(200)]
    assert max(shares) <= 0.6 * frames.max() + 1e-6 and np.median(shares) > 0.05
    with pytest.raises(InputError, match="pose_offset_max"):
        augmented_window(takes[0], np.random.default_rng(0), 60, 60, aug)


def test_inactive_augmentation_draws_the_same_batches_as_none(motion_takes):
    takes = [motion_takes["apfel"], motion_takes["alex_rom_3"]]
    a = sample_batch(takes, np.random.default_rng(5), 4, 30, 120, 100)
    b = sample_batch(takes, np.random.default_rng(5), 4, 30, 120, 100, aug=WindowAugmentation())
    np.testing.assert_array_equal(a.weights, b.weights)
    np.testing.assert_array_equal(a.identity, b.identity)
    c = sample_batch(takes, np.random.default_rng(5), 4, 30, 120, 100,
                     aug=WindowAugmentation(0.5, (0.8, 1.25), 0.2))
    assert c.weights.shape[0] == 4 and np.isfinite(c.weights).all()
    assert not (c.weights.shape == a.weights.shape and np.array_equal(c.weights, a.weights))


def test_config_checks_the_speed_range():
    assert TrainConfig().window_augmentation() == WindowAugmentation(0.5, (0.8, 1.25), 0.2)  # the defaults
    assert TrainConfig(speed_range=[0.9, 1.1], mirror_prob=0, gain_std=0).window_augmentation() == \
        WindowAugmentation(0.0, (0.9, 1.1), 0.0)
    for bad in ([1.25, 0.8], [0.0, 1.0], [1.0, float("inf")]):
        with pytest.raises(pydantic.ValidationError, match="speed_range"):
            TrainConfig(speed_range=bad)
    with pytest.raises(pydantic.ValidationError, match="mirror_prob"):
        TrainConfig(mirror_prob=1.5)
    assert TrainConfig(pose_offset_max=0.5).window_augmentation().pose_offset_max == 0.5
    with pytest.raises(pydantic.ValidationError, match="pose_offset_max"):
        TrainConfig(pose_offset_max=-0.1)
