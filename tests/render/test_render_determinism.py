"""Renders are reproducible even when drjit compiles its kernels from scratch (empty kernel cache)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

SCRIPT = """
import sys, numpy as np, dataclasses as dc
from augment.rig.builtin import builtin_rig
from augment.scene.templates import load_scene
from augment.scene.randomize import randomize_scene
from augment.run.scene_build import scene_renderer
rig = builtin_rig()
sc = randomize_scene(load_scene("studio"), np.random.default_rng(1))
sc = dc.replace(sc, spp=4, denoise=False, cameras=(dc.replace(sc.cameras[0], width=40, height=40),))
first = scene_renderer(rig, sc).render_frame(rig.canonical)["cam0"]["rgb"]   # kernels compiled now
second = scene_renderer(rig, sc).render_frame(rig.canonical)["cam0"]["rgb"]  # kernels from the cache
np.save(sys.argv[1], np.stack([first, second]))
"""


@pytest.mark.slow
def test_first_render_after_a_cold_compile_equals_later_renders(tmp_path):
    home = tmp_path / "home"  # drjit keeps its kernel cache under $HOME/.drjit: start empty
    home.mkdir()
    out = tmp_path / "rgb.npy"
    env = {**os.environ, "HOME": str(home)}
    subprocess.run([sys.executable, "-c", SCRIPT, str(out)], env=env, check=True, timeout=300)
    first, second = np.load(out)
    assert np.array_equal(first, second)
    assert first.std() > 0.01


def test_scene_keeps_the_order_of_its_lights_and_parts(render_builtin):
    """The emitter order decides which light a random number picks: if it changed from build to
    build, the same seed would draw another noise pattern. Mitsuba's load-time optimisation did
    reorder shapes (2 orders in 16 builds); the renderer must keep the dict's order every time."""
    import dataclasses as dc

    from augment.run.scene_build import scene_renderer
    from augment.scene.templates import load_scene

    sc = load_scene("studio")
    sc = dc.replace(sc, cameras=(dc.replace(sc.cameras[0], width=16, height=16),))
    expected_lights = [f"light_{i}" for i, light in enumerate(sc.lights) if light.kind == "area"]
    assert len(expected_lights) >= 2
    for _ in range(24):
        r = scene_renderer(render_builtin, sc)
        shapes = [s.id() for s in r.mi_scene.shapes()]
        assert shapes == expected_lights + [m.key for m in r.meshes]
        area = [e.get_shape().id() for e in r.mi_scene.emitters() if e.get_shape() is not None]
        assert area == expected_lights
