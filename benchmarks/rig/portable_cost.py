"""Cost of portable (fixed-order) arithmetic against BLAS, side by side in one run.

    python benchmarks/rig/portable_cost.py [--frames 120] [--rounds 5] [--json benchmarks/rig/portable_cost.json]

Rig evaluation of a sequence (identity + expression weights → (T, V, 3) vertices) with
``portable.lincomb`` against the BLAS product, and the label math of one frame
(projection of every vertex) with ``portable.matmul`` against ``@``. Both rigs when ICT is found
(``AUGMENT_ICT_PATH``). Medians of interleaved rounds.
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
    med = {k: float(np.median(v)) for k, v in runs.items()}
    err = float(np.abs(_blas_evaluate(rig, a, e) - rig.evaluate(a, e)).max())
    return {**{f"{k}_ms": 1e3 * v for k, v in med.items()}, "rig_ratio": med["rig_portable"] / med["rig_blas"],
            "labels_ratio": med["labels_portable"] / med["labels_blas"], "max_diff_m": err,
            "n_vertices": rig.n_vertices}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", default="benchmarks/rig/portable_cost.json")
    args = ap.parse_args()
    rigs = ["builtin"] + (["ict"] if os.environ.get("AUGMENT_ICT_PATH") else [])
    out = {name: measure(name, args.frames, args.rounds) for name in rigs}
    print(f"{'rig':8} {'eval BLAS':>11} {'portable':>10} {'ratio':>6} {'labels BLAS':>12} {'portable':>9} "
          f"{'ratio':>6} {'max diff':>9}")
    for name, m in out.items():
        print(f"{name:8} {m['rig_blas_ms']:9.2f}ms {m['rig_portable_ms']:8.2f}ms {m['rig_ratio']:6.2f} "
              f"{m['labels_blas_ms']:10.2f}ms {m['labels_portable_ms']:7.2f}ms {m['labels_ratio']:6.2f} {m['max_diff_m']:9.1e}")
    with open(args.json, "w") as f:
        json.dump({"frames": args.frames, "rounds": args.rounds, "rigs": out}, f, indent=2)


if __name__ == "__main__":
    main()
