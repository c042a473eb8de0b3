"""Sample scene variations from a template with an explicit ``numpy.random.Generator``.

Same template + same generator state → the same Scene. Nothing here touches global random state.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StrictBool, model_validator

from .. import portable
from ..errors import InputError
from .assets.accessories import AccessoryRanges
from .assets.garments import BodyRanges
from .assets.eyes import sample_iris
from .assets.hair_style import HairRanges, sample_hair_style
from .assets.panoramas import sample_photo_background
from .model import Background, Camera, Light, Material, Real, Scene

# Linear albedos of skin from light to dark (roughly Fitzpatrick I–VI; melanin lowers red least).
SKIN_TONES = np.array([[0.64, 0.45, 0.37], [0.58, 0.38, 0.29], [0.50, 0.31, 0.22], [0.38, 0.22, 0.14],
                       [0.24, 0.13, 0.08], [0.13, 0.07, 0.045]])

HAIR_COLORS = np.array([[0.02, 0.015, 0.012], [0.06, 0.035, 0.02], [0.15, 0.09, 0.04], [0.30, 0.22, 0.12],
                        [0.20, 0.07, 0.03], [0.35, 0.33, 0.30]])


Pair = tuple[Real, Real]


class SceneRanges(BaseModel):
    """How far sampled scenes may stray from the template (the recipe's ``scene.ranges``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    yaw_deg: Pair = (-35.0, 35.0)
    """Camera yaw added to the template's, uniform."""
    pitch_deg: Pair = (-12.0, 15.0)
    """Camera pitch added to the template's, uniform."""
    distance_scale: Pair = (0.85, 1.25)
    """Factor on the camera distance to its target, log-uniform."""
    fov_scale: Pair = (0.85, 1.2)
    """Factor on the field of view, uniform."""
    principal_jitter_px: Real = 2.0
    """Standard deviation of the principal point offset in pixels."""
    target_jitter_m: Real = 0.01
    """Standard deviation of the camera target position (metres, per axis)."""
    ev_jitter: Real = 0.5
    """Standard deviation of every light's EV."""
    kelvin: Pair = (2700.0, 7500.0)
    """Colour temperature range for area/point/spot lights (uniform in mired)."""
    light_orbit_deg: Real = 25.0
    """Area/point/spot lights orbit the head about +y by up to this (uniform)."""
    env_rotation: StrictBool = True
    """Rotate environment maps and the sun uniformly about +y."""
    exposure_jitter: Real = 0.3
    """Standard deviation of the camera exposure EV."""
    metering: Literal["fixed", "face"] = "face"
    """Camera exposure of sampled scenes: face meters the light on the face (``Scene.metering``), as
    cameras that photograph people do; fixed keeps the template's exposure (and the jitter above)."""
    photo_background: Real = 1.0
    """Probability that a template's noise background becomes a crop of a real HDR panorama (0 keeps
    the noise; without panoramas the noise stays)."""
    photo_fov_deg: Pair = (35.0, 80.0)
    """Horizontal field of view of a panorama crop, uniform."""
    photo_level: Pair = (0.03, 0.3)
    """Mean linear luminance of a panorama crop, log-uniform."""
    accessories: AccessoryRanges = Field(default_factory=AccessoryRanges)
    """Glasses, headwear, face masks and props in front of the face: each one's probability and ranges
    (``augment.scene.assets.accessories.AccessoryRanges``, each field documented there)."""
    body: BodyRanges = Field(default_factory=BodyRanges)
    """Neck, shoulders and torso in a garment (``scene.assets.garments.BodyRanges``, each field documented
    there): probability, garments, patterns, colors, color_jitter, shoulder_width, neck_length."""
    hair: HairRanges = Field(default_factory=HairRanges)
    """Hair geometry (scalp, brows, facial hair): probability, style families, lengths, density,
    melanin colours, greying (``scene.assets.hair_style.HairRanges``, each field documented there)."""

    @model_validator(mode="after")
    def _limits(self) -> "SceneRanges":
        for name, (low, high) in RANGE_LIMITS.items():
            value = getattr(self, name)
            pair = value if isinstance(value, tuple) else (value,)
            if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in pair):
                raise ValueError(f"{name}: expected finite numbers, got {list(pair)}")
            if isinstance(value, tuple) and value[0] > value[1]:
                raise ValueError(f"{name}: [low, high] is reversed, got {list(value)} (write [{value[1]:g}, {value[0]:g}])")
            if any(v < low or v > high for v in pair):
                raise ValueError(f"{name}: must lie in [{low:g}, {high:g}], got {list(pair) if len(pair) > 1 else pair[0]}")
        return self


