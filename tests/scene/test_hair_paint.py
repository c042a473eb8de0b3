"""Hair painted into the skin maps: the scalp under the strands takes the hair colour, stubble is a
stipple in the beard region only, a bald head's maps do not change and painting draws nothing from
the appearance generator."""

from __future__ import annotations

import numpy as np
import pytest

from augment.rig.builtin import builtin_rig
from augment.rig.model import PART_ID
from augment.scene.assets.hair import FACIAL_CLASS, HAIR_CLASS, grow_hair, head_frame, scalp_weight
from augment.scene.assets.hair_paint import hair_albedo, hair_paint, painted_hair_class
from augment.scene.assets.skin import skin_maps
from augment.scene.assets.uvraster import rasterize_uv
from augment.scene.model import HairStyle, Material

MAT = Material(skin_tone=(0.5, 0.33, 0.25), mottling=0.0, freckles=0.0, moles=0.0)


@pytest.fixture(scope="module")
def rig():
    return builtin_rig()


def _texel_points(rig, texels: int = 128) -> tuple[np.ndarray, np.ndarray]:
    tris = np.flatnonzero(np.isin(rig.triangle_parts, [PART_ID["skin"], PART_ID["lips"]]))
    atlas = rasterize_uv(rig.triangle_uvs[tris], texels)
    return atlas.covered, atlas.interpolate(rig.canonical[rig.triangles[tris]].astype(np.float32))


def test_the_scalp_takes_the_hair_colour_and_the_face_keeps_the_skin(rig):
    style = HairStyle(family="medium", length_m=0.1, eumelanin=8.0, seed=2)
    covered, p = _texel_points(rig)
    weight, colour = hair_paint(rig, rig.canonical, p, style)
    scalp = scalp_weight(p.astype(np.float64), head_frame(rig, rig.canonical.astype(np.float64)))
    assert weight[scalp > 0.99].mean() > 0.8  # the scalp is mostly hair-coloured
    assert (weight[scalp == 0] == 0).all()  # below the hairline (the face) nothing is painted
    assert np.allclose(colour[weight > 0].max(axis=0), colour[weight > 0].min(axis=0))  # one colour
    assert colour[weight > 0].max() < 0.01  # eumelanin 8: black hair
    maps = skin_maps(rig, rig.canonical, MAT, np.random.default_rng(0), texels=128, hair=style)
    bald = skin_maps(rig, rig.canonical, MAT, np.random.default_rng(0), texels=128)
    img = maps.albedo[covered]
    assert np.median(img[scalp > 0.99].sum(axis=1)) < 0.2 * np.median(bald.albedo[covered][scalp > 0.99].sum(axis=1))
    assert np.array_equal(img[scalp == 0], bald.albedo[covered][scalp == 0])


def test_painting_draws_nothing_from_the_appearance_generator(rig):
    rngs = [np.random.default_rng(5), np.random.default_rng(5)]
    skin_maps(rig, rig.canonical, MAT, rngs[0], texels=64)
    skin_maps(rig, rig.canonical, MAT, rngs[1], texels=64, hair=HairStyle(family="long", facial="stubble"))
    assert rngs[0].uniform() == rngs[1].uniform()
    a = skin_maps(rig, rig.canonical, MAT, np.random.default_rng(1), texels=64, hair=HairStyle(seed=9))
    b = skin_maps(rig, rig.canonical, MAT, np.random.default_rng(1), texels=64, hair=HairStyle(seed=9))
    assert np.array_equal(a.albedo, b.albedo)


def test_stubble_is_painted_in_the_beard_region_and_grows_no_strands(rig):
    style = HairStyle(family="none", facial="stubble", facial_length_m=0.001, eumelanin=4.0, seed=1)
    assert [g.name for g in grow_hair(rig, rig.canonical, style)] == ["brows"]
    lm = rig.canonical[rig.landmarks]
    _, p = _texel_points(rig)
    weight, _ = hair_paint(rig, rig.canonical, p, style)
    near = lambda i: np.linalg.norm(p - lm[i], axis=1) < 0.006  # noqa: E731
    assert weight[near(8)].mean() > 0.15  # the chin
    assert weight[near(30)].max() == 0 and weight[near(27)].max() == 0  # nose tip, nose bridge


def test_grey_strands_lighten_the_paint_and_bald_heads_get_none(rig):
    dark = hair_albedo(HairStyle(eumelanin=6.0))
    assert (hair_albedo(HairStyle(eumelanin=6.0, grey_fraction=0.8)) > dark + 0.3).all()
    blond = hair_albedo(HairStyle(eumelanin=0.3, pheomelanin=0.2))
    assert blond[0] > blond[1] > blond[2] > 0.1  # warm and light
    _, p = _texel_points(rig, 32)
    assert not hair_paint(rig, rig.canonical, p, None)[0].any()
    assert not painted_hair_class(rig, rig.canonical, None).any()
    assert not painted_hair_class(rig, rig.canonical, HairStyle(family="none")).any()
    assert not painted_hair_class(rig, rig.canonical, HairStyle(family="none", facial="stubble")).any()


def test_painted_scalp_and_beard_triangles_take_the_hair_classes(rig):
    cls = painted_hair_class(rig, rig.canonical, HairStyle(family="short", facial="beard"))
    assert (rig.triangle_parts[cls > 0] == PART_ID["skin"]).all()
    scalp = rig.canonical[rig.triangles[cls == HAIR_CLASS]].mean(axis=1)
    beard = rig.canonical[rig.triangles[cls == FACIAL_CLASS]].mean(axis=1)
    assert len(scalp) > 50 and len(beard) > 20
    brow_y = rig.canonical[rig.landmarks[17:27], 1].mean()
    front = scalp[:, 2] > np.median(rig.canonical[:, 2])
    assert (scalp[front, 1] > brow_y + 0.02).all()  # the forehead below the hairline stays skin
    assert (beard[:, 1] < brow_y - 0.01).all()  # the beard (sideburns included) lies below the brows
    assert np.median(beard[:, 1]) < rig.canonical[rig.landmarks[33], 1]  # mostly below the nose
    assert (np.linalg.norm(beard - rig.canonical[rig.landmarks[30]], axis=1) > 0.008).all()  # not on the nose
