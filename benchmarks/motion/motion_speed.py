"""Motion model speed and size: decode throughput, training time per 1k steps, checkpoint sizes.

    python benchmarks/motion/motion_speed.py [--rigs builtin,ict] [--train-steps 50] [--threads 1] [--json OUT]

Decode throughput: frames per second of ``model.decode`` (codes → full meshes, batch 1, no grad)
for 60-, 120- and 600-frame sequences, styled and Simple, paper-sized networks, rig-span basis
output (and direct output on the built-in head); the styled network also with ``identity_whiten`` and
``shape_identity`` off (the shipped built-in checkpoint's layout), so the default layout's cost is a ratio in one run.
Training time: ``--train-steps`` real steps of
``augment train``'s loop (batch 16, windows 30–120 frames of the real takes, one validation at
the end excluded), extrapolated to 1k steps. Checkpoint size: bytes of ``weights.safetensors``.
Untrained weights give the same timings as trained ones. Writes JSON (default benchmarks/motion/motion_speed.json).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.motion.training.checkpoint import save_checkpoint  # noqa: E402
from augment.motion.network.model import MotionConfig, count_parameters  # noqa: E402
from augment.motion.network.simple import build_model  # noqa: E402
from augment.motion.training.train import TrainConfig, draw_batch, prepare_data, reconstruction_loss  # noqa: E402
from augment.io.paths import atomic_path  # noqa: E402
from augment.rig.resolve import resolve_rig  # noqa: E402


# "previous": identity_whiten and shape_identity off (the shipped built-in checkpoint's layout), timed beside the default
LAYOUTS = {"default": {}, "previous": {"identity_whiten": False, "shape_identity": False}}


@torch.no_grad()
def decode_fps(model, n_frames: int, repeats: int) -> float:
    z = torch.randn(1, model.config.dim, generator=torch.Generator().manual_seed(0))
    times = torch.arange(n_frames, dtype=torch.float32)[None] / 30.0
    model.decode(z, z, times)  # warm-up
    start = time.perf_counter()
    for _ in range(repeats):
        model.decode(z, z, times)
    return repeats * n_frames / (time.perf_counter() - start)


def train_seconds_per_1k(rig, model_cfg: dict, steps: int) -> float:
    cfg = TrainConfig(rig=rig.name, steps=steps, model=model_cfg)
    data = prepare_data(cfg, rig=rig)
    with torch.random.fork_rng():
        torch.manual_seed(0)
        model = build_model(cfg.model, rig).train()
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr)
    rng = np.random.default_rng(0)
    elapsed = 0.0
    for step in range(steps + 2):  # two warm-up steps not timed
        tensors = draw_batch(cfg, data, rng).to_torch("cpu")
        start = time.perf_counter()
        loss = reconstruction_loss(model, tensors, torch.Generator().manual_seed(step))
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step >= 2:
            elapsed += time.perf_counter() - start
    return elapsed / steps * 1000.0


def checkpoint_bytes(model, rig) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        save_checkpoint(tmp, model, rig, 0)
        return (Path(tmp) / "weights.safetensors").stat().st_size


def bench_rig(spec: str, train_steps: int) -> list[dict]:
    rig = resolve_rig(spec)
    variants = [("styled", "basis", "default"), ("styled", "basis", "previous"), ("simple", "basis", "default")]
    variants += [("styled", "direct", "default")] if spec == "builtin" else []
    rows = []
    for kind, output, layout in variants:
        model_cfg = {"kind": kind, "output": output, **LAYOUTS[layout]}
        with torch.random.fork_rng():
            torch.manual_seed(0)
            model = build_model(MotionConfig(**model_cfg), rig).eval()
        row = {"rig": spec, "vertices": rig.n_vertices, "kind": kind, "output": output, "layout": layout,
               "parameters": count_parameters(model), "checkpoint_mb": checkpoint_bytes(model, rig) / 1e6}
        for n in (60, 120, 600):
            row[f"decode_fps_{n}"] = decode_fps(model, n, repeats=max(2, 1200 // n))
        if train_steps:
            steps = train_steps if output == "basis" else max(5, train_steps // 5)
            row["train_s_per_1k"] = train_seconds_per_1k(rig, model_cfg, steps)
            row["train_steps_timed"] = steps
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rigs", default="builtin,ict")
    ap.add_argument("--train-steps", type=int, default=50)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", default=str(REPO / "benchmarks" / "motion" / "motion_speed.json"))
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rows = [r for spec in args.rigs.split(",") for r in bench_rig(spec.strip(), args.train_steps)]
    print(f"\n{'rig':8} {'kind':7} {'output':7} {'layout':9} {'params':>10} {'ckpt MB':>8} {'fps@60':>8} {'fps@120':>8} "
          f"{'fps@600':>8} {'s/1k steps':>10}")
    for r in rows:
        print(f"{r['rig']:8} {r['kind']:7} {r['output']:7} {r['layout']:9} {r['parameters']:>10,} {r['checkpoint_mb']:>8.2f} "
              f"{r['decode_fps_60']:>8.0f} {r['decode_fps_120']:>8.0f} {r['decode_fps_600']:>8.0f} "
              f"{r.get('train_s_per_1k', float('nan')):>10.0f}")
    report = {"machine": platform.platform(), "processor": platform.processor(), "torch_threads": args.threads,
              "device": "cpu", "rows": rows}
    with atomic_path(args.json) as tmp:
        tmp.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
