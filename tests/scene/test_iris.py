"""The iris colour population and the iris texture (pure numpy, both rigs)."""

from __future__ import annotations

import numpy as np
import pytest

from augment.rig.model import PART_ID
from augment.scene.assets.eyes import IRIS_POPULATION, iris_coordinates, iris_frames, iris_map, sample_iris
from augment.scene.model import Material
from augment.scene.randomize import sample_material

SHARE_TOL = 0.015
"""Absolute tolerance on each class's share over 10,000 draws (3.5 binomial sd of the 76 % class)."""


def test_drawn_iris_classes_follow_the_stated_shares():
    rng = np.random.default_rng(0)
    names = [sample_iris(rng)[0] for _ in range(10_000)]
    for name, (share, _, _) in IRIS_POPULATION.items():
        assert abs(names.count(name) / len(names) - share) < SHARE_TOL, (name, names.count(name))
    assert abs(sum(s for s, _, _ in IRIS_POPULATION.values()) - 1.0) < 1e-9


def test_sampled_material_carries_a_drawn_iris_and_is_deterministic():
    a, b = sample_material(Material(), np.random.default_rng(4)), sample_material(Material(), np.random.default_rng(4))
    assert a == b and a.iris_color != Material().iris_color
    c = sample_material(Material(), np.random.default_rng(5))
    assert c.iris_color != a.iris_color


@pytest.fixture(scope="module", params=["builtin", "ict"])
def rig(request):
    if request.param == "builtin":
        from augment.rig.builtin import builtin_rig

        return builtin_rig()
    from augment.rig.ict import ict_rig

    return ict_rig(request.getfixturevalue("ict_dir"))


def test_iris_texture_is_deterministic_textured_and_keeps_the_drawn_colour(rig):
    mat = Material()
    a, b = (iris_map(rig, rig.canonical, mat, np.random.default_rng(1)) for _ in range(2))
    assert np.array_equal(a.albedo, b.albedo)
    c = iris_map(rig, rig.canonical, mat, np.random.default_rng(2))
    assert not np.array_equal(a.albedo, c.albedo)
    # the ring's texels between the pupil and the limbal ring: textured, mean near the drawn colours
    frames = iris_frames(rig.canonical, rig)
    assert len(frames) == 2 and all(0.005 < f[3] < 0.009 for f in frames)
    tris = rig.triangles[rig.triangle_parts == PART_ID["iris"]]
    rel, _ = iris_coordinates(rig.canonical[tris].mean(axis=1).astype(np.float64), frames)
    assert (rel < 1.01).mean() > 0.5  # most iris triangles lie on the ring inside the limbus
    mid = a.albedo.reshape(-1, 3)
    lum = mid @ np.array([0.2126, 0.7152, 0.0722])
    ring = lum[(lum > 0.01)]
    assert ring.std() > 0.15 * ring.mean()
    lo = np.minimum(mat.iris_color, mat.iris_collarette)
    hi = np.maximum(mat.iris_color, mat.iris_collarette)
    assert (np.median(mid[lum > 0.01], axis=0) > 0.5 * lo).all() and (np.median(mid[lum > 0.01], axis=0) < 1.5 * hi).all()
