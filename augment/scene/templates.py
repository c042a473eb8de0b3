"""Scene templates: YAML files in ``scenes/`` (or any path) turned into a ``Scene``, strictly.

Unknown keys, wrong types and missing files raise ``InputError`` naming the file and the field.
A camera may be given by ``position``/``target`` or as an orbit: ``distance``, ``yaw_deg``, ``pitch_deg``.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

from ..errors import InputError, quoted
from ..io.files import read_yaml
from .model import Background, Camera, Light, Material, Scene

_ORBIT_KEYS = ("distance", "yaw_deg", "pitch_deg")


def scenes_dir() -> Path:
    """Folder of the shipped templates: ``$AUGMENT_SCENES_DIR`` or ``<repo>/scenes``."""
    env = os.environ.get("AUGMENT_SCENES_DIR")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "scenes"


def template_names() -> list[str]:
    """Names of the shipped templates (file stems)."""
    return sorted(p.stem for p in scenes_dir().glob("*.yaml"))


def _fields(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls)}


def _convert(value: Any, default: Any, where: str) -> Any:
    """Coerce a YAML value to the type of the field default (tuples of floats, floats, ints, str, bool)."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise InputError(f"{where}: expected true/false, got {quoted(value)}")
        return value
    if isinstance(default, int) and not isinstance(default, bool):
        if not isinstance(value, int) or isinstance(value, bool):
            raise InputError(f"{where}: expected an integer, got {quoted(value)}")
        return value
    if isinstance(default, float):
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise InputError(f"{where}: expected a number, got {quoted(value)}")
        return float(value)
    if isinstance(default, tuple) or default is None:
        if value is None:
            return None
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, (int, float)) for v in value):
            raise InputError(f"{where}: expected a list of numbers, got {quoted(value)}")
        if isinstance(default, tuple) and len(value) != len(default):
            raise InputError(f"{where}: expected {len(default)} numbers, got {len(value)}")
        return tuple(float(v) for v in value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise InputError(f"{where}: expected a string, got {quoted(value)}")
        return value
    raise InputError(f"{where}: unsupported value {quoted(value)}")


def build(cls: type, data: Any, where: str, extra: tuple[str, ...] = ()) -> Any:
    """``cls(**data)`` with strict key and type checks; ``extra`` keys are passed through untouched."""
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a mapping, got {type(data).__name__}")
    fields = _fields(cls)
    unknown = [k for k in data if k not in fields and k not in extra]
    if unknown:
        raise InputError(f"{where}: unknown key(s) {quoted(unknown)}; allowed: {sorted(fields) + list(extra)}")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key in extra:
            continue
        f = fields[key]
        default = f.default if f.default is not dataclasses.MISSING else ""
        kwargs[key] = _convert(value, default, f"{where}.{key}")
    return cls(**kwargs)


def camera_from_dict(data: Any, where: str) -> Camera:
    """A Camera from a mapping; orbit keys (distance, yaw_deg, pitch_deg) replace ``position``."""
    if isinstance(data, dict) and any(k in data for k in _ORBIT_KEYS):
        if "position" in data:
            raise InputError(f"{where}: give either position or distance/yaw_deg/pitch_deg, not both")
        orbit = {k: float(_convert(data.get(k, 0.0), 0.0, f"{where}.{k}")) for k in _ORBIT_KEYS}
        if "distance" not in data:
            raise InputError(f"{where}: orbit camera needs distance")
        cam = build(Camera, {k: v for k, v in data.items() if k not in _ORBIT_KEYS}, where)
        placed = Camera.orbit(orbit["distance"], orbit["yaw_deg"], orbit["pitch_deg"], cam.target)
        return dataclasses.replace(cam, position=placed.position)
    return build(Camera, data, where)


def scene_from_dict(data: Any, where: str) -> Scene:
    """A Scene from parsed YAML; ``where`` names the source in error messages."""
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a mapping at the top level")
    allowed = set(_fields(Scene))
    unknown = [k for k in data if k not in allowed]
    if unknown:
        raise InputError(f"{where}: unknown key(s) {quoted(unknown)}; allowed: {sorted(allowed)}")
    kw: dict[str, Any] = {}
    if "cameras" in data:
        if not isinstance(data["cameras"], list):
            raise InputError(f"{where}.cameras: expected a list")
        kw["cameras"] = tuple(camera_from_dict(c, f"{where}.cameras[{i}]") for i, c in enumerate(data["cameras"]))
    if "lights" in data:
        if not isinstance(data["lights"], list):
            raise InputError(f"{where}.lights: expected a list")
        kw["lights"] = tuple(build(Light, d, f"{where}.lights[{i}]") for i, d in enumerate(data["lights"]))
    if "material" in data:
        kw["material"] = build(Material, data["material"], f"{where}.material")
    if "background" in data:
        kw["background"] = build(Background, data["background"], f"{where}.background")
    scalars = {k: v for k, v in data.items() if k not in ("cameras", "lights", "material", "background")}
    base = build(Scene, scalars, where)
    return dataclasses.replace(base, **kw)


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
