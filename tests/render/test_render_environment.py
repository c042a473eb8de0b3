"""A user's Mitsuba XML scene as the environment: its geometry shows in RGB, hides landmarks, is
background in the labels."""

from __future__ import annotations

import numpy as np
import pytest

from augment.errors import InputError
from augment.run.scene_build import scene_renderer
from augment.scene.model import Camera, Light, Scene

XML = """<scene version="3.0.0">
  <shape type="rectangle" id="card">
    <transform name="to_world"><scale value="0.02"/><translate x="0" y="-0.02" z="0.3"/></transform>
    <bsdf type="diffuse"/>
  </shape>
  <shape type="rectangle" id="wall">
    <transform name="to_world"><scale value="2"/><translate x="0" y="0" z="-0.4"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.4, 0.3"/></bsdf>
  </shape>
  <emitter type="point"><point name="position" x="0.3" y="0.5" z="1"/><rgb name="intensity" value="2"/></emitter>
</scene>
"""


def test_environment_xml_geometry_is_rendered_and_occludes(tmp_path, render_ict):
    path = tmp_path / "room.xml"
    path.write_text(XML)
    cam = Camera(position=(0.0, 0.0, 0.5), width=64, height=64, fov_deg=30.0)
    base = Scene(cameras=(cam,), lights=(Light(kind="constant", ev=-1.0),), spp=4)
    plain = scene_renderer(render_ict, base).render_frame(render_ict.canonical)["cam0"]
    import dataclasses

    room = scene_renderer(render_ict, dataclasses.replace(base, environment_xml=str(path)))
    view = room.render_frame(render_ict.canonical)["cam0"]
    assert view["alpha"][plain["seg"] == 0].min() > 0.99  # the wall fills the background of the RGB image
    assert (plain["alpha"] < 0.01).mean() > 0.2
    covered = (plain["seg"] > 0) & (view["seg"] == 0)
    assert 300 < covered.sum() < 700             # the 4 cm card 0.2 m from the camera: ~24 x 24 px
    assert ((view["seg"] > 0) <= (plain["seg"] > 0)).all()
    hidden = plain["landmarks_visible"] & ~view["landmarks_visible"]
    assert hidden.sum() >= 3                      # landmarks behind the card are no longer visible
    assert (view["landmarks_occluded_by"][hidden] == 5).all()  # ... and say so: occluder (scene geometry)
    uv = view["landmarks_2d"][hidden]
    assert (np.abs(uv - [32, 36]) < 14).all()    # ... and they are the ones behind the card


def test_missing_environment_xml_is_an_input_error(render_ict, tmp_path):
    with pytest.raises(InputError, match="environment_xml"):
        scene_renderer(render_ict, Scene(cameras=(Camera(width=16, height=16),), environment_xml=str(tmp_path / "x.xml")))
