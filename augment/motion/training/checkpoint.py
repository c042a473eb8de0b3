"""Motion checkpoints: the only model I/O. A folder holding

- ``config.json``: format/version, the ``MotionConfig``, the training config, the rig's name and
  fingerprint, the step and parameter count, and the sha256 of every other file;
- ``rig.json``: the training rig's ``rig.compat.rig_signature``;
- ``weights.safetensors``: the trainable state (no rig geometry: the output basis and canonical
  face are recomputed from the rig at load time);
- ``latents.safetensors`` (after training): mean and full covariance of z_perf and z_id.

Loading checks the files against their sha256 (``InputError`` on a mismatch) and the rig against
the signature: another rig, or geometry beyond ``rig.compat.GEOMETRY_TOL_M``, raises
``RigMismatchError`` naming the difference; last-bit differences of another CPU pass. Never pickle.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from pydantic import ValidationError
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from ...errors import InputError, RigMismatchError
from ...io.files import sha256_file, write_json
from ...io.paths import atomic_path
from ...rig.compat import check_compatible, rig_signature
from ...rig.model import FaceRig
from ...rig.resolve import is_named
from .latents import Gaussian
from ..network.model import MotionBase, MotionConfig, count_parameters
from ..network.simple import build_model

FORMAT = "augment-motion"
FORMAT_VERSION = 2
HASHED = ("weights.safetensors", "latents.safetensors", "rig.json")
ASSETS = Path(__file__).resolve().parents[2] / "assets"


@dataclass
class Checkpoint:
    """A loaded checkpoint: the model (eval mode) and what was stored beside it."""

    model: MotionBase
    config: MotionConfig
    train_config: dict[str, Any]
    latents: dict[str, Gaussian] | None
    step: int
    folder: Path

    @functools.cached_property
    def inference(self) -> Any:
        """The model as datasets decode it: ``PortableForward`` (the same bits on every machine) for
        the paper's model, the torch model itself for the ``simple`` baseline."""
        from ..network.model import MotionModel
        from ..network.portable_forward import PortableForward

        return PortableForward(self.model) if isinstance(self.model, MotionModel) else self.model

    @property
    def window_s(self) -> float:
        """Longest training window in seconds (``max_frames / fps`` of the training config; the
        network's fixed time unit ``time_scale_s`` where the config does not say). Decoding past it
        extrapolates; ``motion.chain`` splits longer sequences into windows of this length."""
        t = self.train_config
        if "max_frames" in t and "fps" in t:
            return float(t["max_frames"]) / float(t["fps"])
        return float(self.config.time_scale_s)


def file_hashes(folder: Path) -> dict[str, str]:
    """sha256 of each of the checkpoint's files that exists (``HASHED``)."""
    return {name: sha256_file(folder / name) for name in HASHED if (folder / name).is_file()}


def verify_files(folder: Path, meta: dict[str, Any]) -> None:
    """InputError naming the first file that is missing or whose sha256 is not the recorded one."""
    for name, want in meta["sha256"].items():
        path = folder / name
        if not path.is_file():
            raise InputError(f"motion checkpoint {str(folder)!r}: {name} is missing")
        if sha256_file(path) != want:
            raise InputError(f"motion checkpoint {str(folder)!r}: {name} does not match its sha256 in config.json "
                             f"(corrupt or edited)")


def save_checkpoint(folder: Path | str, model: MotionBase, rig: FaceRig, step: int,
                    train_config: dict[str, Any] | None = None, latents: dict[str, Gaussian] | None = None) -> Path:
    """Write weights, latents (if given) and then config.json, each atomically; returns the folder."""
    folder = Path(folder)
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    with atomic_path(folder / "weights.safetensors") as tmp:
        save_file(state, str(tmp), metadata={"format": FORMAT, "step": str(step), "rig": rig.fingerprint()})
    if latents is not None:
        tensors: dict[str, torch.Tensor] = {}
        for name, g in latents.items():
            tensors.update(g.to_tensors(name))
        with atomic_path(folder / "latents.safetensors") as tmp:
            save_file(tensors, str(tmp), metadata={"format": FORMAT, "step": str(step)})
    write_json(folder / "rig.json", rig_signature(rig))
    write_json(folder / "config.json", {
        "format": FORMAT, "version": FORMAT_VERSION, "step": step,
        "model": model.config.model_dump(mode="json"),
        "train": train_config or {},
        "rig": {"name": rig.name, "fingerprint": rig.fingerprint(), "n_vertices": rig.n_vertices,
                "n_identity": rig.n_identity, "n_expressions": rig.n_expressions},
        "parameters": count_parameters(model),
        "space_check": space_check(model),
        "latents": sorted(latents) if latents is not None else None,
        "sha256": file_hashes(folder),
    })
    return folder


