"""Weight averaging of checkpoints fine-tuned from one start (a "model soup", Wortsman et al., ICML
2022): one network that keeps much of each fine-tune's gain where each fine-tune alone trades one
figure for another (on ICT: blinks against the other performer's take, 4× extrapolation against
the errors inside the window; see ``assets/ict_motion/README.md``).

Averaging is only meaningful between networks that share an architecture and a starting point; the
architecture is checked here, the common start is the user's to ensure (``--init`` of the same
checkpoint). The averaged network gets fresh latent Gaussians and one validation figure, on the same
takes and validation set the first checkpoint trained with.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch

from ...errors import InputError
from ...io.paths import atomic_dir
from ...rig.model import FaceRig
from ...rig.torch_rig import RigLayer
from ...io.files import write_json
from .checkpoint import Checkpoint, load_checkpoint, resolve_checkpoint, save_checkpoint
from .latents import fit_latents


def average_states(states: Sequence[dict[str, torch.Tensor]], weights: Sequence[float]) -> dict[str, torch.Tensor]:
    """Σ_i w_i · state_i with ``weights`` normalised to sum 1, accumulated in float64 and cast back;
    tensors that are not floating point (buffers of counts or indices) must be equal in every state."""
    total = float(sum(weights))
    out: dict[str, torch.Tensor] = {}
    for key, first in states[0].items():
        if first.is_floating_point():
            acc = sum((w / total) * s[key].double() for s, w in zip(states, weights))
            out[key] = acc.to(first.dtype)
        else:
            if any(not torch.equal(s[key], first) for s in states[1:]):
                raise InputError(f"checkpoints disagree on the non-float tensor {key!r}; they cannot be averaged")
            out[key] = first.clone()
    return out


def check_sources(sources: Sequence[str | Path], weights: Sequence[float], out: Path) -> None:
    if len(sources) < 2:
        raise InputError(f"checkpoints: averaging needs at least 2, got {len(sources)}")
    if len(weights) != len(sources):
        raise InputError(f"--weights: {len(weights)} given for {len(sources)} checkpoints")
    if any(not math.isfinite(w) or w <= 0 for w in weights):
        raise InputError(f"--weights: each must be a finite number > 0, got {list(weights)}")
    if out.exists() and any(out.iterdir()):
        raise InputError(f"--out {str(out)!r} exists and is not empty; averaging writes a new checkpoint folder")


def load_sources(sources: Sequence[str | Path], rig: FaceRig) -> list[Checkpoint]:
    """Each checkpoint against ``rig`` (another rig's is refused by name); every network must have the
    first one's config."""
    cks = [load_checkpoint(resolve_checkpoint(s), rig) for s in sources]
    for src, ck in zip(sources[1:], cks[1:]):
        if ck.config != cks[0].config:
            first, mine = cks[0].config.model_dump(), ck.config.model_dump()
            diff = sorted(k for k in first if first[k] != mine[k])
            raise InputError(f"checkpoint {str(src)!r}: its network differs from {str(sources[0])!r} in "
                             f"model.{', model.'.join(diff)}; only networks of one architecture can be averaged")
    return cks


def average_checkpoints(sources: Sequence[str | Path], weights: Sequence[float], rig: FaceRig, out: Path | str,
                        performances: Sequence[str] | None = None) -> dict[str, Any]:
    """Write the weighted average of ``sources`` (run folders, 'builtin' or 'ict') to ``out``, with
    latents refitted and its validation error; returns the summary also written as ``average.json``.
    The folder appears whole or not at all (written beside ``out``, then renamed)."""
    from .loop import stored_train_config
    from .train import evaluate_mm, prepare_data

    out = Path(out)
    check_sources(sources, weights, out)
    shares = [w / float(sum(weights)) for w in weights]
    cks = load_sources(sources, rig)
    model = cks[0].model
    model.load_state_dict(average_states([ck.model.state_dict() for ck in cks], shares))
    cfg = stored_train_config(cks[0].folder, cks[0].train_config)
    if performances:
        cfg = cfg.model_copy(update={"performances": list(performances)})
    data = prepare_data(cfg, rig)
    latents = fit_latents(model, data.train, np.random.default_rng([cfg.seed, 2]), cfg.latent_windows,
                          cfg.latent_identities, cfg.min_frames, cfg.max_frames)
    model.eval()
    val = evaluate_mm(model, RigLayer(rig), data.validation, rig.face_region(), torch.device("cpu"))
    summary = {"sources": [{"checkpoint": str(ck.folder), "weight": w, "step": ck.step} for ck, w in zip(cks, shares)],
               "validation": {"face_mm": val["face_mm"], "all_mm": val["all_mm"]}}
    with atomic_dir(out) as tmp:  # out is absent or empty (checked above)
        save_checkpoint(tmp, model, rig, cks[0].step, cks[0].train_config, latents)
        write_json(tmp / "val_curve.json", [{"step": cks[0].step, **summary["validation"]}])
        write_json(tmp / "average.json", summary)
    return {"out": str(out), **summary}

