"""Scene templates: YAML files in ``scenes/`` (or any path) turned into a ``Scene``, strictly.

The file format is the ``scene.model`` dataclasses, validated by pydantic (their ``__pydantic_config__``
forbids unknown keys; numbers, integers, strings and booleans are strict). Unknown keys, wrong types
and missing files raise ``InputError`` naming the file and the field.
A camera may be given by ``position``/``target`` or as an orbit: ``distance``, ``yaw_deg``, ``pitch_deg``.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, TypeAdapter, ValidationError

from ..errors import InputError, quoted
from ..io.files import read_yaml
from ..io.validation import format_validation_error, validate
from .model import Camera, Real, Scene

_ORBIT_KEYS = ("distance", "yaw_deg", "pitch_deg")


def scenes_dir() -> Path:
    """Folder of the shipped templates: ``$AUGMENT_SCENES_DIR`` or ``<repo>/scenes``."""
    env = os.environ.get("AUGMENT_SCENES_DIR")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "scenes"


def template_names() -> list[str]:
    """Names of the shipped templates (file stems)."""
    return sorted(p.stem for p in scenes_dir().glob("*.yaml"))


class CameraOrbit(BaseModel):
    """A template camera written as an orbit about its ``target`` instead of a ``position``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    distance: Real
    """Metres from the camera to its target."""
    yaw_deg: Real = 0.0
    """Turn about +y in degrees (positive: towards the subject's left, +x)."""
    pitch_deg: Real = 0.0
    """Elevation in degrees (positive: looking down at the face)."""


_SCENE = TypeAdapter(Scene)


def _split_orbits(data: Any, where: str) -> tuple[Any, dict[int, CameraOrbit]]:
    """``data`` with the orbit keys taken out of its cameras, and the validated orbit of each such camera."""
    cameras = data.get("cameras") if isinstance(data, dict) else None
    if not isinstance(cameras, list):
        return data, {}
    orbits: dict[int, CameraOrbit] = {}
    stripped = []
    for i, cam in enumerate(cameras):
        if isinstance(cam, dict) and any(k in cam for k in _ORBIT_KEYS):
            if "position" in cam:
                raise InputError(f"{where}: cameras.{i}: give either position or distance/yaw_deg/pitch_deg, not both")
            orbits[i] = validate(CameraOrbit, {k: cam[k] for k in _ORBIT_KEYS if k in cam}, f"{where}: cameras.{i}")
            cam = {k: v for k, v in cam.items() if k not in _ORBIT_KEYS}
        stripped.append(cam)
    return {**data, "cameras": stripped}, orbits


def scene_from_dict(data: Any, where: str) -> Scene:
    """A Scene from parsed YAML, validated against the ``scene.model`` dataclasses; ``where`` names the
    source in error messages (``where: N invalid field(s)`` then one line per field, as for recipes)."""
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a mapping at the top level")
    data, orbits = _split_orbits(data, where)
    try:
        scene = _SCENE.validate_python(data)
    except ValidationError as exc:
        raise InputError(format_validation_error(exc, where)) from None
    except InputError as exc:  # a dataclass's own range check, which names the field
        raise InputError(f"{where}: {exc}") from None
    if not orbits:
        return scene
    cams = list(scene.cameras)
    for i, o in orbits.items():
        placed = Camera.orbit(o.distance, o.yaw_deg, o.pitch_deg, cams[i].target)
        cams[i] = dataclasses.replace(cams[i], position=placed.position)
    return dataclasses.replace(scene, cameras=tuple(cams))


def load_scene(spec: str | Path) -> Scene:
    """A template by name (``studio``) or path to a YAML file."""
    path = Path(spec)
    if not path.suffix:
        path = scenes_dir() / f"{spec}.yaml"
        if not path.is_file():
            raise InputError(f"scene template {quoted(str(spec))} not found; available: {template_names()}")
    data = read_yaml(path, "scene file")
    scene = scene_from_dict(data, str(path))
    if "name" not in data:
        scene = dataclasses.replace(scene, name=path.stem)
    return scene
