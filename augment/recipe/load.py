"""Strict YAML loading: ``yaml.safe_load`` only, ``--set a.b=c`` overrides, errors that name the field."""

from __future__ import annotations

from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import QUOTE_LIMIT, InputError, quoted
from ..io.files import read_yaml  # noqa: F401  (recipes are read with it)
from ..io.strict_yaml import load as load_yaml

M = TypeVar("M", bound=BaseModel)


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


def validate(model: type[M], data: dict[str, Any], source: str) -> M:
    """Validate ``data`` as ``model``; a ``ValidationError`` becomes one ``InputError`` listing every field."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise InputError(format_validation_error(exc, source)) from None


def format_validation_error(exc: ValidationError, source: str) -> str:
    lines = [f"{source}: {exc.error_count()} invalid field(s)"]
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"] if not (isinstance(p, str) and p in _UNION_TAGS)) or "(top level)"
        loc = loc if len(loc) <= QUOTE_LIMIT else f"{loc[:QUOTE_LIMIT - 3]}... ({len(loc):,} characters)"
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key (not part of the schema)"
        got = err.get("input")
        shown = "" if err["type"] in ("extra_forbidden", "missing") else f" (got {quoted(got)})"
        lines.append(f"  {loc}: {msg}{shown}")
    return "\n".join(lines)


# Tag names pydantic inserts into error locations of discriminated unions; hidden from users.
_UNION_TAGS = {"uniform", "normal", "truncnormal", "loguniform", "choice", "constant"}


def dump_yaml(model: BaseModel) -> str:
    """The validated config with every default filled in, as YAML that loads back to the same model."""
    return yaml.safe_dump(model.model_dump(mode="json"), sort_keys=False, allow_unicode=True)
