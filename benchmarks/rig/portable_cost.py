"""Cost of portable (fixed-order) arithmetic against BLAS, side by side in one run.

    python benchmarks/rig/portable_cost.py [--frames 120] [--rounds 5] [--json benchmarks/rig/portable_cost.json]

Rig evaluation of a sequence (identity + expression weights → (T, V, 3) vertices) with
``portable.lincomb`` against the BLAS product, and the label math of one frame
(projection of every vertex) with ``portable.matmul`` against ``@``, and the motion network's
decode of one window (z_id, z_perf → (T, V, 3)) through ``PortableForward`` against the torch model
(one torch thread, as dataset workers run). Both rigs when ICT is found (``AUGMENT_ICT_PATH``).
Medians of interleaved rounds.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from augment import portable
from augment.rig.resolve import resolve_rig


def _blas_evaluate(rig, a, e):
    out = np.broadcast_to(rig.canonical, e.shape[:-1] + rig.canonical.shape).astype(np.float32, copy=True)
    out += (a @ rig.identity_basis.reshape(rig.n_identity, -1)).reshape(rig.canonical.shape)
    out += (e @ rig.expression_basis.reshape(rig.n_expressions, -1)).reshape(e.shape[:-1] + rig.canonical.shape)
    return out


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def measure(name: str, frames: int, rounds: int) -> dict[str, float]:
    rig = resolve_rig(name)
    rng = np.random.default_rng(0)
    a = rng.normal(size=rig.n_identity).astype(np.float32)
    e = rng.uniform(0, 1, (frames, rig.n_expressions)).astype(np.float32) * (rng.random(rig.n_expressions) < 0.6)
    R, t = np.linalg.qr(rng.normal(size=(3, 3)))[0], np.array([0.0, 0.0, 0.6])
    pts = rig.canonical.astype(np.float64)
    runs = {"rig_blas": [], "rig_portable": [], "labels_blas": [], "labels_portable": []}
    for _ in range(rounds):
        runs["rig_blas"].append(_timed(lambda: _blas_evaluate(rig, a, e)) / frames)
        runs["rig_portable"].append(_timed(lambda: rig.evaluate(a, e)) / frames)
        runs["labels_blas"].append(_timed(lambda: pts @ R.T + t))
        runs["labels_portable"].append(_timed(lambda: portable.matmul(pts, R.T) + t))
    torch_decode, fast_decode, decode_err = _decode_runs(name, rig, frames, rounds)
    runs["decode_torch"], runs["decode_portable"] = torch_decode, fast_decode
    med = {k: float(np.median(v)) for k, v in runs.items()}
    err = float(np.abs(_blas_evaluate(rig, a, e) - rig.evaluate(a, e)).max())
    return {**{f"{k}_ms": 1e3 * v for k, v in med.items()}, "rig_ratio": med["rig_portable"] / med["rig_blas"],
            "labels_ratio": med["labels_portable"] / med["labels_blas"], "max_diff_m": err,
            "decode_ratio": med["decode_portable"] / med["decode_torch"], "decode_max_diff_m": decode_err,
            "n_vertices": rig.n_vertices}


def _decode_runs(name: str, rig, frames: int, rounds: int) -> tuple[list[float], list[float], float]:
    """Seconds per frame of a window's decode, torch and portable, interleaved; their largest difference (m)."""
    import torch

    from augment.motion.training.checkpoint import load_checkpoint, resolve_checkpoint

    torch.set_num_threads(1)
    ckpt = load_checkpoint(resolve_checkpoint(name), rig)
    gen = torch.Generator().manual_seed(0)
    z_id, z_perf = torch.randn(2, 1, ckpt.config.dim, generator=gen).unbind(0)
    times = torch.arange(frames, dtype=torch.float32)[None] / 30.0
    slow, fast = [], []
    with torch.no_grad():
        for _ in range(rounds):
            slow.append(_timed(lambda: ckpt.model.decode(z_id, z_perf, times)) / frames)
            fast.append(_timed(lambda: ckpt.inference.decode(z_id, z_perf, times)) / frames)
        diff = float((ckpt.model.decode(z_id, z_perf, times) - ckpt.inference.decode(z_id, z_perf, times)).abs().max())
    return slow, fast, diff


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", default="benchmarks/rig/portable_cost.json")
    args = ap.parse_args()
    rigs = ["builtin"] + (["ict"] if os.environ.get("AUGMENT_ICT_PATH") else [])
    out = {name: measure(name, args.frames, args.rounds) for name in rigs}
    print(f"{'rig':8} {'eval BLAS':>11} {'portable':>10} {'ratio':>6} {'labels BLAS':>12} {'portable':>9} "
          f"{'ratio':>6} {'max diff':>9} {'decode torch':>13} {'portable':>9} {'ratio':>6} {'max diff':>9}")
    for name, m in out.items():
        print(f"{name:8} {m['rig_blas_ms']:9.2f}ms {m['rig_portable_ms']:8.2f}ms {m['rig_ratio']:6.2f} "
              f"{m['labels_blas_ms']:10.2f}ms {m['labels_portable_ms']:7.2f}ms {m['labels_ratio']:6.2f} {m['max_diff_m']:9.1e} "
              f"{m['decode_torch_ms']:11.2f}ms {m['decode_portable_ms']:7.2f}ms {m['decode_ratio']:6.2f} "
              f"{m['decode_max_diff_m']:9.1e}")
    with open(args.json, "w") as f:
        json.dump({"frames": args.frames, "rounds": args.rounds, "rigs": out}, f, indent=2)


if __name__ == "__main__":
    main()
