"""The files of a motion checkpoint, without torch: locating a checkpoint, its config.json and the
sha256 of every other file. ``checkpoint`` loads the model; this part is all that ``augment
validate`` needs to refuse a missing or corrupt checkpoint before anything heavy is imported."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ...errors import InputError, quoted, quoted_path
from ...io.files import sha256_file
from ...rig.resolve import is_named

FORMAT = "augment-motion"
FORMAT_VERSION = 2
HASHED = ("weights.safetensors", "latents.safetensors", "rig.json")
ASSETS = Path(__file__).resolve().parents[2] / "assets"


def file_hashes(folder: Path) -> dict[str, str]:
    """sha256 of each of the checkpoint's files that exists (``HASHED``)."""
    return {name: sha256_file(folder / name) for name in HASHED if (folder / name).is_file()}


def verify_files(folder: Path, meta: dict[str, Any]) -> None:
    """InputError naming the first file that is missing or whose sha256 is not the recorded one."""
    for name, want in meta["sha256"].items():
        path = folder / name
        if not path.is_file():
            raise InputError(f"motion checkpoint {quoted_path(folder)}: {name} is missing")
        if sha256_file(path) != want:
            raise InputError(f"motion checkpoint {quoted_path(folder)}: {name} does not match its sha256 in config.json "
                             f"(corrupt or edited)")


def read_config(folder: Path | str) -> dict[str, Any]:
    """The checkpoint's config.json, validated for format and version."""
    path = Path(folder) / "config.json"
    if not path.is_file():
        raise InputError(f"motion checkpoint {quoted_path(folder)}: no config.json (not a checkpoint folder)")
    try:
        meta = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"motion checkpoint {quoted_path(path)}: not JSON ({exc})") from exc
    if meta.get("format") != FORMAT or meta.get("version") != FORMAT_VERSION:
        raise InputError(f"motion checkpoint {quoted_path(path)}: expected {FORMAT} version {FORMAT_VERSION}, "
                         f"got {meta.get('format')!r} version {meta.get('version')!r}")
    return meta


def shipped_checkpoint(rig_name: str) -> Path:
    """Folder of the checkpoint shipped in ``augment/assets`` for the named rig ``rig_name``."""
    folder = ASSETS / f"{rig_name}_motion"
    if not (folder / "config.json").is_file():
        available = sorted(p.name.removesuffix("_motion") for p in ASSETS.glob("*_motion") if (p / "config.json").is_file())
        raise InputError(f"no motion checkpoint is shipped for rig {quoted(rig_name)}; shipped for: {available}")
    return folder


def resolve_checkpoint(spec: str | Path, base: Path | None = None) -> Path:
    """A checkpoint folder from a recipe/CLI value: a named rig (``rig.resolve.NAMED``: the checkpoint
    shipped for it) or a run folder written by ``augment train`` (under ``base`` when relative)."""
    if is_named(spec):
        return shipped_checkpoint(str(spec))
    folder = Path(spec) if base is None or Path(spec).is_absolute() else base / spec
    read_config(folder)  # fails with a clear message when it is not a checkpoint
    return folder
