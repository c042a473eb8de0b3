"""Compressed ``.npz`` files of plain arrays (never pickle), optionally with a JSON header.

The project's native files (rigs, performances, actor bases, dataset geometry) are all this one
format: arrays by name plus, for typed files, a ``header`` array holding UTF-8 JSON with
``format`` and ``version``. Every write is atomic; every read error names the file.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import InputError
from .paths import atomic_path

_READ_ERRORS = (zipfile.BadZipFile, ValueError, OSError, EOFError)


def write_npz(path: Path | str, **arrays: np.ndarray) -> Path:
    """Compressed NPZ of plain arrays (object arrays refused: they would need pickle), atomically."""
    path = Path(path)
    for k, v in arrays.items():
        if np.asarray(v).dtype == object:
            raise InputError(f"NPZ {str(path)!r}: array {k!r} has dtype object, which would need pickle")
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
    return path


def read_npz(path: Path | str, what: str = "file") -> dict[str, np.ndarray]:
    """Every array of an NPZ; ``what`` names the kind of file in errors (``rig file``)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{what} {str(path)!r} does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except _READ_ERRORS as exc:
        raise InputError(f"{what} {str(path)!r} is not a readable .npz ({exc})") from exc


def write_typed_npz(path: Path | str, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray], what: str
                    ) -> Path:
    """``arrays`` plus ``header`` (JSON; must hold ``format`` and ``version``) to a ``.npz`` path."""
    path = Path(path)
    if path.suffix != ".npz":
        raise InputError(f"{what} {str(path)!r}: expected a .npz path")
    blob = np.frombuffer(json.dumps(dict(header)).encode(), dtype=np.uint8)
    return write_npz(path, **dict(arrays), header=blob)


def read_typed_npz(path: Path | str, fmt: str, version: int, what: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(header, arrays) of a file written by ``write_typed_npz`` with this ``fmt`` and ``version``."""
    data = read_npz(path, what)
    if "header" not in data:
        raise InputError(f"{what} {str(path)!r} has no header; not written by augment")
    try:
        header = json.loads(bytes(data.pop("header")).decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{what} {str(path)!r}: header is not JSON ({exc})") from exc
    if not isinstance(header, dict) or header.get("format") != fmt or header.get("version") != version:
        got = (header.get("format"), header.get("version")) if isinstance(header, dict) else (None, None)
        raise InputError(f"{what} {str(path)!r}: expected {fmt} version {version}, got {got[0]!r} version {got[1]!r}")
    return header, data


def npz_format(path: Path | str) -> str | None:
    """The ``format`` in an NPZ's header, or None (not an NPZ, no header)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if "header" not in z.files:
                return None
            return json.loads(bytes(z["header"]).decode()).get("format")
    except (*_READ_ERRORS, UnicodeDecodeError, json.JSONDecodeError, AttributeError):
        return None
