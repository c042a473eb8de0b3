"""UV-space skin maps: regions, freckles and moles, pores, determinism, tones over Fitzpatrick I-VI."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.rig.builtin import builtin_rig
from augment.scene.assets.skin import SKIN_TEXELS, TEXELS_PER_PIXEL, fitzpatrick_type, skin_maps, texels_for
from augment.scene.assets.uvraster import rasterize_uv
from augment.scene.model import Material
from augment.scene.randomize import sample_material


@pytest.fixture(scope="module")
def rig():
    return builtin_rig()


def _lookup(maps, rig, vertex: int, img: np.ndarray) -> np.ndarray:
    """The map value at the UV of a vertex's first corner."""
    f, k = np.argwhere(rig.triangles == vertex)[0]
    u, v = rig.triangle_uvs[f, k] - np.asarray(maps.origin)
    h, w = img.shape[:2]
    return img[min(int(v / maps.tiles[1] * h), h - 1), min(int(u / maps.tiles[0] * w), w - 1)]


def test_regions_show_in_the_albedo_map(rig):
    mat = Material(skin_tone=(0.5, 0.33, 0.25), cheek_strength=0.4, mottling=0.0, freckles=0.0, moles=0.0)
    maps = skin_maps(rig, rig.canonical, mat, np.random.default_rng(0), texels=256)
    assert maps.albedo.shape == (256, 256, 3) and maps.roughness.shape == maps.height.shape == (256, 256)
    lm = rig.landmarks
    under_eye = _lookup(maps, rig, lm[41], maps.albedo)
    nose = _lookup(maps, rig, lm[30], maps.albedo)
    forehead = np.median(maps.albedo.reshape(-1, 3), axis=0)
    assert np.allclose(forehead, mat.skin_tone, rtol=0.08)  # the median texel keeps the drawn tone
    assert nose[0] / nose[1] > forehead[0] / forehead[1] * 1.05  # blood: the nose tip is redder
    assert under_eye.mean() < forehead.mean()  # melanin: darker around the eyes
    lip = _lookup(maps, rig, lm[51], maps.albedo)
    assert np.allclose(lip, mat.lip_tint, rtol=0.15)
    brow = _lookup(maps, rig, lm[19], maps.roughness)
    assert brow > 0.7 > mat.skin_roughness  # brows are matte
    assert -1 <= maps.height.min() < -0.3 and maps.height.std() > 0.1  # pores


def test_freckles_moles_and_determinism(rig):
    plain = Material(freckles=0.0, moles=0.0, mottling=0.0)
    spotted = dataclasses.replace(plain, freckles=1.0, moles=8.0)
    a = skin_maps(rig, rig.canonical, plain, np.random.default_rng(1), texels=256)
    b = skin_maps(rig, rig.canonical, spotted, np.random.default_rng(1), texels=256)
    c = skin_maps(rig, rig.canonical, spotted, np.random.default_rng(1), texels=256)
    np.testing.assert_array_equal(b.albedo, c.albedo)
    darker = (b.albedo.mean(-1) < 0.8 * a.albedo.mean(-1)).mean()
    assert 0.001 < darker < 0.1  # spots, not a darker face


def test_builtin_uv_layout_is_usable(rig):
    skin = np.isin(rig.triangle_parts, [0, 1])
    atlas = rasterize_uv(rig.triangle_uvs[skin], 256)
    assert atlas.tiles == (1, 1) and atlas.covered.mean() > 0.9
    again = rasterize_uv(rig.triangle_uvs[skin][::-1], 256)  # overlapping UVs would claim texels twice
    n = int(skin.sum())
    assert ((atlas.triangle != n - 1 - again.triangle) & atlas.covered).mean() < 0.01  # shared edges only


def test_default_recipe_draws_every_fitzpatrick_type():
    rng = np.random.default_rng(0)
    tones = np.array([sample_material(Material(), rng).skin_tone for _ in range(2000)])
    share = np.bincount(fitzpatrick_type(tones), minlength=7)[1:] / len(tones)
    assert share.min() > 0.08, share  # I-VI each drawn (measured 0.11-0.22 at 4000 draws)


def test_lid_margin_is_a_thin_glossy_band(rig):
    from augment.scene.assets.skin import WET_ROUGHNESS

    mat = Material(skin_roughness=0.5, oiliness=0.0)
    maps = skin_maps(rig, rig.canonical, mat, np.random.default_rng(0), texels=1024)
    lm = rig.landmarks
    margin = [_lookup(maps, rig, lm[i], maps.roughness) for i in (37, 38, 40, 43, 44, 46)]
    assert np.max(margin) < WET_ROUGHNESS + 0.1, margin
    cheek = _lookup(maps, rig, lm[2], maps.roughness)
    assert cheek > 0.4  # the band stays on the lid edge
    assert (maps.roughness < WET_ROUGHNESS + 0.05).mean() < 0.01  # thin: under 1 % of the atlas


@pytest.mark.parametrize("side, texels", [(16, 256), (64, 256), (96, 512), (160, 512), (171, 1024), (256, 1024),
                                          (384, 1024), (4096, 1024)])
def test_skin_texels_follow_the_image_size(side, texels):
    assert texels_for(side) == texels
    assert texels >= min(SKIN_TEXELS, TEXELS_PER_PIXEL * side) or texels == SKIN_TEXELS
