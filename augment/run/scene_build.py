"""Scene build stage: a template plus its per-sequence randomisation → a ``Scene`` and a record of it."""

from __future__ import annotations

import dataclasses
import glob
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, quoted, quoted_path
from ..recipe.schema import RenderSpec, SceneSpec
from ..rig.model import FaceRig
from ..scene.assets.accessories import sample_accessories
from ..scene.assets.appearance import head_appearance
from ..scene.model import Scene, pattern_spp
from ..scene.randomize import randomize_scene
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
            raise InputError(f"scene.hdri: {quoted(pat)} matches no file (looked in {quoted_path(base)})")
        out.extend(found)
    return out


def build_scene(spec: SceneSpec, render: RenderSpec, hdris: list[str], rng: np.random.Generator
                ) -> tuple[Scene, dict[str, Any]]:
    """Draw this sequence's scene from ``rng``: template, randomised values, environment map.

    Returns the Scene and a JSON-ready record of what was drawn (written to meta.json).
    """
    template = str(spec.template.sample(rng))
    scene = load_scene(template)
    if spec.randomize:
        scene = randomize_scene(scene, rng, spec.ranges)
    hdri = hdris[int(rng.integers(len(hdris)))] if hdris else None
    if hdri is not None:
        scene = dataclasses.replace(scene, lights=tuple(
            dataclasses.replace(light, filename=hdri) if light.kind == "envmap" else light for light in scene.lights))
    scene = dataclasses.replace(
        scene, cameras=tuple(dataclasses.replace(c, width=render.width, height=render.height) for c in scene.cameras),
        spp=render.spp, denoise=scene.denoise if render.denoise is None else render.denoise,
        sampler=scene.sampler if render.sampler is None else render.sampler,
        shutter=float(spec.shutter.sample(rng)))
    return scene, scene_record(scene, template)


def wear_accessories(scene: Scene, record: dict[str, Any], spec: SceneSpec, rig: FaceRig, rest: np.ndarray,
                     rng: np.random.Generator) -> tuple[Scene, dict[str, Any]]:
    """``scene`` with this sequence's accessories (``scene.ranges.accessories``; none unless
    ``scene.randomize``) fitted to the rest face ``rest`` (V, 3), and ``record`` with them listed."""
    if not spec.randomize:
        return scene, record
    worn, what = sample_accessories(rig, rest, np.asarray(scene.cameras[0].position), scene.material.skin_tone,
                                    spec.ranges.accessories, rng)
    if not worn:
        return scene, record
    return dataclasses.replace(scene, attachments=worn), {**record, "accessories": what}


def scene_record(scene: Scene, template: str) -> dict[str, Any]:
    """The values that vary between sequences, for the manifest (and coverage histograms)."""
    m = scene.material
    return {
        "template": template, "seed": scene.seed, "exposure_ev": scene.exposure_ev, "metering": scene.metering,
        "shutter": scene.shutter,
        "cameras": [{"name": c.name, "position": list(c.position), "target": list(c.target), "fov_deg": c.fov_deg,
                     "principal_offset": list(c.principal_offset)} for c in scene.cameras],
        "lights": [{"kind": light.kind, "ev": light.ev, "kelvin": light.kelvin, "rotation_deg": light.rotation_deg,
                    "filename": light.filename or None} for light in scene.lights],
        "material": {"skin_tone": list(m.skin_tone), "iris_color": list(m.iris_color),
                     "skin_roughness": m.skin_roughness, "skin_specular": m.skin_specular},
        "background": scene.background.kind,
        **({"background_photo": {"image": scene.background.image, "yaw_deg": scene.background.photo_yaw_deg,
                                 "pitch_deg": scene.background.photo_pitch_deg, "fov_deg": scene.background.photo_fov_deg,
                                 "level": scene.background.photo_level, "blur": scene.background.photo_blur}}
           if scene.background.kind == "photo" else {}),
        "sampler": scene.sampler, "spp_rendered": pattern_spp(scene.sampler, scene.spp),
        "hair": None if scene.hair is None else dataclasses.asdict(scene.hair),
    }


def scene_renderer(rig: FaceRig, scene: Scene, rng: np.random.Generator | None = None, *,
                   rest_vertices: np.ndarray | None = None, skin_texels: int | None = None,
                   dense_landmarks: int = 0):
    """The ``render.mitsuba.FaceRenderer`` of ``scene``, with the head's appearance drawn here, in the
    scene layer: ``head_appearance`` from ``rng`` (default ``numpy.random.default_rng(scene.seed)``)
    on ``rest_vertices`` (V, 3) (default the canonical face), with ``skin_texels`` a UV tile (default
    ``scene.assets.skin.SKIN_TEXELS``). The renderer itself draws nothing."""
    from ..render.mitsuba import build_renderer

    rng = np.random.default_rng(scene.seed) if rng is None else rng
    rest = rig.canonical if rest_vertices is None else np.asarray(rest_vertices, np.float32)
    look = head_appearance(rig, rest, scene.material, rng, skin_texels=skin_texels, hair=scene.hair)
    return build_renderer(rig, scene, look, rest_vertices=rest_vertices, dense_landmarks=dense_landmarks)
