"""The skin maps reach the render: a checker albedo atlas shows at the UVs the label pass reports."""

from __future__ import annotations

import dataclasses

import numpy as np

from augment.render import mitsuba as R
from augment.scene.assets.appearance import head_appearance
from augment.scene.assets.uvraster import rasterize_uv
from augment.scene.templates import load_scene


def _checker(maps, cells: int = 8) -> np.ndarray:
    h, w = maps.albedo.shape[:2]
    y, x = np.mgrid[0:h, 0:w]
    on = ((y * cells * maps.tiles[1] // h) + (x * cells * maps.tiles[0] // w)) % 2 == 0
    return np.where(on[..., None], 0.8, 0.05).astype(np.float32) * np.ones(3, np.float32)


def _render_checker(rig):
    sc = load_scene("studio")
    sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=96, height=96),), spp=16,
                             denoise=False, lights=(dataclasses.replace(sc.lights[-1], ev=0.0),))  # even sky only
    look = head_appearance(rig, rig.canonical, sc.material, np.random.default_rng(0), skin_texels=256)
    checker = dataclasses.replace(look.skin, albedo=_checker(look.skin), bump_scale=0.0,
                                  roughness=np.ones_like(look.skin.roughness))
    view = R.build_renderer(rig, sc, appearance=dataclasses.replace(look, skin=checker)).render_frame(rig.canonical)
    return view["cam0"], checker


def _agreement(view, maps) -> float:
    skin = view["seg"] == 1
    u, v = view["uv"][skin, 0], view["uv"][skin, 1]
    h, w = maps.albedo.shape[:2]
    col = np.clip(((u - maps.origin[0]) / maps.tiles[0] * w).astype(int), 0, w - 1)
    row = np.clip(((v - maps.origin[1]) / maps.tiles[1] * h).astype(int), 0, h - 1)
    bright = maps.albedo[row, col, 0] > 0.5
    lum = view["rgb"][skin].mean(-1)
    return float(np.mean((lum > np.median(lum)) == bright))


def test_checker_atlas_shows_at_the_reported_uvs_builtin(render_builtin):
    view, maps = _render_checker(render_builtin)
    assert _agreement(view, maps) > 0.85  # measured 0.98; the same atlas flipped in v scores 0.02


def test_checker_atlas_shows_at_the_reported_uvs_ict(render_ict):
    atlas = rasterize_uv(render_ict.triangle_uvs[np.isin(render_ict.triangle_parts, [0, 1])], 128)
    assert atlas.tiles == (2, 1) and atlas.covered.mean() > 0.6  # face and head tiles 1001-1002
    view, maps = _render_checker(render_ict)
    assert _agreement(view, maps) > 0.85