RANGE_LIMITS: dict[str, tuple[float, float]] = {
    "yaw_deg": (-180.0, 180.0), "pitch_deg": (-90.0, 90.0), "distance_scale": (0.1, 10.0), "fov_scale": (0.1, 5.0),
    "principal_jitter_px": (0.0, 100.0), "target_jitter_m": (0.0, 0.5), "ev_jitter": (0.0, 5.0),
    "kelvin": (1000.0, 40000.0), "light_orbit_deg": (0.0, 180.0), "exposure_jitter": (0.0, 5.0),
}
"""Bounds of each ``SceneRanges`` field (both ends of a [low, high] pair): wider than any sensible
scene, narrow enough that a typo (an extra zero, a sign) is an error rather than a dataset of it."""


def _rotate_y(p: tuple[float, float, float], deg: float) -> tuple[float, float, float]:
    a = math.radians(deg)
    c, s = float(portable.cos(a)), float(portable.sin(a))
    return (p[0] * c + p[2] * s, p[1], -p[0] * s + p[2] * c)


def sample_camera(cam: Camera, rng: np.random.Generator, r: SceneRanges) -> Camera:
    """Orbit the template camera about its target by random yaw/pitch/distance, jitter fov and centre."""
    d = np.subtract(cam.position, cam.target)
    dist = float(portable.norm(d))
    yaw0 = math.degrees(float(portable.atan2(d[0], d[2])))
    pitch0 = math.degrees(float(portable.asin(np.clip(d[1] / dist, -1, 1))))
    scale = float(portable.exp(rng.uniform(*portable.log(r.distance_scale))))
    target = tuple(float(x) for x in np.asarray(cam.target) + rng.normal(0, r.target_jitter_m, 3))
    fov = float(np.clip(cam.fov_deg * rng.uniform(*r.fov_scale), 1.0, 150.0))
    placed = Camera.orbit(dist * scale, yaw0 + rng.uniform(*r.yaw_deg),
                          float(np.clip(pitch0 + rng.uniform(*r.pitch_deg), -80, 80)), target)
    offset = tuple(float(x) for x in rng.normal(0, r.principal_jitter_px, 2))
    return dataclasses.replace(cam, position=placed.position, target=target, fov_deg=fov, principal_offset=offset)


def sample_light(light: Light, rng: np.random.Generator, r: SceneRanges) -> Light:
    """Jitter EV; new colour temperature and orbit for local lights; rotation for environments."""
    ev = light.ev + float(rng.normal(0, r.ev_jitter))
    if light.kind in ("area", "point", "spot"):
        mired = rng.uniform(1e6 / r.kelvin[1], 1e6 / r.kelvin[0])
        turn = float(rng.uniform(-r.light_orbit_deg, r.light_orbit_deg))
        return dataclasses.replace(light, ev=ev, kelvin=float(1e6 / mired), position=_rotate_y(light.position, turn))
    if light.kind in ("envmap", "sunsky") and r.env_rotation:
        return dataclasses.replace(light, ev=ev, rotation_deg=float(rng.uniform(0, 360)))
    return dataclasses.replace(light, ev=ev)


