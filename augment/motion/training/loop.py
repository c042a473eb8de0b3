"""The training run: seeded, resumable, progress bar with loss / validation mm / ETA."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from ...errors import InputError
from ...io.paths import atomic_path
from ...rig.torch_rig import RigLayer
from ...io.files import write_json
from ...progress import progress as show_progress
from .checkpoint import load_checkpoint, read_config, resolve_checkpoint, save_checkpoint
from .latents import fit_latents
from ..network.model import MotionBase
from ..network.simple import build_model
from .train import (RunData, TrainConfig, config_to_json, draw_batch, evaluate_mm, lr_factor, pick_device,
                    prepare_data, reconstruction_loss)


def seeded_model(cfg: TrainConfig, data: RunData) -> MotionBase:
    """The initial network, seeded by ``cfg.seed`` without touching torch's global generator."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(cfg.seed)
        return build_model(cfg.model, data.rig)


def initial_model(cfg: TrainConfig, data: RunData) -> tuple[TrainConfig, MotionBase]:
    """(config with the network resolved, initial network): seeded, or ``cfg.init_from``'s weights.
    A fine-tune takes the checkpoint's network config; fields the user set must agree with it."""
    if cfg.init_from is None:
        return cfg, seeded_model(cfg, data)
    ck = load_checkpoint(resolve_checkpoint(cfg.init_from), data.rig)  # refuses another rig by name
    clash = sorted(k for k in cfg.model.model_fields_set if getattr(cfg.model, k) != getattr(ck.config, k))
    if clash:
        raise InputError(f"init_from {cfg.init_from!r}: its network differs in model.{', model.'.join(clash)} "
                         f"({', '.join(f'{k}={getattr(ck.config, k)!r}' for k in clash)}); leave them unset")
    return cfg.model_copy(update={"model": ck.config}), ck.model


def save_train_state(out: Path, model: MotionBase, opt: torch.optim.Optimizer, step: int,
                     rng: np.random.Generator, curve: list[dict[str, float]]) -> None:
    """Adam moments by parameter name (safetensors), step, generator state and curve (JSON); written last."""
    names = {id(p): n for n, p in model.named_parameters()}
    tensors = {}
    for p, st in opt.state.items():
        for key, value in st.items():
            tensors[f"{names[id(p)]}::{key}"] = torch.as_tensor(value).detach().cpu().contiguous()
    with atomic_path(out / "train_state.safetensors") as tmp:
        save_file(tensors, str(tmp))
    write_json(out / "val_curve.json", curve)
    write_json(out / "train_state.json", {"step": step, "rng": rng.bit_generator.state})


def stored_train_config(folder: Path | str, train: dict[str, Any]) -> TrainConfig:
    """A checkpoint's stored training config, validated."""
    try:
        return TrainConfig.model_validate(train)
    except ValueError as exc:
        raise InputError(f"run folder {str(folder)!r}: its training config no longer validates ({exc})") from exc


def load_train_state(out: Path, cfg: TrainConfig, model: MotionBase, opt: torch.optim.Optimizer
                     ) -> tuple[int, np.random.Generator, list[dict[str, float]]]:
    """Resume from ``out`` (weights, optimizer, generator, curve); refuses a run of another config."""
    meta = read_config(out)
    stored = config_to_json(stored_train_config(out, meta.get("train", {})))
    mine = config_to_json(cfg)
    for length in ("steps", "time_budget_min"):  # how long to train may change: a run can be extended
        stored.pop(length, None), mine.pop(length, None)
    if stored != mine:
        diff = sorted(k for k in set(stored) | set(mine) if stored.get(k) != mine.get(k))
        raise InputError(f"run folder {str(out)!r} holds a run with another config (differs in {diff}); "
                         f"use a new --out or the same config")
    state = json.loads((out / "train_state.json").read_text())
    if int(meta["step"]) != int(state["step"]):
        raise InputError(f"run folder {str(out)!r}: weights are from step {meta['step']}, state from {state['step']}")
    model.load_state_dict(load_file(str(out / "weights.safetensors")))
    moments = load_file(str(out / "train_state.safetensors"))
    params = dict(model.named_parameters())
    for key, value in moments.items():
        name, field = key.split("::")
        opt.state[params[name]][field] = value.to(params[name].device) if field != "step" else value
    rng = np.random.default_rng()
    rng.bit_generator.state = state["rng"]
    curve = json.loads((out / "val_curve.json").read_text())
    return int(state["step"]), rng, curve


