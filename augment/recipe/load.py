"""Strict YAML loading: ``yaml.safe_load`` only, ``--set a.b=c`` overrides, errors that name the field."""

from __future__ import annotations

from typing import Any

import yaml
from pydantic import BaseModel

from ..errors import InputError
from ..io.files import read_yaml  # noqa: F401  (recipes are read with it)
from ..io.strict_yaml import load as load_yaml
from ..io.validation import format_validation_error, validate  # noqa: F401  (part of this module's API)

def set_dotted(tree: dict[str, Any], key: str, value: Any, origin: str = "--set") -> None:
    """``tree[a][b][c] = value`` for ``key = "a.b.c"``, creating sections; ``origin`` names the source in errors."""
    node = tree
    parts = key.strip().split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise InputError(f"{origin} {key!r}: {part!r} is a value, not a section")
        node = child
    node[parts[-1]] = value


def apply_overrides(data: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Return a copy of ``data`` with each ``a.b.c=value`` set; the value is parsed as YAML (``3``, ``[1, 2]``)."""
    import copy

    out = copy.deepcopy(data)
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--set {item!r}: expected KEY=VALUE, e.g. render.spp=16")
        try:
            value = load_yaml(raw, f"--set {item!r}") if raw.strip() else ""
        except yaml.YAMLError:
            value = raw
        set_dotted(out, key, value, f"--set {item!r}:")
    return out


def dump_yaml(model: BaseModel) -> str:
    """The validated config with every default filled in, as YAML that loads back to the same model."""
    return yaml.safe_dump(model.model_dump(mode="json"), sort_keys=False, allow_unicode=True)
