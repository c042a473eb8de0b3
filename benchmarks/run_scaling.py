"""Dataset throughput: frames per hour of `augment run` with 1 and N workers, locally and through Ray.

    python benchmarks/run_scaling.py [--recipe recipes/quickstart.yaml] [--workers N] [--set KEY=VALUE ...]
                                     [--no-ray] [--json benchmarks/run_scaling.json]

Each configuration renders the same recipe into a fresh folder (same seed, so the same frames) in
one run of this script; the table gives wall time, frames/hour and the scaling efficiency
``throughput(N) / (N × throughput(1))``. Wall time counts everything a user waits for: worker start,
rig and model loading, rendering and writing.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_once(recipe: Path, out: Path, workers: int, backend: str, overrides: list[str]) -> dict:
    cmd = [sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(out), "--workers", str(workers),
           "--backend", backend, "--no-progress"]
    for o in overrides:
        cmd += ["--set", o]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stdout}\n{proc.stderr}")
    rows = [json.loads(line) for line in next(out.iterdir()).joinpath("manifest.jsonl").read_text().splitlines()]
    frames = sum(r["n_frames"] * len(r["cameras"]) for r in rows)
    return {"backend": backend, "workers": workers, "wall_s": wall, "frames": frames,
            "frames_per_hour": frames / wall * 3600}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recipe", type=Path, default=REPO / "recipes" / "quickstart.yaml")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="N (default: the core count)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="recipe override (repeatable)")
    ap.add_argument("--no-ray", action="store_true", help="skip the Ray backend")
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "run_scaling.json")
    args = ap.parse_args()
    configs = [("local", 1), ("local", args.workers)] + ([] if args.no_ray else [("ray", args.workers)])
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, (backend, n) in enumerate(configs):
            results.append(run_once(args.recipe, Path(tmp) / f"run{k}", n, backend, args.overrides))
            r = results[-1]
            print(f"{backend:6s} {n:2d} worker(s): {r['frames']:5d} frames in {r['wall_s']:7.1f} s = "
                  f"{r['frames_per_hour']:8.0f} frames/hour", flush=True)
    single = results[0]["frames_per_hour"]
    for r in results:
        r["efficiency"] = r["frames_per_hour"] / (r["workers"] * single)
    print("\nbackend  workers  wall s  frames/h  efficiency (throughput / (N x single))")
    for r in results:
        print(f"{r['backend']:7s} {r['workers']:7d} {r['wall_s']:7.1f} {r['frames_per_hour']:9.0f} {r['efficiency']:10.2f}")
    report = {"recipe": str(args.recipe), "overrides": args.overrides, "results": results,
              "machine": {"cores": os.cpu_count(), "processor": platform.processor(), "python": platform.python_version()},
              "date": time.strftime("%Y-%m-%d")}
    args.json.write_text(json.dumps(report, indent=2) + "\n")
    print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
