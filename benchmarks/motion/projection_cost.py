"""Cost of the portable key-frame projection against the torch one, side by side in one run.

    python benchmarks/motion/projection_cost.py [--frames 60] [--every 10] [--steps 50] [--rounds 3]
        [--json benchmarks/motion/projection_cost.json]

The dataset path's projection (``motion.apps.project_portable``: float64, exact fixed-point
products, hand-written backward, numpy Adam) against ``edit_project.project`` (torch autograd,
float32) on the same inputs: a rig sequence (a prior identity, smooth random blend weights) seen at
every ``--every``-th frame, the identity and observed weights given as the dataset path gives them.
One BLAS and one torch thread, as dataset workers run. Each round runs both (after one warm-up
run each); medians of the rounds, and the largest vertex and code differences between the two.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads: one BLAS thread
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

from augment.motion.apps.edit_project import ProjectionConfig, keyframe_mask, project  # noqa: E402
from augment.motion.apps.project_portable import project_portable  # noqa: E402
from augment.motion.training.checkpoint import load_checkpoint, resolve_checkpoint  # noqa: E402
from augment.rig.resolve import resolve_rig  # noqa: E402


def _inputs(rig, frames: int, every: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    ident = (0.5 * rng.normal(size=rig.n_identity)).astype(np.float32)
    phase, active = rng.uniform(0, 6, rig.n_expressions), rng.random(rig.n_expressions) < 0.3
    w = (np.clip(0.4 + 0.3 * np.sin(np.arange(frames)[:, None] / 5 + phase), 0, 1) * active).astype(np.float32)
    mask = keyframe_mask(frames, every)
    target = rig.evaluate(ident, w)
    target[~mask] = np.nan
    return {"target": target, "times": (np.arange(frames) / 30).astype(np.float32), "frame_mask": mask,
            "identity_weights": ident, "weights": np.where(mask[:, None], w, np.nan).astype(np.float32)}


def measure(name: str, frames: int, every: int, steps: int, rounds: int) -> dict:
    rig = resolve_rig(name)
    ckpt = load_checkpoint(resolve_checkpoint(name), rig)
    args = _inputs(rig, frames, every)
    config = ProjectionConfig(steps=steps)
    runs = {
        "torch": lambda: project(ckpt.model, rig, latents=ckpt.latents, config=config, **args),
        "portable": lambda: project_portable(ckpt.inference, rig, latents=ckpt.latents, config=config, **args),
    }
    results = {k: fn() for k, fn in runs.items()}  # warm-up (imports, the prior's precision, weight rounding)
    times: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(rounds):
        for key, fn in runs.items():
            t0 = time.perf_counter()
            results[key] = fn()
            times[key].append(time.perf_counter() - t0)
    med = {k: float(np.median(v)) for k, v in times.items()}
    a, b = results["torch"], results["portable"]
    return {"torch_s": med["torch"], "portable_s": med["portable"], "ratio": med["portable"] / med["torch"],
            "torch_ms_per_step": 1e3 * med["torch"] / steps, "portable_ms_per_step": 1e3 * med["portable"] / steps,
            "max_vertex_diff_mm": 1e3 * float(np.abs(a.vertices - b.vertices).max()),
            "max_z_perf_diff": float(np.abs(a.z_perf - b.z_perf).max()),
            "rms_mm": {"torch": a.observed_rms_mm, "portable": b.observed_rms_mm}, "n_vertices": rig.n_vertices}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", default="benchmarks/motion/projection_cost.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    rigs = ["builtin"] + (["ict"] if os.environ.get("AUGMENT_ICT_PATH") else [])
    out = {name: measure(name, args.frames, args.every, args.steps, args.rounds) for name in rigs}
    print(f"{'rig':8} {'torch s':>8} {'portable s':>11} {'ratio':>6} {'ms/step':>15} {'max diff mm':>12} {'rms mm':>15}")
    for name, m in out.items():
        print(f"{name:8} {m['torch_s']:8.2f} {m['portable_s']:11.2f} {m['ratio']:6.2f} "
              f"{m['torch_ms_per_step']:7.1f}/{m['portable_ms_per_step']:<7.1f} {m['max_vertex_diff_mm']:12.1e} "
              f"{m['rms_mm']['torch']:7.3f}/{m['rms_mm']['portable']:.3f}")
    with open(args.json, "w") as f:
        json.dump({k: v for k, v in vars(args).items() if k != "json"} | {"rigs": out}, f, indent=2)


if __name__ == "__main__":
    main()
