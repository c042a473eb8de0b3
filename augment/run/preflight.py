"""Pre-flight: every input a recipe names is found and intact, checked before anything is written.

``augment validate`` and ``augment run`` (before its first write and before any worker starts) call
``preflight``. It loads no torch, no motion model and no renderer: the rig (a named one, or a native
file, loaded and checked against its fingerprint), the checkpoint's files against their sha256 and
its rig signature, the takes (globs that match files of a known kind), every scene template the
recipe can draw and every environment map those templates or ``scene.hdri`` name. Each failure is
an ``InputError`` naming the recipe field and its value.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import Any, Iterator

from ..errors import AugmentError, InputError, quoted, quoted_path
from ..recipe.schema import Recipe
from ..rig.model import FaceRig
from .plan import take_paths
from .scene_build import resolve_hdris


def preflight(recipe: Recipe, base: Path) -> None:
    """InputError for the first input of ``recipe`` (relative paths under ``base``) that is missing,
    unknown or corrupt."""
    from ..render.backgrounds import resolve_image
    from ..scene.templates import load_scene

    with _field(f"rig {quoted(recipe.rig)}"):
        rig = _check_rig(recipe.rig, base)
    if recipe.decoder == "model":
        _check_checkpoint(recipe, base, rig)
    with _field("performance.takes"):
        take_paths(recipe.performance.takes, base)
    for name in _values(recipe.scene.template):
        with _field("scene.template"):
            scene = load_scene(str(name))
            if not recipe.scene.hdri:  # else scene.hdri replaces the template's envmaps
                for light in scene.lights:
                    if light.kind == "envmap":
                        resolve_image(light.filename, f"scene.template {quoted_path(name)}: envmap")
    with _field("scene.hdri"):
        for hdri in resolve_hdris(recipe.scene.hdri, base):
            resolve_image(hdri, "scene.hdri")


def _values(dist: Any) -> list[Any]:
    """Every value a ``choice`` or constant distribution can draw."""
    return dist.outcomes() or []


@contextlib.contextmanager
def _field(field: str) -> Iterator[None]:
    """An error inside (which names the value or file) becomes an InputError prefixed with the recipe
    field it came from; an OSError too (a name too long for the file system, a folder not readable)."""
    try:
        yield
    except AugmentError as exc:
        text = str(exc)
        raise InputError(text if text.startswith(field) else f"{field}: {text}") from None
    except OSError as exc:
        raise InputError(f"{field}: cannot read {quoted_path(exc.filename)}: {exc.strerror}") from None


def _check_rig(spec: str, base: Path) -> FaceRig | None:
    """The recipe's rig when it can be loaded here without a download (``ict`` is found at run time), else None."""
    from ..rig.io import load_rig
    from ..rig.resolve import NAMED, is_named, resolve_rig

    if is_named(spec):
        return resolve_rig(spec) if spec == "builtin" else None
    path = Path(spec) if Path(spec).is_absolute() else base / spec
    if not path.is_file():
        raise InputError(f"neither a named rig ({', '.join(sorted(NAMED))}) nor a rig file "
                         f"(no file {quoted_path(path)})")
    return load_rig(path)


def _check_checkpoint(recipe: Recipe, base: Path, rig: FaceRig | None) -> None:
    """The checkpoint is found, its files match their sha256, it fits the rig and has the latents
    the recipe samples from."""
    from ..motion.training.checkpoint_files import read_config, resolve_checkpoint, verify_files
    from ..rig.compat import check_compatible

    spec = recipe.checkpoint or (rig.name if rig is not None else recipe.rig)
    field = "checkpoint" if recipe.checkpoint else f"checkpoint (the one shipped for rig {quoted(spec)})"
    with _field(field):
        folder = resolve_checkpoint(spec, base)
        meta = read_config(folder)
        verify_files(folder, meta)
        if rig is not None:
            check_compatible(json.loads((folder / "rig.json").read_text()), rig, f"motion checkpoint {quoted_path(folder)}")
    need = {"z_perf": "sample" in _values(recipe.performance.source), "z_id": recipe.identity.source == "gaussian"}
    for name, needed in need.items():
        if needed and name not in (meta.get("latents") or []):
            raise InputError(f"{field}: {quoted(spec)} has no fitted {name} Gaussian, which "
                             f"{'performance.source sample' if name == 'z_perf' else 'identity.source gaussian'} "
                             "draws from; use a checkpoint trained with latents")
