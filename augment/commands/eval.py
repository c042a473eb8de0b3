"""``augment eval sim2real``: train the landmark network on synthetic frames (and/or real
photographs), evaluate every trained stage on folders of real photographs, write the report."""

from __future__ import annotations

import json as jsonlib
import time
from dataclasses import asdict
from pathlib import Path

import torch

from ..errors import InputError
from ..eval.augmentations import AugmentConfig
from ..eval.crops import BOX_SCALE
from ..eval.data import Samples, load_real, load_synthetic
from ..eval.evaluate import Evaluation, evaluate
from ..eval.network import NetConfig, count_parameters
from ..eval.report import ced_plot, contact_sheet, write_json
from ..eval.train import Run, TrainConfig, train
from .options import Sim2RealOptions

FINETUNE_LR = 3e-4
"""Peak learning rate of the real fine-tuning stage after synthetic training."""
PROTOCOL = (f"square box centred on the ground-truth landmarks' bounding box, side {BOX_SCALE} x its larger "
            "side, resampled to the network input (same for synthetic frames and real photographs)")


def _device(device: str) -> str:
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise InputError("--device cuda: no CUDA device is available to torch here")
    return device


def _check(dataset: list[str] | None, real: list[str], real_train: str | None, steps: int, finetune_steps: int,
           size: int, batch: int, every: int) -> None:
    if not dataset and not real_train:
        raise InputError("give --dataset (synthetic training) and/or --real-train (real photographs)")
    if not real:
        raise InputError("--real: at least one folder of photographs to evaluate on")
    if size % 32 or size < 32:
        raise InputError(f"--size must be a positive multiple of 32, got {size}")
    for name, v in (("--steps", steps), ("--finetune-steps", finetune_steps), ("--batch", batch), ("--every", every)):
        if v < 1:
            raise InputError(f"{name} must be >= 1, got {v}")


def _stages(dataset, real_train, out: Path, base: TrainConfig, finetune_steps: int, labels: str, every: int,
            net: NetConfig) -> list[tuple[str, Samples, TrainConfig, Path | None]]:
    stages: list[tuple[str, Samples, TrainConfig, Path | None]] = []
    if dataset:
        synth = Samples.concat([load_synthetic(d, net.size, labels, every) for d in dataset])
        stages.append(("synthetic", synth, base, None))
    if real_train:
        real = load_real(real_train, net.size)
        if dataset:
            ft = TrainConfig(**{**asdict(base), "steps": finetune_steps, "lr": FINETUNE_LR})
            stages.append(("finetune", real, ft, out / "synthetic" / "checkpoint"))
        else:
            stages.append(("real", real, base, None))
    return stages


def _table(report: dict) -> str:
    lines = ["stage        set          n    NME io %  NME ip %  NME diag %  FR@10 %  AUC@8  AUC@10"]
    for stage, sets in report["results"].items():
        for name, m in sets.items():
            lines.append(f"{stage:<12} {name:<12} {m['n_faces']:<4} {m['nme_inter_ocular'] * 100:8.2f}  "
                         f"{m['nme_inter_pupil'] * 100:8.2f}  {m['nme_box_diagonal'] * 100:10.2f}  "
                         f"{m['failure_rate_10'] * 100:7.1f}  {m['auc_8']:.3f}  {m['auc_10']:.3f}")
    return "\n".join(lines)


def sim2real(opts: Sim2RealOptions) -> int:
    dataset, real, real_train, labels = opts.dataset, opts.real, opts.real_train, opts.labels
    _check(dataset, real, real_train, opts.steps, opts.finetune_steps, opts.size, opts.batch, opts.every)
    dev, root, net = _device(opts.device), Path(opts.out), NetConfig(size=opts.size)
    base = TrainConfig(steps=opts.steps, batch=opts.batch, seed=opts.seed)
    training, results, evals = [], {}, {}
    for name, samples, cfg, init in _stages(dataset, real_train, root, base, opts.finetune_steps, labels, opts.every, net):
        t0 = time.perf_counter()
        model = train(Run(samples, cfg, net, root / name, AugmentConfig(), init, dev, not opts.no_progress, name))
        training.append({"stage": name, "samples": len(samples), "steps": cfg.steps, "batch": cfg.batch,
                         "lr": cfg.lr, "init": str(init) if init else None, "seconds": time.perf_counter() - t0,
                         "checkpoint": str(root / name / "checkpoint")})
        evals[name] = [evaluate(model, folder, dev) for folder in real]
        results[name] = {ev.name: ev.metrics() for ev in evals[name]}
    report = {"format": "augment-sim2real", "version": 1, "datasets": dataset or [], "labels": labels,
              "real": real, "real_train": real_train, "device": dev, "seed": opts.seed,
              "network": {**net.to_json(), "parameters": count_parameters(model), "kind": "ResNet-style regressor"},
              "box_protocol": PROTOCOL, "augmentations": asdict(AugmentConfig()), "training": training,
              "results": results}
    write_json(root / "report.json", report)
    _plots(root, evals)
    text = _table(report)
    (print(jsonlib.dumps({k: v for k, v in report.items() if k != "results"} | {"table": text}, indent=2))
     if opts.json else print(text))
    return 0


def _plots(root: Path, evals: dict[str, list[Evaluation]]) -> None:
    curves = {f"{stage} / {ev.name}": ev.metrics()["per_face"] for stage, evs in evals.items() for ev in evs}
    ced_plot(root / "ced.png", curves, "cumulative error distribution")
    last = list(evals)[-1]
    contact_sheet(root / "contact_sheet.png", evals[last])
