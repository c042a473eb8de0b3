"""Face-priority auto-exposure (``Scene.metering: face``): the meter's arithmetic on made-up arrays, then
real renders of the built-in head that are under- and over-exposed by a fixed exposure and land on the
metered key, held for the sequence."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.errors import InputError
from augment.run.scene_build import scene_renderer
from augment.render.exposure import FACE_KEY, METER_LIMIT_EV, METER_STEP_EV, MIN_SKIN_PIXELS, SKIN_CLASS, face_meter_ev
from augment.render.materials import LUMA
from augment.scene.templates import load_scene


def _face(light: float, tone, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """A 20 x 20 'render' of skin of albedo ``tone`` under ``light``, beside a bright background."""
    rgb = np.full((20, 40, 3), 5.0, np.float32)
    rgb[:, :20] = np.asarray(tone, np.float32) * light
    seg = np.zeros((20, 40), np.uint8)
    seg[:, :20] = SKIN_CLASS
    return rgb, seg


def test_meter_reads_the_light_not_the_skin():
    """Light and dark skin under the same light get the same correction, which puts the light at the key."""
    for tone in ((0.6, 0.45, 0.38), (0.12, 0.07, 0.05)):
        rgb, seg = _face(0.1, tone)
        assert face_meter_ev(rgb, seg, tone) == pytest.approx(np.log2(FACE_KEY / 0.1), abs=METER_STEP_EV / 2)
        assert face_meter_ev(rgb, seg, tone) / METER_STEP_EV == pytest.approx(round(np.log2(FACE_KEY / 0.1) / METER_STEP_EV))


def test_meter_clips_and_gives_up_without_a_face():
    tone = (0.5, 0.4, 0.3)
    assert face_meter_ev(*_face(1e-6, tone), tone) == METER_LIMIT_EV
    assert face_meter_ev(*_face(1e3, tone), tone) == -METER_LIMIT_EV
    rgb, seg = _face(0.1, tone)
    seg[:] = 0
    seg[0, :MIN_SKIN_PIXELS - 1] = SKIN_CLASS
    assert face_meter_ev(rgb, seg, tone) is None


def test_bad_metering_is_refused():
    with pytest.raises(InputError, match="metering"):
        dataclasses.replace(load_scene("studio"), metering="spot")


def _light_on_skin(view: dict, tone) -> float:
    skin = view["seg"] == SKIN_CLASS
    return float(np.median(view["rgb"][skin] @ LUMA)) / float(np.dot(tone, LUMA))


@pytest.mark.parametrize("exposure_ev", [-3.0, 2.0])
def test_face_metering_lands_on_the_key_and_holds(render_builtin, exposure_ev):
    """A studio render 3 EV too dark or 2 EV too bright: metered, the skin's light reads FACE_KEY (within
    5 %, the change of the median between the metered frame's noisy and final pixels); the next frame
    keeps the metered value, so 1 EV more light reads 1 EV brighter."""
    sc = load_scene("studio")
    cam = dataclasses.replace(sc.cameras[0], width=64, height=64)
    sc = dataclasses.replace(sc, cameras=(cam,), spp=16, denoise=False, exposure_ev=exposure_ev)
    fixed = scene_renderer(render_builtin, sc).render_frame(render_builtin.canonical)["cam0"]
    renderer = scene_renderer(render_builtin, dataclasses.replace(sc, metering="face"))
    metered = renderer.render_frame(render_builtin.canonical)["cam0"]
    tone = sc.material.skin_tone
    assert abs(np.log2(_light_on_skin(fixed, tone) / FACE_KEY)) > 1.5  # the fixed exposure is off
    assert _light_on_skin(metered, tone) == pytest.approx(FACE_KEY, rel=0.05)
    assert renderer.metered_ev["cam0"] == pytest.approx(np.log2(FACE_KEY / _light_on_skin(fixed, tone)), abs=0.07)
    brighter = tuple(dataclasses.replace(lt, ev=lt.ev + 1.0) for lt in sc.lights)
    held = renderer.render_frame(render_builtin.canonical, lights=brighter)["cam0"]
    assert _light_on_skin(held, tone) / _light_on_skin(metered, tone) == pytest.approx(2.0, rel=0.1)
