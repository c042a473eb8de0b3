"""Scene templates load strictly; randomization is deterministic for a Generator."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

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


def test_every_template_loads_as_the_hand_written_loader_did():
    """The pydantic-validated loader gives the same Scene, field for field and type for type (the
    reprs were written by the loader it replaced, which coerced each value by hand)."""
    expected = json.loads((Path(__file__).parent / "data" / "templates_before_pydantic.json").read_text())
    assert sorted(expected) == template_names()
    for name, text in expected.items():
        # fields added after those reprs were written, at their defaults in every template
        got = repr(load_scene(name)).replace(", attachments=(), hair=None)", ")").replace(" metering='fixed',", "")
        got = got.replace(" noise_seed=0,", "")
        assert got == text, name


@pytest.mark.parametrize("text, match", [
    ("spp: 8\nlights:\n  - {kind: area, sise: 0.5}\n", r"bad\.yaml: 1 invalid field\(s\)\n  lights\.0\.sise: unknown key"),
    ("spp: many\n", r"bad\.yaml: .*\n  spp: Input should be a valid integer"),
    ("spp: 8.0\n", r"\n  spp: Input should be a valid integer"),
    ("denoise: 1\n", r"\n  denoise: Input should be a valid boolean"),
    ("exposure_ev: true\n", r"\n  exposure_ev: Input should be a valid number"),
    ("exposure_ev: '1.5'\n", r"\n  exposure_ev: Input should be a valid number"),
    ("name: 3\n", r"\n  name: Input should be a valid string"),
    ("material: {skin_tone: [0.5, 0.4]}\n", r"\n  material\.skin_tone\.2: Field required"),
    ("colour: 1\n", r"\n  colour: unknown key"),
    ("cameras:\n  - {distance: near}\n", r"bad\.yaml: cameras\.0: 1 invalid field\(s\)\n  distance: Input should be"),
    ("cameras:\n  - {yaw_deg: 10}\n", r"cameras\.0: .*\n  distance: Field required"),
    ("cameras:\n  - {distance: 0.5, position: [0, 0, 1]}\n", r"bad\.yaml: cameras\.0: give either position or distance"),
    ("lights:\n  - {kind: laser}\n", r"bad\.yaml: light kind 'laser'"),
    ("- spp\n", r"bad\.yaml'?: expected a mapping"),
])
def test_unknown_keys_and_wrong_types_name_the_file_and_field(tmp_path, text, match):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(InputError, match=match):
        load_scene(bad)


def test_missing_template_lists_the_shipped_ones():
    with pytest.raises(InputError, match="not found; available"):
        load_scene("no_such_template")


def test_numbers_are_stored_as_floats_and_orbits_place_the_camera(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("cameras:\n  - {distance: 1, yaw_deg: 90, target: [0, 0, 1]}\nexposure_ev: 1\n")
    scene = load_scene(path)
    cam = scene.cameras[0]
    assert scene.name == "mine" and scene.exposure_ev == 1.0 and isinstance(scene.exposure_ev, float)
    assert cam.target == (0.0, 0.0, 1.0) and all(isinstance(v, float) for v in cam.target)
    np.testing.assert_allclose(cam.position, (1.0, 0.0, 1.0), atol=1e-12)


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