def sample_material(mat: Material, rng: np.random.Generator) -> Material:
    """A new skin tone (between palette neighbours), iris colour, roughness and regional tints."""
    t = rng.uniform(0, len(SKIN_TONES) - 1)
    i = int(min(t, len(SKIN_TONES) - 2))
    tone = SKIN_TONES[i] * (1 - (t - i)) + SKIN_TONES[i + 1] * (t - i)
    tone = np.clip(tone * rng.normal(1.0, 0.04, 3), 0.01, 0.95)
    lip = np.clip(tone * np.array([0.75, 0.45, 0.50]) * rng.uniform(0.8, 1.1), 0.01, 0.95)
    cheek = np.clip(tone * np.array([1.08, 0.85, 0.85]), 0.01, 0.95)
    _, iris, collarette = sample_iris(rng)
    brow = np.clip(HAIR_COLORS[rng.integers(len(HAIR_COLORS))] * rng.uniform(0.7, 1.3), 0.0, 1.0)
    return dataclasses.replace(
        mat, skin_tone=tuple(tone), lip_tint=tuple(lip), cheek_tint=tuple(cheek), iris_color=tuple(float(c) for c in iris),
        iris_collarette=tuple(float(c) for c in collarette),
        brow_color=tuple(brow), brow_density=float(rng.uniform(0.5, 0.95)),
        skin_roughness=float(rng.uniform(0.35, 0.6)), skin_specular=float(rng.uniform(0.2, 0.5)),
        cheek_strength=float(rng.uniform(0.05, 0.35)), pupil_fraction=float(rng.uniform(0.3, 0.5)),
        freckles=float(rng.uniform(0, 1) ** 3), moles=float(rng.uniform(0, 4)), oiliness=float(rng.uniform(0.1, 0.8)),
        pore_depth=float(rng.uniform(0.2, 0.7)), sclera_veins=float(rng.uniform(0.0, 0.6)))


def sample_background(bg: Background, rng: np.random.Generator, r: SceneRanges | None = None) -> Background:
    """New colours for colour/gradient/noise backgrounds; a noise background becomes a random crop of
    a real panorama with probability ``r.photo_background`` (``scene.assets.panoramas``)."""
    r = SceneRanges() if r is None else r
    if bg.kind == "noise" and float(rng.uniform()) < r.photo_background:
        photo = sample_photo_background(bg, rng, r.photo_fov_deg, r.photo_level)
        if photo is not None:
            return photo
    if bg.kind not in ("color", "gradient", "noise"):
        return bg
    def colour() -> tuple[float, ...]:  # mostly muted, like real walls and backdrops
        level = float(portable.exp(rng.uniform(*portable.log([0.02, 0.5]))))
        return tuple(float(x) for x in np.clip(level * (1 + 0.3 * rng.normal(size=3)), 0.0, 1.0))

    c1, c2 = colour(), colour()
    return dataclasses.replace(bg, color=c1, color2=c2, noise_scale=float(rng.uniform(3, 12)))


def randomize_scene(template: Scene, rng: np.random.Generator, ranges: SceneRanges | None = None) -> Scene:
    """A Scene sampled around ``template``; the sampler seed is drawn too, so renders differ."""
    if not isinstance(rng, np.random.Generator):
        raise InputError("randomize_scene needs an explicit numpy.random.Generator")
    r = SceneRanges() if ranges is None else ranges
    scene = dataclasses.replace(
        template,
        cameras=tuple(sample_camera(c, rng, r) for c in template.cameras),
        lights=tuple(sample_light(lt, rng, r) for lt in template.lights),
        material=sample_material(template.material, rng),
        background=sample_background(template.background, rng, r),
        exposure_ev=template.exposure_ev + float(rng.normal(0, r.exposure_jitter)), metering=r.metering,
        seed=int(rng.integers(0, 2**31 - 1)))
    if scene.background.kind == "noise":  # a pattern of its own per scene, drawing nothing more from ``rng``
        scene = dataclasses.replace(scene, background=dataclasses.replace(scene.background, noise_seed=scene.seed))
    # hair from its own generator (seeded by the drawn seed): what ``rng`` draws next stays the same
    hair = sample_hair_style(np.random.default_rng([scene.seed, 0x4A12]), r.hair)
    return scene if hair is None else dataclasses.replace(scene, hair=hair)
