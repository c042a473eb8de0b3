"""The office template's ceiling light is a panel: no hard-edged nose shadow across a cheek."""

from __future__ import annotations

import dataclasses

import numpy as np

from augment.run.scene_build import scene_renderer
from augment.scene.model import Light
from augment.scene.templates import load_scene


def _edge_strength(rig, scene) -> float:
    """95th percentile of the luminance step between neighbouring skin pixels (linear RGB, 2**ev units)."""
    view = scene_renderer(rig, scene).render_frame(rig.canonical)["cam0"]
    lum = view["rgb"].mean(-1)
    skin = view["seg"] == 1
    both = skin[1:, :] & skin[:-1, :]
    step = np.abs(np.diff(lum, axis=0))[both]
    return float(np.percentile(step, 95) / np.median(lum[skin]))


def test_office_ceiling_light_casts_soft_shadows(render_builtin):
    sc = load_scene("office")
    assert all(lt.kind in ("area", "constant") for lt in sc.lights)
    ceiling = sc.lights[1]
    # only the ceiling light, brightened, so its shadow dominates
    panel = dataclasses.replace(ceiling, ev=0.0)
    point = Light(kind="point", position=ceiling.position, kelvin=ceiling.kelvin, ev=0.0)
    small = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=96, height=96),), spp=64,
                                denoise=True, background=dataclasses.replace(sc.background, kind="color"))
    soft = _edge_strength(render_builtin, dataclasses.replace(small, lights=(panel,)))
    hard = _edge_strength(render_builtin, dataclasses.replace(small, lights=(point,)))
    assert soft < 0.8 * hard, (soft, hard)
