"""Real-photo backgrounds: noise templates draw a crop of an HDR panorama per sequence; a real render
shows that crop wherever no geometry is hit."""

from __future__ import annotations

import dataclasses

import numpy as np

from augment.run.scene_build import scene_renderer
from augment.io.files import read_linear_rgb
from augment.render.backgrounds import panorama_crop, resolve_image
from augment.scene.assets.panoramas import panorama_names
from augment.scene.randomize import SceneRanges, randomize_scene
from augment.scene.templates import load_scene


def test_noise_templates_draw_panorama_crops_and_noise_stays_an_option(hdri_dir):
    names = panorama_names()
    drawn = [randomize_scene(load_scene("office"), np.random.default_rng(i)).background for i in range(12)]
    assert all(b.kind == "photo" and b.image in names for b in drawn)
    assert len({b.image for b in drawn}) >= 5 and len({round(b.photo_yaw_deg) for b in drawn}) == 12
    again = randomize_scene(load_scene("office"), np.random.default_rng(3)).background
    assert again == drawn[3]
    kept = randomize_scene(load_scene("outdoor"), np.random.default_rng(0), SceneRanges(photo_background=0.0))
    assert kept.background.kind == "noise"
    studio = randomize_scene(load_scene("studio"), np.random.default_rng(0))
    assert studio.background.kind == "gradient"  # only noise backgrounds change


def test_render_shows_the_panorama_crop_behind_the_head(hdri_dir, render_builtin):
    sc = randomize_scene(load_scene("office"), np.random.default_rng(5))
    sc = dataclasses.replace(sc, cameras=tuple(dataclasses.replace(c, width=48, height=48) for c in sc.cameras),
                             spp=4, denoise=False, exposure_ev=0.0, white_balance=0.0)
    view = scene_renderer(render_builtin, sc).render_frame(render_builtin.canonical)["cam0"]
    bg = view["alpha"] < 1e-6
    assert 0.2 < bg.mean() < 0.9
    pano = read_linear_rgb(resolve_image(sc.background.image, "panorama"), "panorama")
    crop = panorama_crop(pano, sc.background, 48, 48)
    np.testing.assert_allclose(view["rgb"][bg], crop[bg], rtol=1e-5, atol=1e-6)
    lum = crop @ np.array([0.2126, 0.7152, 0.0722])
    assert abs(lum.mean() - sc.background.photo_level) < 1e-4 * sc.background.photo_level
    assert crop.std(axis=(0, 1)).max() > 0.05 * sc.background.photo_level  # a picture, not a flat colour


def test_crop_looks_where_its_yaw_says(hdri_dir):
    pano = np.zeros((64, 128, 3), np.float32)
    pano[:, 96:100] = 1.0  # a bright column a quarter turn from the centre (+x in the panorama)
    from augment.scene.model import Background

    bg = Background(kind="photo", image="x", photo_yaw_deg=90.0, photo_fov_deg=30.0, photo_level=1.0)
    img = panorama_crop(pano, bg, 32, 32)
    cols = img[..., 0].mean(axis=0)
    assert abs(int(np.argmax(cols)) - 15.5) <= 2  # the column is at the image centre
