"""Training of the landmark network: wing loss, AdamW, linear warm-up then cosine decay, seeded,
CPU or CUDA, resumable.

Every step draws its batch and augmentations from ``numpy.random.default_rng([seed, step])`` and
the weights are initialised from a ``torch.Generator`` seeded with ``seed``, so a run resumed from
its checkpoint continues exactly as an uninterrupted one would. The checkpoint is a folder
``OUT/checkpoint/`` of ``weights.safetensors``, ``optimizer.safetensors`` and ``state.json`` (step,
configs, parameter count), each written atomically, state.json last.
"""

from __future__ import annotations

import json
import math
import queue
import threading
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from ..errors import InputError
from ..io.paths import atomic_path
from ..progress import progress
from .augmentations import AugmentConfig, augment
from .data import Samples
from .network import LandmarkNet, NetConfig, count_parameters

FORMAT = "augment-landmarks"


@dataclass(frozen=True)
class TrainConfig:
    """One training run."""

    steps: int = 1500
    """Optimiser steps."""
    batch: int = 32
    """Samples per step."""
    lr: float = 1e-3
    """Peak learning rate (AdamW)."""
    weight_decay: float = 1e-4
    """AdamW weight decay."""
    warmup: int = 50
    """Steps of linear warm-up before the cosine decay."""
    final_lr: float = 0.01
    """Learning rate at the last step, as a fraction of ``lr``."""
    wing_w: float = 10.0
    """Wing loss width (input pixels at 128 px, scaled with the size)."""
    wing_eps: float = 2.0
    """Wing loss curvature (input pixels at 128 px, scaled with the size)."""
    seed: int = 0
    """Seeds the weights, batches and augmentations."""
    checkpoint_every: int = 250
    """Steps between checkpoints (and one at the end)."""


def wing_loss(pred: torch.Tensor, target: torch.Tensor, w: float, eps: float) -> torch.Tensor:
    """Wing loss (Feng et al., CVPR 2018) of (B, 68, 2) pixel coordinates, averaged: logarithmic
    below ``w``, L1 above, continuous at ``w``."""
    x = (pred - target).abs()
    c = w - w * math.log1p(w / eps)
    return torch.where(x < w, w * torch.log1p(x / eps), x - c).mean()


def learning_rate(cfg: TrainConfig, step: int) -> float:
    if step < cfg.warmup:
        return cfg.lr * (step + 1) / cfg.warmup
    t = (step - cfg.warmup) / max(cfg.steps - cfg.warmup, 1)
    return cfg.lr * (cfg.final_lr + (1 - cfg.final_lr) * 0.5 * (1 + math.cos(math.pi * t)))


def init_weights(model: LandmarkNet, seed: int) -> None:
    """He-normal convolutions from a ``torch.Generator`` (no global random state); the head is zero."""
    gen = torch.Generator().manual_seed(seed)
    for m in model.modules():
        if isinstance(m, torch.nn.Conv2d):
            torch.nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu", generator=gen)


def make_batch(samples: Samples, rng: np.random.Generator, aug: AugmentConfig, size: int, batch: int
               ) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, 3, S, S) float32 inputs and (B, 68, 2) float32 targets, augmented."""
    idx = rng.integers(0, len(samples), batch)
    pairs = [augment(samples.images[i], samples.points[i], rng, aug, size) for i in idx]
    x = torch.from_numpy(np.stack([p[0] for p in pairs])).permute(0, 3, 1, 2).contiguous()
    return x, torch.from_numpy(np.stack([p[1] for p in pairs]).astype(np.float32))


def _state(cfg: TrainConfig, net: NetConfig, step: int, n_params: int, extra: dict) -> dict:
    return {"format": FORMAT, "version": 1, "step": step, "train": asdict(cfg), "network": net.to_json(),
            "parameters": n_params, **extra}


def save_checkpoint(folder: Path, model: LandmarkNet, opt: torch.optim.Optimizer, state: dict) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with atomic_path(folder / "weights.safetensors") as tmp:
        save_file({k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}, str(tmp))
    tensors = {f"{i}.{k}": v.detach().cpu().reshape(-1).contiguous()
               for i, s in opt.state_dict()["state"].items() for k, v in s.items()}
    with atomic_path(folder / "optimizer.safetensors") as tmp:
        save_file(tensors, str(tmp))
    with atomic_path(folder / "state.json") as tmp:
        tmp.write_text(json.dumps(state, indent=2))


def read_state(folder: Path) -> dict | None:
    """The checkpoint's state.json, or None where there is no checkpoint."""
    path = folder / "state.json"
    if not path.is_file():
        return None
    try:
        state = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: unreadable checkpoint state ({exc})") from None
    if state.get("format") != FORMAT:
        raise InputError(f"{path}: not a landmark-network checkpoint (format {state.get('format')!r})")
    return state


def load_model(folder: Path, device: str = "cpu") -> LandmarkNet:
    """The network stored in a checkpoint folder, in eval mode."""
    state = read_state(folder)
    if state is None:
        raise InputError(f"{folder}: no landmark-network checkpoint (state.json)")
    net = state["network"]
    model = LandmarkNet(NetConfig(size=net["size"], widths=tuple(net["widths"]), blocks=net["blocks"]))
    model.load_state_dict(load_file(str(folder / "weights.safetensors")))
    return model.to(device).eval()


