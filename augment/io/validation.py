"""Pydantic validation with this package's error style: one ``InputError`` naming the file and every bad field."""

from __future__ import annotations

from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from ..errors import QUOTE_LIMIT, InputError, quoted

M = TypeVar("M", bound=BaseModel)
MESSAGE_LIMIT = 300
"""Characters of one field's message."""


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
        if len(msg) > MESSAGE_LIMIT:  # a validator that quoted a pasted blob must not make the message
            msg = f"{msg[:MESSAGE_LIMIT - 3]}... ({len(msg):,} characters)"
        if err["type"] in ("extra_forbidden", "unexpected_keyword_argument"):  # models, dataclasses
            msg = "unknown key (not part of the schema)"
        got = err.get("input")
        shown = "" if err["type"] in ("extra_forbidden", "missing") else f" (got {quoted(got)})"
        lines.append(f"  {loc}: {msg}{shown}")
    return "\n".join(lines)


# Tag names pydantic inserts into error locations of discriminated unions; hidden from users.
_UNION_TAGS = {"uniform", "normal", "truncnormal", "loguniform", "choice", "constant"}
