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
from ...io.files import write_json
from ...io.paths import atomic_path
from ...rig.compat import check_compatible, rig_signature
from ...rig.model import FaceRig
from .checkpoint_files import (  # noqa: F401  (re-exported: the checkpoint's API in one place)
    ASSETS, FORMAT, FORMAT_VERSION, HASHED, file_hashes, read_config, resolve_checkpoint,
    shipped_checkpoint, verify_files)
from .latents import Gaussian
from ..network.model import MotionBase, MotionConfig, count_parameters
from ..network.simple import build_model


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
        """The model as datasets decode it, the same bits on every machine: ``PortableForward`` for
        the paper's model, ``SimplePortableForward`` for the ``simple`` baseline."""
        from ..network.model import MotionModel
        from ..network.portable_forward import PortableForward
        from ..network.portable_simple import SimplePortableForward

        return PortableForward(self.model) if isinstance(self.model, MotionModel) else SimplePortableForward(self.model)

    @property
    def window_s(self) -> float:
        """Longest training window in seconds (``max_frames / fps`` of the training config; the
        network's fixed time unit ``time_scale_s`` where the config does not say). Decoding past it
        extrapolates; ``motion.chain`` splits longer sequences into windows of this length."""
        t = self.train_config
        if "max_frames" in t and "fps" in t:
            return float(t["max_frames"]) / float(t["fps"])
        return float(self.config.time_scale_s)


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
