"""Every shipped template renders the built-in head to a plausible image (slow: one build each)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.errors import InputError
from augment.run.scene_build import scene_renderer
from augment.render.backgrounds import resolve_image
from augment.scene.templates import load_scene, template_names


def _skip_without_images(sc) -> None:
    """Templates lit by the shared HDR maps skip, like every other real-data test, when they are absent."""
    names = [light.filename for light in sc.lights if light.filename]
    names += [sc.background.image] if sc.background.image else []
    for name in names:
        try:
            resolve_image(name, "image")
        except InputError as exc:
            pytest.skip(f"real data not found: {exc} (set AUGMENT_HDRI_DIR)")


@pytest.mark.slow
@pytest.mark.parametrize("name", template_names())
def test_template_renders_a_lit_face(name, render_builtin):
    sc = load_scene(name)
    _skip_without_images(sc)
    cams = tuple(dataclasses.replace(c, width=40, height=40) for c in sc.cameras)
    views = scene_renderer(render_builtin, dataclasses.replace(sc, cameras=cams, spp=4)).render_frame(
      render_builtin.canonical)
    assert set(views) == {c.name for c in sc.cameras}
    for view in views.values():
        face = view["seg"] > 0
        assert 0.1 < face.mean() < 0.9
        lum = view["rgb"][face] @ np.array([0.2126, 0.7152, 0.0722])
        assert 0.01 < np.median(lum) < 1.0, np.median(lum)  # neither black nor blown out
        assert np.isfinite(view["rgb"]).all()
