"""Scene templates load strictly; randomization is deterministic for a Generator."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.errors import InputError
from augment.scene.model import Background, Camera, Light, Scene
from augment.scene.randomize import randomize_scene
from augment.scene.templates import load_scene, template_names


def test_all_six_templates_load():
    names = template_names()
    assert {"studio", "office", "outdoor", "overcast", "night", "hdri"} <= set(names)
    kinds = {n: {lt.kind for lt in load_scene(n).lights} for n in names}
    assert "sunsky" in kinds["outdoor"] and "envmap" in kinds["hdri"] and "area" in kinds["studio"]
    assert len([lt for lt in load_scene("studio").lights if lt.kind == "area"]) == 3  # three-point


def test_orbit_camera_places_the_camera_at_the_distance():
    cam = load_scene("office").cameras[0]
    d = np.linalg.norm(np.subtract(cam.position, cam.target))
    assert d == pytest.approx(0.6, abs=1e-9)
    assert cam.position[0] < 0  # yaw -10 degrees: towards the subject's right (-x)


def test_unknown_keys_and_wrong_types_name_the_file_and_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("spp: 8\nlights:\n  - {kind: area, sise: 0.5}\n")
    with pytest.raises(InputError, match=r"bad\.yaml\.lights\[0\].*sise"):
        load_scene(bad)
    bad.write_text("spp: many\n")
    with pytest.raises(InputError, match=r"bad\.yaml\.spp: expected an integer"):
        load_scene(bad)
    bad.write_text("cameras:\n  - {distance: 0.5, position: [0, 0, 1]}\n")
    with pytest.raises(InputError, match="either position or distance"):
        load_scene(bad)
    bad.write_text("lights:\n  - {kind: laser}\n")
    with pytest.raises(InputError, match="light kind 'laser'"):
        load_scene(bad)
    with pytest.raises(InputError, match="not found; available"):
        load_scene("no_such_template")


def test_scene_validation():
    with pytest.raises(InputError, match="at most one of envmap/sunsky/constant"):
        Scene(lights=(Light(kind="constant"), Light(kind="sunsky")))
    with pytest.raises(InputError, match="fov_deg"):
        Camera(fov_deg=0.1)
    with pytest.raises(InputError, match="needs an image"):
        Background(kind="image")
    with pytest.raises(InputError, match="camera names must be unique"):
        Scene(cameras=(Camera(), Camera()))


def test_randomize_is_deterministic_and_varies():
    template = load_scene("studio")
    a = randomize_scene(template, np.random.default_rng(7))
    b = randomize_scene(template, np.random.default_rng(7))
    c = randomize_scene(template, np.random.default_rng(8))
    assert a == b and a != c
    kelvins = [lt.kelvin for lt in a.lights if lt.kind == "area"]
    assert all(2700 <= k <= 7500 for k in kelvins)
    d0 = np.linalg.norm(np.subtract(template.cameras[0].position, template.cameras[0].target))
    d1 = np.linalg.norm(np.subtract(a.cameras[0].position, a.cameras[0].target))
    assert 0.85 * d0 - 1e-9 <= d1 <= 1.25 * d0 + 1e-9
    with pytest.raises(InputError, match="Generator"):
        randomize_scene(template, 7)  # type: ignore[arg-type]


def test_randomized_skin_tones_span_light_to_dark():
    template = load_scene("studio")
    lum = [np.dot(randomize_scene(template, np.random.default_rng(s)).material.skin_tone, [0.2126, 0.7152, 0.0722])
           for s in range(40)]
    assert min(lum) < 0.12 and max(lum) > 0.3
    assert dataclasses.replace(template).material == template.material