def train_step(cfg: TrainConfig, data: RunData, model: MotionBase, opt: torch.optim.Optimizer,
               rng: np.random.Generator, device: torch.device, metric: torch.Tensor | None = None) -> float:
    """One optimiser step on a fresh batch (bf16 autocast on CUDA when enabled); returns the loss.
    ``metric``: the loss's vertex weights (``OutputSpace.vertex_metric``)."""
    tensors = draw_batch(cfg, data, rng).to_torch(device)
    gen = torch.Generator(device=device).manual_seed(int(rng.integers(2**62)))
    with torch.autocast(device.type, dtype=torch.bfloat16, enabled=device.type == "cuda" and cfg.bf16):
        loss = reconstruction_loss(model, tensors, gen, metric)
    opt.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
    opt.step()
    return float(loss.detach())


def plot_curves(curves: dict[str, list[dict[str, float]]], path: Path, key: str = "face_mm") -> Path:
    """PNG of validation error (mm) against step, one line per named curve."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    for label, curve in curves.items():
        ax.plot([c["step"] for c in curve], [c[key] for c in curve], marker=".", label=label)
    ax.set_xlabel("step")
    ax.set_ylabel(f"validation {key.replace('_mm', '')} error (mm)")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path


def train_run(cfg: TrainConfig, out: Path | str, progress: bool = True, data: RunData | None = None,
              on_validate: Callable[[dict[str, float]], None] | None = None) -> dict[str, Any]:
    """Train (or resume) into ``out`` up to ``cfg.steps``; fit the latent Gaussians; returns a summary."""
    out = Path(out)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    device = pick_device(cfg.device)
    data = data or prepare_data(cfg)
    cfg, model = initial_model(cfg, data)
    model = model.to(device).train()
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    step, rng, curve = 0, np.random.default_rng([cfg.seed, 0]), []
    if (out / "train_state.json").is_file():
        step, rng, curve = load_train_state(out, cfg, model, opt)
    rig_layer = RigLayer(data.rig).to(device)
    face = data.rig.face_region()
    metric = None if data.vertex_weights is None else model.space.vertex_metric(data.vertex_weights)
    started, first_step, losses = time.perf_counter(), step, []
    seconds_before = curve[-1]["seconds"] if curve else 0.0  # curve times add up over resumed sessions
    with show_progress("train", cfg.steps, step, fields=("loss", "val"), enabled=progress) as bar:
        while step < cfg.steps:
            elapsed = seconds_before + time.perf_counter() - started
            budget_used = elapsed / (60.0 * cfg.time_budget_min) if cfg.time_budget_min else 0.0
            for group in opt.param_groups:
                group["lr"] = cfg.lr * lr_factor(step, cfg, budget_used)
            losses.append(train_step(cfg, data, model, opt, rng, device, metric))
            step += 1
            bar.update(step, loss=f"{np.mean(losses[-20:]):.4f}")
            spent = seconds_before + time.perf_counter() - started  # after the step: stop as soon as it is over
            out_of_time = bool(cfg.time_budget_min) and spent >= 60.0 * cfg.time_budget_min
            if step % cfg.val_every == 0 or step == cfg.steps or out_of_time:
                val = evaluate_mm(model, rig_layer, data.validation, face, device)
                entry = {"step": step, "loss": float(np.mean(losses[-cfg.val_every:])), **val,
                         "seconds": seconds_before + time.perf_counter() - started}
                curve.append(entry)
                bar.update(step, val=f"{val['face_mm']:.3f} mm face / {val['all_mm']:.3f} mm all")
                save_checkpoint(out, model, data.rig, step, config_to_json(cfg))
                save_train_state(out, model, opt, step, rng, curve)
                if on_validate:
                    on_validate(entry)
            if out_of_time:
                break
    train_seconds = time.perf_counter() - started
    latents = fit_latents(model, data.train, np.random.default_rng([cfg.seed, 2]), cfg.latent_windows,
                          cfg.latent_identities, cfg.min_frames, cfg.max_frames, device)
    save_checkpoint(out, model, data.rig, step, config_to_json(cfg), latents)
    save_train_state(out, model, opt, step, rng, curve)
    if curve:
        plot_curves({cfg.model.kind: curve}, out / "val_curve.png")
    summary = {"out": str(out), "step": step, "steps_this_run": step - first_step, "seconds": train_seconds,
               "validation": curve[-1] if curve else None, "parameters": sum(p.numel() for p in model.parameters())}
    write_json(out / "summary.json", summary)
    return summary
