"""One resolver from a recipe/CLI value to a rig: a name of a rig this package provides, or a file.

``NAMED`` lists the named rigs: ``builtin`` (the shipped built-in head) and ``ict`` (the ICT Face
Model Light, found by ``rig.ict.resolve_ict_source`` and cached natively). Anything else is a path
to a native rig file (``.npz``), relative to ``base`` when given. Checkpoints shipped for a named rig
are found by ``motion.training.checkpoint.resolve_checkpoint`` under the same name.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from .model import FaceRig


def _builtin() -> FaceRig:
    from .builtin import builtin_rig

    return builtin_rig()


def _ict() -> FaceRig:
    from .ict import ict_rig

    return ict_rig()


NAMED: dict[str, Callable[[], FaceRig]] = {"builtin": _builtin, "ict": _ict}


def is_named(spec: str | Path) -> bool:
    return str(spec) in NAMED


def resolve_rig(spec: str | Path, base: Path | None = None) -> FaceRig:
    """The rig ``spec`` names, or the native rig file at ``spec`` (under ``base`` when relative)."""
    from .io import load_rig

    if is_named(spec):
        return NAMED[str(spec)]()
    path = Path(spec)
    return load_rig(path if base is None or path.is_absolute() else base / path)
