"""Scene build stage: a template plus the recipe's per-sequence randomisation → a ``Scene``."""

from __future__ import annotations

import dataclasses
import glob
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..recipe.schema import IRIS_COLORS, SKIN_TONES, RenderSpec, SceneSpec
from ..scene.model import Camera, Light, Scene
from ..scene.templates import load_scene


def resolve_hdris(patterns: list[str], base: Path) -> list[str]:
    """Expand ``scene.hdri`` globs (relative to ``base``); bare names are kept for the renderer's lookup."""
    out: list[str] = []
    for pat in patterns:
        if "/" not in pat and not any(ch in pat for ch in "*?["):
            out.append(pat)
            continue
        full = pat if Path(pat).is_absolute() else str(base / pat)
        found = sorted(glob.glob(full))
        if not found:
            raise InputError(f"scene.hdri: {pat!r} matches no file (looked in {str(base)!r})")
        out.extend(found)
    return out


def _turn_camera(cam: Camera, yaw_deg: float, pitch_deg: float, distance_scale: float) -> Camera:
    """Rotate the camera about its target (yaw about +y, then pitch) and scale its distance."""
    target = np.asarray(cam.target, float)
    offset = np.asarray(cam.position, float) - target
    radius = float(np.linalg.norm(offset)) * distance_scale
    yaw0 = math.atan2(offset[0], offset[2])
    pitch0 = math.asin(max(-1.0, min(1.0, offset[1] / max(np.linalg.norm(offset), 1e-12))))
    yaw, pitch = yaw0 + math.radians(yaw_deg), max(-1.5, min(1.5, pitch0 + math.radians(pitch_deg)))
    new = target + radius * np.array([math.cos(pitch) * math.sin(yaw), math.sin(pitch), math.cos(pitch) * math.cos(yaw)])
    return dataclasses.replace(cam, position=tuple(float(v) for v in new))


def _light(light: Light, kelvin: float | None, rotation: float | None, hdri: str | None) -> Light:
    changes: dict[str, Any] = {}
    if kelvin is not None and light.kind in ("area", "point", "spot") and light.color is None:
        changes["kelvin"] = kelvin
    if rotation is not None and light.kind == "envmap":
        changes["rotation_deg"] = light.rotation_deg + rotation
    if rotation is not None and light.kind == "sunsky":
        changes["sun_azimuth_deg"] = light.sun_azimuth_deg + rotation
    if hdri is not None and light.kind == "envmap":
        changes["filename"] = hdri
    return dataclasses.replace(light, **changes) if changes else light


def build_scene(spec: SceneSpec, render: RenderSpec, hdris: list[str], rng: np.random.Generator, frame_seed: int
                ) -> tuple[Scene, dict[str, Any]]:
    """Draw this sequence's scene values from ``rng`` and apply them to the chosen template.

    Returns the Scene and a JSON-ready record of every drawn value (written to meta.json).
    """
    def draw(dist: Any) -> Any:
        return None if dist is None else dist.sample(rng)

    template = str(draw(spec.template))
    base = load_scene(template)
    yaw, pitch, dscale = float(draw(spec.camera_yaw_deg)), float(draw(spec.camera_pitch_deg)), float(
        draw(spec.camera_distance_scale))
    fov = draw(spec.fov_deg)
    cams = tuple(dataclasses.replace(_turn_camera(c, yaw, pitch, dscale), width=render.width, height=render.height,
                                     fov_deg=float(fov) if fov is not None else c.fov_deg) for c in base.cameras)
    kelvin, rotation = draw(spec.light_kelvin), draw(spec.env_rotation_deg)
    hdri = hdris[int(rng.integers(len(hdris)))] if hdris else None
    lights = tuple(_light(l, None if kelvin is None else float(kelvin), None if rotation is None else float(rotation),
                          hdri) for l in base.lights)
    tone, iris, rough = draw(spec.skin_tone), draw(spec.iris_color), draw(spec.skin_roughness)
    mat = base.material
    mat = dataclasses.replace(
        mat, skin_tone=SKIN_TONES[tone] if tone != "template" else mat.skin_tone,
        iris_color=IRIS_COLORS[iris] if iris != "template" else mat.iris_color,
        skin_roughness=float(rough) if rough is not None else mat.skin_roughness)
    bg = draw(spec.background)
    background = dataclasses.replace(base.background, kind=str(bg)) if bg is not None else base.background
    exposure, shutter = float(draw(spec.exposure_ev)), float(draw(spec.shutter))
    scene = dataclasses.replace(base, cameras=cams, lights=lights, material=mat, background=background,
                                spp=render.spp, denoise=render.denoise, exposure_ev=base.exposure_ev + exposure,
                                shutter=shutter, seed=frame_seed)
    params = {"template": template, "camera_yaw_deg": yaw, "camera_pitch_deg": pitch,
              "camera_distance_scale": dscale, "fov_deg": [c.fov_deg for c in cams],
              "light_kelvin": kelvin, "env_rotation_deg": rotation, "hdri": hdri, "skin_tone": tone,
              "iris_color": iris, "skin_roughness": mat.skin_roughness, "background": background.kind,
              "exposure_ev": scene.exposure_ev, "shutter": shutter,
              "lights": [{"kind": l.kind, "ev": l.ev, "kelvin": l.kelvin} for l in lights]}
    return scene, params
