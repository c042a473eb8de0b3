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
from ..eval.boxes import BoxProtocol
from ..eval.data import Samples, load_frames, load_real, subset, synthetic_frames
from ..eval.evaluate import Evaluation, evaluate
from ..eval.network import NetConfig, count_parameters
from ..eval.report import ced_plot, contact_sheet, write_json
from ..eval.train import Run, TrainConfig, train
from .options import Sim2RealOptions

FINETUNE_LR = 3e-4
"""Peak learning rate of the real fine-tuning stage after synthetic training."""
PROTOCOL = (f"square box centred on the ground-truth landmarks' bounding box, side {BOX_SCALE} x its larger "
            "side, resampled to the network input (same for synthetic frames and real photographs)")
DETECTOR_PROTOCOL = ("evaluated photographs: the detector's box mapped onto the landmarks' bounding box by a fixed "
                     "linear map (scale_x, scale_y, offset_x, offset_y; medians of per-face ratios on the fitting "
                     f"folder), then squared to {BOX_SCALE} x its larger side; training crops: " + PROTOCOL)


def _device(device: str) -> str:
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise InputError("--device cuda: no CUDA device is available to torch here")
    return device


def _check(opts: Sim2RealOptions) -> None:
    if not opts.dataset and not opts.real_train:
        raise InputError("give --dataset (synthetic training) and/or --real-train (real photographs)")
    if not opts.real:
        raise InputError("--real: at least one folder of photographs to evaluate on")
    if opts.size % 32 or opts.size < 32:
        raise InputError(f"--size must be a positive multiple of 32, got {opts.size}")
    for name, v in (("--steps", opts.steps), ("--finetune-steps", opts.finetune_steps), ("--batch", opts.batch),
                    ("--every", opts.every), ("--max-frames", 1 if opts.max_frames is None else opts.max_frames)):
        if v < 1:
            raise InputError(f"{name} must be >= 1, got {v}")
    if opts.box == "detector" and not opts.detector_boxes:
        raise InputError("--box detector needs --detector-boxes FILE (benchmarks/eval/detect_boxes.py writes one)")
    if opts.box == "detector" and not (opts.box_fit or opts.real_train):
        raise InputError("--box detector needs --box-fit FOLDER or --real-train: the photographs that fit the "
                         "detector -> landmark box map (never an evaluation set)")
    if opts.box == "landmarks" and (opts.detector_boxes or opts.box_fit):
        raise InputError("--detector-boxes and --box-fit are used only with --box detector")


def _protocol(opts: Sim2RealOptions) -> BoxProtocol:
    if opts.box == "landmarks":
        return BoxProtocol("landmarks")
    return BoxProtocol("detector", opts.detector_boxes, opts.box_fit or opts.real_train)


def _stages(opts: Sim2RealOptions, out: Path, base: TrainConfig, net: NetConfig
            ) -> list[tuple[str, Samples, TrainConfig, Path | None]]:
    stages: list[tuple[str, Samples, TrainConfig, Path | None]] = []
    if opts.dataset:
        frames = [f for d in opts.dataset for f in synthetic_frames(d, opts.labels, opts.every)]
        stages.append(("synthetic", load_frames(subset(frames, opts.max_frames), net.size), base, None))
    if opts.real_train:
        real = load_real(opts.real_train, net.size)
        if opts.dataset:
            ft = TrainConfig(**{**asdict(base), "steps": opts.finetune_steps, "lr": FINETUNE_LR})
            stages.append(("finetune", real, ft, out / "synthetic" / "checkpoint"))
        else:
            stages.append(("real", real, base, None))
    return stages


def _table(report: dict) -> str:
    lines = ["stage        set          n    miss %  NME io %  NME ip %  NME diag %  FR@10 %  AUC@8  AUC@10"]
    for stage, sets in report["results"].items():
        for name, m in sets.items():
            lines.append(f"{stage:<12} {name:<12} {m['n_faces']:<4} {m['miss_rate'] * 100:6.1f}  "
                         f"{m['nme_inter_ocular'] * 100:8.2f}  {m['nme_inter_pupil'] * 100:8.2f}  "
                         f"{m['nme_box_diagonal'] * 100:10.2f}  {m['failure_rate_10'] * 100:7.1f}  "
                         f"{m['auc_8']:.3f}  {m['auc_10']:.3f}")
    return "\n".join(lines)


def sim2real(opts: Sim2RealOptions) -> int:
    _check(opts)
    boxes = _protocol(opts)
    dev, root, net = _device(opts.device), Path(opts.out), NetConfig(size=opts.size)
    base = TrainConfig(steps=opts.steps, batch=opts.batch, seed=opts.seed)
    training, results, evals = [], {}, {}
    for name, samples, cfg, init in _stages(opts, root, base, net):
        t0 = time.perf_counter()
        model = train(Run(samples, cfg, net, root / name, AugmentConfig(), init, dev, not opts.no_progress, name))
        training.append({"stage": name, "samples": len(samples), "steps": cfg.steps, "batch": cfg.batch,
                         "lr": cfg.lr, "init": str(init) if init else None, "seconds": time.perf_counter() - t0,
                         "checkpoint": str(root / name / "checkpoint")})
        evals[name] = [evaluate(model, folder, dev, boxes) for folder in opts.real]
        results[name] = {ev.name: ev.metrics() for ev in evals[name]}
    report = {"format": "augment-sim2real", "version": 1, "datasets": opts.dataset or [], "labels": opts.labels,
              "max_frames": opts.max_frames, "real": opts.real, "real_train": opts.real_train, "device": dev,
              "seed": opts.seed,
              "network": {**net.to_json(), "parameters": count_parameters(model), "kind": "ResNet-style regressor"},
              "box_protocol": boxes.to_json(PROTOCOL if opts.box == "landmarks" else DETECTOR_PROTOCOL),
              "augmentations": asdict(AugmentConfig()), "training": training, "results": results}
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