def _restore_optimizer(folder: Path, opt: torch.optim.Optimizer, model: LandmarkNet, step: int) -> None:
    flat = load_file(str(folder / "optimizer.safetensors"))
    sd = opt.state_dict()
    for i, p in enumerate(model.parameters()):
        if f"{i}.exp_avg" in flat:
            sd["state"][i] = {"step": torch.tensor(float(step)),
                              "exp_avg": flat[f"{i}.exp_avg"].view_as(p).to(p.device),
                              "exp_avg_sq": flat[f"{i}.exp_avg_sq"].view_as(p).to(p.device)}
    opt.load_state_dict(sd)


@dataclass
class Run:
    """What ``train`` reads and writes: the samples, configs, output folder and starting weights."""

    samples: Samples
    cfg: TrainConfig
    net: NetConfig
    out: Path
    aug: AugmentConfig = AugmentConfig()
    init: Path | None = None
    """Checkpoint folder whose weights start the run (fine-tuning); None: ``init_weights``."""
    device: str = "cpu"
    progress: bool = True
    label: str = "train"
    prefetch: int = 2
    """Batches prepared ahead on a background thread while the network trains (0: prepare in line).
    Each batch depends only on (seed, step), so the weights do not depend on this."""


def train(run: Run) -> LandmarkNet:
    """Train (or resume, or return an already finished run from) ``run.out/checkpoint``."""
    folder = run.out / "checkpoint"
    state = read_state(folder)
    extra = {"samples": len(run.samples), "data": run.samples.digest(), "init": str(run.init) if run.init else None}
    want = json.loads(json.dumps(_state(run.cfg, run.net, 0, 0, extra)))  # tuples as JSON lists
    if state is not None and any(state.get(k) != want[k] for k in ("train", "network", "data")):
        raise InputError(f"{folder}: a checkpoint of another configuration is there; choose another --out")
    model = LandmarkNet(run.net)
    if state is not None:
        model.load_state_dict(load_file(str(folder / "weights.safetensors")))
    elif run.init is not None:
        model.load_state_dict(load_model(run.init).state_dict())
    else:
        init_weights(model, run.cfg.seed)
    model.to(run.device)
    opt = torch.optim.AdamW(model.parameters(), lr=run.cfg.lr, weight_decay=run.cfg.weight_decay)
    start = 0 if state is None else int(state["step"])
    if state is not None and start > 0:
        _restore_optimizer(folder, opt, model, start)
    losses = _loop(run, model, opt, start, folder, extra)
    if losses:
        with atomic_path(run.out / "loss.json") as tmp:
            tmp.write_text(json.dumps({"start": start, "loss": losses}))
    return model.eval()


def _loop(run: Run, model: LandmarkNet, opt: torch.optim.Optimizer, start: int, folder: Path, extra: dict
          ) -> list[float]:
    cfg, k = run.cfg, run.net.size / 128.0
    losses: list[float] = []
    model.train()
    with progress(run.label, cfg.steps, start, fields=("loss",), enabled=run.progress) as shown:
        for step, (x, y) in zip(range(start, cfg.steps), _batches(run, start), strict=True):
            for g in opt.param_groups:
                g["lr"] = learning_rate(cfg, step)
            loss = wing_loss(model(x.to(run.device)), y.to(run.device), cfg.wing_w * k, cfg.wing_eps * k)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()))
            done = step + 1
            if done % cfg.checkpoint_every == 0 or done == cfg.steps:
                save_checkpoint(folder, model, opt, _state(cfg, run.net, done, count_parameters(model), extra))
            shown.update(done, loss=losses[-1])
    return losses


def _step_batch(run: Run, step: int) -> tuple[torch.Tensor, torch.Tensor]:
    rng = np.random.default_rng([run.cfg.seed, step])
    return make_batch(run.samples, rng, run.aug, run.net.size, run.cfg.batch)


def _batches(run: Run, start: int) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
    """The batches of steps ``start`` … ``steps - 1`` in order, up to ``run.prefetch`` made ahead on one
    thread, so augmentation overlaps the network's step (torch releases the GIL while it computes)."""
    steps = range(start, run.cfg.steps)
    if run.prefetch <= 0:
        yield from (_step_batch(run, s) for s in steps)
        return
    ready: queue.Queue = queue.Queue(maxsize=run.prefetch)
    stop = threading.Event()

    def produce() -> None:
        for s in steps:
            try:
                item = ("ok", _step_batch(run, s))
            except BaseException as exc:  # handed to the consumer, which raises it
                item = ("error", exc)
            while not stop.is_set():
                try:
                    ready.put(item, timeout=0.1)
                    break
                except queue.Full:
                    continue
            if stop.is_set() or item[0] == "error":
                return

    worker = threading.Thread(target=produce, name="batch-prefetch", daemon=True)
    worker.start()
    try:
        for _ in steps:
            kind, value = ready.get()
            if kind == "error":
                raise value
            yield value
    finally:
        stop.set()
        worker.join()


def predict(model: LandmarkNet, images: np.ndarray, device: str = "cpu", batch: int = 64) -> np.ndarray:
    """(N, 68, 2) float64 landmarks in input pixels of (N, S, S, 3) float32 crops in [0, 1]."""
    out = []
    with torch.no_grad():
        for i in range(0, len(images), batch):
            x = torch.from_numpy(np.ascontiguousarray(images[i:i + batch])).permute(0, 3, 1, 2).to(device)
            out.append(model(x).cpu().numpy().astype(np.float64))
    return np.concatenate(out) if out else np.zeros((0, 68, 2))