def space_check(model: MotionBase) -> list[float]:
    """A few identity coefficients: a reload must rebuild the same output basis (same rig, same numerics)."""
    return [float(v) for v in model.space.identity_coeffs[:4, :4].flatten().cpu()]


def read_config(folder: Path | str) -> dict[str, Any]:
    """The checkpoint's config.json, validated for format and version."""
    path = Path(folder) / "config.json"
    if not path.is_file():
        raise InputError(f"motion checkpoint {str(folder)!r}: no config.json (not a checkpoint folder)")
    try:
        meta = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"motion checkpoint {str(path)!r}: not JSON ({exc})") from exc
    if meta.get("format") != FORMAT or meta.get("version") != FORMAT_VERSION:
        raise InputError(f"motion checkpoint {str(path)!r}: expected {FORMAT} version {FORMAT_VERSION}, "
                         f"got {meta.get('format')!r} version {meta.get('version')!r}")
    return meta


def load_checkpoint(folder: Path | str, rig: FaceRig, device: torch.device | str = "cpu") -> Checkpoint:
    """Rebuild the model for ``rig`` (which must be the training rig) and load its weights and latents."""
    folder = Path(folder)
    meta = read_config(folder)
    verify_files(folder, meta)
    check_compatible(json.loads((folder / "rig.json").read_text()), rig, f"motion checkpoint {str(folder)!r}")
    try:
        cfg = MotionConfig.model_validate(meta["model"])
    except ValidationError as exc:
        raise InputError(f"motion checkpoint {str(folder / 'config.json')!r}: bad model config: {exc}") from exc
    try:
        state = load_file(str(folder / "weights.safetensors"))
    except (SafetensorError, OSError) as exc:
        raise InputError(f"motion checkpoint {str(folder)!r}: weights.safetensors unreadable ({exc})") from exc
    mix = state.get("space.mix")
    model = build_model(cfg, rig, None if mix is None or mix.numel() == 0 else mix.double().numpy())
    stored, rebuilt = meta.get("space_check", []), space_check(model)
    if len(stored) != len(rebuilt) or any(abs(a - b) > 1e-4 * (1 + abs(a)) for a, b in zip(stored, rebuilt)):
        raise RigMismatchError(f"motion checkpoint {str(folder)!r}: the output space rebuilt from rig {rig.name!r} "
                               f"differs from the one it was trained with ({stored[:3]} vs {rebuilt[:3]})")
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise InputError(f"motion checkpoint {str(folder)!r}: weights do not fit the config "
                         f"(missing {missing[:5]}, unexpected {unexpected[:5]})")
    latents = None
    if meta.get("latents"):
        tensors = load_file(str(folder / "latents.safetensors"))
        latents = {name: Gaussian.from_tensors(tensors, name) for name in meta["latents"]}
    model.to(device).eval()
    return Checkpoint(model, cfg, meta.get("train", {}), latents, int(meta["step"]), folder)


def shipped_checkpoint(rig_name: str) -> Path:
    """Folder of the checkpoint shipped in ``augment/assets`` for the named rig ``rig_name``."""
    folder = ASSETS / f"{rig_name}_motion"
    if not (folder / "config.json").is_file():
        available = sorted(p.name.removesuffix("_motion") for p in ASSETS.glob("*_motion") if (p / "config.json").is_file())
        raise InputError(f"no motion checkpoint is shipped for rig {rig_name!r}; shipped for: {available}")
    return folder


def resolve_checkpoint(spec: str | Path, base: Path | None = None) -> Path:
    """A checkpoint folder from a recipe/CLI value: a named rig (``rig.resolve.NAMED``: the checkpoint
    shipped for it) or a run folder written by ``augment train`` (under ``base`` when relative)."""
    if is_named(spec):
        return shipped_checkpoint(str(spec))
    folder = Path(spec) if base is None or Path(spec).is_absolute() else base / spec
    read_config(folder)  # fails with a clear message when it is not a checkpoint
    return folder
