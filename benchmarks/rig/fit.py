"""Fit error and time per frame on the real ICT rig with weights from a real Live Link take.

    python benchmarks/rig/fit.py [--take PATH] [--frames N] [--noise-mm 0,0.3] [--smooth 0,0.01] [--json OUT]

Meshes are made from ICT (a random identity from the prior, fixed seed) posed with the take's
weights (mapped onto ICT, resampled to 30 fps); Gaussian noise of the given standard deviation
per coordinate stands in for scan noise. Each row fits the whole sequence with ``fit_weights``
(identity known) and reports the geometry error (mean / max per-vertex distance, mm), the weight
RMSE against the take, and seconds per frame. Writes JSON (default ``benchmarks/rig/fit.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.io.paths import atomic_path  # noqa: E402
from augment.perf.fit import fit_weights  # noqa: E402
from augment.perf.livelink import import_take  # noqa: E402
from augment.rig.ict import ict_rig  # noqa: E402

DEFAULT_TAKE = REPO.parent / "shared" / "performances" / "livelinkface-alexdjulin" / "facial.csv"
DEFAULT_ICT = Path.home() / ".cache" / "augment-tests" / "ict" / "FaceXModel"


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--take", type=Path, default=DEFAULT_TAKE, help="Live Link CSV whose weights pose the meshes")
    ap.add_argument("--ict", default=str(DEFAULT_ICT) if DEFAULT_ICT.exists() else None,
                    help="ICT folder or archive (default: the test cache, else the usual resolution)")
    ap.add_argument("--frames", type=int, default=1000, help="frames of the take to fit (from its start)")
    ap.add_argument("--noise-mm", type=_floats, default=[0.0, 0.3], help="comma-separated noise levels (mm)")
    ap.add_argument("--smooth", type=_floats, default=[0.0, 0.01], help="comma-separated smoothing weights")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "rig" / "fit.json")
    args = ap.parse_args()

    rig = ict_rig(args.ict)
    perf = import_take(args.take, rig, fps=30.0)
    weights = perf.weights[: args.frames]
    rng = np.random.default_rng(args.seed)
    identity = rng.standard_normal(rig.n_identity).astype(np.float32)
    clean = rig.evaluate(identity, weights)  # (T, V, 3) metres
    rows = []
    print(f"{perf.source}: {weights.shape[0]} frames on ICT ({rig.n_vertices} vertices, {rig.n_expressions} shapes)")
    print(f"{'noise mm':>8} {'smooth':>7} {'mean mm':>9} {'max mm':>8} {'w RMSE':>8} {'ms/frame':>9} "
          f"{'(QP only)':>9} {'steps':>6}")
    for noise in args.noise_mm:
        verts = clean if noise == 0 else clean + rng.normal(0, noise * 1e-3, clean.shape).astype(np.float32)
        for smooth in args.smooth:
            t0 = time.perf_counter()
            fitted, report = fit_weights(rig, verts, identity=identity, smooth=smooth)
            seconds = time.perf_counter() - t0
            rmse = float(np.sqrt(np.mean((fitted.astype(np.float64) - weights) ** 2)))
            stats = report.solver.get("coupled", report.solver)
            row = {"noise_mm": noise, "smooth": smooth, "mean_error_mm": report.mean_error_mm,
                   "max_error_mm": report.max_error_mm, "weight_rmse": rmse,
                   "ms_per_frame": 1e3 * seconds / weights.shape[0], "solver_steps": stats["steps"],
                   "kkt_violation": stats["kkt_violation"], "at_bounds": report.at_bounds,
                   "ms_per_frame_by_stage": {k: 1e3 * v / weights.shape[0] for k, v in report.solver["seconds"].items()}}
            rows.append(row)
            print(f"{noise:8.2f} {smooth:7.3f} {row['mean_error_mm']:9.5f} {row['max_error_mm']:8.4f} "
                  f"{rmse:8.5f} {row['ms_per_frame']:9.3f} {row['ms_per_frame_by_stage']['qp']:9.3f} "
                  f"{row['solver_steps']:6d}")
    out = {"take": perf.source, "frames": int(weights.shape[0]), "vertices": rig.n_vertices,
           "expressions": rig.n_expressions, "condition_number": report.condition_number, "rows": rows,
           "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()}}
    print(f"condition number of A A^T: {report.condition_number:.3g}")
    with atomic_path(args.json) as tmp:
        tmp.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
