import numpy as np
import pytest
from pydantic import ValidationError

from augment.sampling.distributions import as_distribution
from augment.sampling.head_pose import HeadPoseProcess, euler_ypr_to_matrix
from augment.sampling.seeds import sequence_rng


def test_distributions_sample_in_bounds_and_match_moments():
    rng = np.random.default_rng(0)
    u = as_distribution({"dist": "uniform", "low": 2, "high": 4}).sample(rng, 20000)
    assert u.min() >= 2 and u.max() <= 4 and abs(u.mean() - 3) < 0.02
    t = as_distribution({"dist": "truncnormal", "mean": 50, "std": 10, "low": 35, "high": 55}).sample(rng, 20000)
    assert t.min() >= 35 and t.max() <= 55 and 44 < t.mean() < 47
    lu = as_distribution({"dist": "loguniform", "low": 1, "high": 100}).sample(rng, 20000)
    assert abs(np.log10(lu).mean() - 1.0) < 0.02
    n = as_distribution({"dist": "normal", "mean": 1, "std": 0.5}).sample(rng, 20000)
    assert abs(n.std() - 0.5) < 0.01
    c = as_distribution({"dist": "choice", "values": ["a", "b"], "weights": [3, 1]})
    draws = [c.sample(rng) for _ in range(4000)]
    assert abs(draws.count("a") / 4000 - 0.75) < 0.03
    assert as_distribution(7).sample(rng) == 7


@pytest.mark.parametrize("bad", [
    {"dist": "uniform", "low": 3, "high": 1},
    {"dist": "loguniform", "low": 0, "high": 1},
    {"dist": "normal", "mean": 0, "std": -1},
    {"dist": "choice", "values": []},
    {"dist": "choice", "values": [1, 2], "weights": [1]},
    {"dist": "uniform", "low": 0, "high": 1, "extra": 2},
    {"dist": "gamma", "shape": 1},
])
def test_bad_distributions_are_rejected(bad):
    with pytest.raises(ValidationError):
        as_distribution(bad)


def test_sequence_rng_depends_only_on_seed_index_stream():
    a = sequence_rng(5, 3, "scene").random(4)
    assert np.array_equal(a, sequence_rng(5, 3, "scene").random(4))
    assert not np.array_equal(a, sequence_rng(5, 4, "scene").random(4))
    assert not np.array_equal(a, sequence_rng(5, 3, "camera").random(4))
    assert not np.array_equal(a, sequence_rng(6, 3, "scene").random(4))


def test_head_pose_is_smooth_rotation_and_rate_independent():
    proc = HeadPoseProcess(rotation_std_deg=(10, 5, 2), timescale_s=0.5)
    t30 = np.arange(90) / 30.0
    r30, x30 = proc.sample(np.random.default_rng(1), t30)
    r60, _ = proc.sample(np.random.default_rng(1), np.arange(180) / 60.0)
    assert np.allclose(np.einsum("tij,tkj->tik", r30, r30), np.eye(3), atol=1e-12)
    assert np.allclose(r30, r60[::2], atol=1e-12)  # same motion at another frame rate
    step = np.linalg.norm(r30[1:] - r30[:-1], axis=(1, 2))
    assert step.max() < 0.1  # no jumps between frames 1/30 s apart
    assert x30.shape == (90, 3)


def test_euler_matrix_matches_axis_conventions():
    yaw = euler_ypr_to_matrix(np.array([np.pi / 2, 0, 0]))
    assert np.allclose(yaw @ [0, 0, 1], [1, 0, 0], atol=1e-12)  # face (+z) turns towards +x
    pitch = euler_ypr_to_matrix(np.array([0, np.pi / 2, 0]))
    assert np.allclose(pitch @ [0, 0, 1], [0, -1, 0], atol=1e-12)
