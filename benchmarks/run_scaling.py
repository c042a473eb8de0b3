"""Dataset throughput: frames per hour of `augment run` with 1 and N workers, locally and through Ray.

    python benchmarks/run_scaling.py [--recipe recipes/quickstart.yaml] [--workers N] [--set KEY=VALUE ...]
                                     [--no-ray] [--json benchmarks/run_scaling.json]

Each configuration renders the same recipe into a fresh folder (same seed, so the same frames) in
one run of this script. Wall time counts everything a user waits for: worker start, rig and model
loading, rendering and writing. Two ratios:

- efficiency = throughput(N workers, 1 render thread each) / (N × throughput(1 worker, 1 thread)):
  how well the backend scales out, with every worker given the same share of the machine;
- speed-up = throughput(config) / throughput(1 worker rendering on every core), the gain a user of
  this machine sees over a plain ``augment run`` (one process, drjit's threads on all cores).

The machine's own ceiling comes first: the same fixed CPU-bound job (single-threaded numpy matrix
products, a plain Python loop, and a bare single-thread Mitsuba render of a Cornell box) run once
alone and then as N copies at the same time. On a
virtual machine whose "cores" share physical resources, even that scales below 1, and no backend can
do better; ``efficiency / ceiling`` is the part the backend itself loses.

Two more columns split the N-worker loss: "fixed s" is the wall time not spent rendering on every
worker (start-up, loading, the tail after the last sequence, exit), and "work scaling" is
seconds per sequence alone / with N workers, how the rendering itself shares the machine.

It also sums the per-stage seconds every sequence records in meta.json (one-thread single run) into
shares of the sequences' time: decode (motion model or rig), labels, rgb, upload, post, write.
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


def sequence_seconds(stages: dict[str, float]) -> float:
    """The sequences' own time from their summed meta.json stages: plan + decode + scene build + render and write."""
    return sum(stages[k] for k in ("plan", "decode", "scene_build", "render_and_write"))


def run_once(recipe: Path, out: Path, workers: int, threads: int | None, backend: str, overrides: list[str]) -> dict:
    cmd = [sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(out), "--workers", str(workers),
           "--backend", backend, "--no-progress"] + ([] if threads is None else ["--threads", str(threads)])
    for o in overrides:
        cmd += ["--set", o]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stdout}\n{proc.stderr}")
    root = next(out.iterdir())
    rows = [json.loads(line) for line in root.joinpath("manifest.jsonl").read_text().splitlines()]
    frames = sum(r["n_frames"] * len(r["cameras"]) for r in rows)
    stages: dict[str, float] = {}
    for meta in root.glob("seq_*/meta.json"):
        for key, value in json.loads(meta.read_text())["timing_s"].items():
            stages[key] = stages.get(key, 0.0) + value
    sequence_s = sequence_seconds(stages)
    return {"backend": backend, "workers": workers, "threads_per_worker": threads, "wall_s": wall, "frames": frames,
            "frames_per_hour": frames / wall * 3600, "stage_s": stages, "sequence_s": sequence_s,
            # wall time not spent rendering sequences on every worker: start-up, loading, the last
            # worker's tail and exit
            "fixed_s": wall - sequence_s / workers}


_CEILING_JOBS = {
    "numpy_matmul": "import numpy as np; a = np.random.default_rng(0).random((384, 384), np.float32)\n"
                    "for _ in range(1500): a = (a @ a); a /= np.abs(a).max()",
    "python_loop": "s = 0\nfor i in range(12_000_000): s += i * i",
    # the renderer's own kind of work: one drjit thread path-tracing a Cornell box, no I/O, no start-up
    # cost inside the timed part beyond the imports and the first compile
    "mitsuba_render": "from augment.render import mitsuba as m\nmi, dr = m.mi, m.dr\nm.set_render_threads(1)\n"
                      "scene = mi.load_dict(mi.cornell_box())\n"
                      "for k in range(40): dr.eval(mi.render(scene, spp=16, seed=k))",
}


def machine_ceiling(n: int) -> dict[str, float]:
    """throughput(N concurrent copies) / (N × throughput(one copy)) of each fixed single-thread job."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

    def wall(copies: int, code: str) -> float:
        t0 = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", code], env=env) for _ in range(copies)]
        if any(p.wait() != 0 for p in procs):
            raise SystemExit("machine ceiling job failed")
        return time.perf_counter() - t0

    return {name: wall(1, code) / wall(n, code) for name, code in _CEILING_JOBS.items()}


def stage_shares(stages: dict[str, float]) -> dict[str, float]:
    """Shares of the sequences' own time (plan + decode + scene build + render and write)."""
    total = sequence_seconds(stages)
    shares = {k: stages[k] / total for k in ("decode", "labels", "rgb", "upload", "post", "write", "scene_build")}
    shares["decode_plus_labels"] = shares["decode"] + shares["labels"]
    return shares


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recipe", type=Path, default=REPO / "recipes" / "quickstart.yaml")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="N (default: the core count)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="recipe override (repeatable)")
    ap.add_argument("--no-ray", action="store_true", help="skip the Ray backend")
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "run_scaling.json")
    args = ap.parse_args()
    n = args.workers
    configs = [("local", 1, 1), ("local", n, 1), ("local", 1, None)] + ([] if args.no_ray else [("ray", n, 1)])
    ceiling = machine_ceiling(n)
    print(f"machine ceiling with {n} concurrent single-thread jobs: "
          + ", ".join(f"{k} {v:.2f}" for k, v in ceiling.items()), flush=True)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, (backend, workers, threads) in enumerate(configs):
            results.append(run_once(args.recipe, Path(tmp) / f"run{k}", workers, threads, backend, args.overrides))
            r = results[-1]
            print(f"{backend:6s} {workers:2d} worker(s) x {threads or 'all'} thread(s): {r['frames']:5d} frames in "
                  f"{r['wall_s']:7.1f} s = {r['frames_per_hour']:8.0f} frames/hour", flush=True)
    single, all_cores = results[0]["frames_per_hour"], results[2]["frames_per_hour"]
    for r in results:
        r["efficiency"] = r["frames_per_hour"] / (r["workers"] * single) if r["threads_per_worker"] == 1 else None
        r["speedup_over_one_all_core_worker"] = r["frames_per_hour"] / all_cores
        r["efficiency_over_ceiling"] = None if r["efficiency"] is None else r["efficiency"] / max(ceiling.values())
        # how the sequences' own work scales (each worker's seconds per sequence), start-up excluded
        r["work_scaling"] = results[0]["sequence_s"] / r["sequence_s"] if r["threads_per_worker"] == 1 else None
    print("\nbackend  workers  threads  wall s  fixed s  frames/h  efficiency  work scaling  speed-up vs 1 worker on "
          "all cores  efficiency / best ceiling")
    for r in results:
        eff = "" if r["efficiency"] is None else f"{r['efficiency']:.2f}"
        work = "" if r["work_scaling"] is None else f"{r['work_scaling']:.2f}"
        print(f"{r['backend']:7s} {r['workers']:7d} {str(r['threads_per_worker'] or 'all'):>8s} {r['wall_s']:7.1f} "
              f"{r['fixed_s']:8.1f} {r['frames_per_hour']:9.0f} {eff:>10s} {work:>13s} "
              f"{r['speedup_over_one_all_core_worker']:8.2f}"
              + ("" if r["efficiency"] is None else f" {r['efficiency_over_ceiling']:25.2f}"))
    shares = stage_shares(results[0]["stage_s"])
    print("\nshare of the sequences' time (1 worker, 1 thread): "
          + ", ".join(f"{k} {v * 100:.1f} %" for k, v in shares.items()))
    report = {"recipe": str(args.recipe), "overrides": args.overrides, "machine_ceiling": ceiling,
              "results": results, "stage_shares": shares,
              "machine": {"cores": os.cpu_count(), "processor": platform.processor(), "python": platform.python_version()},
              "date": time.strftime("%Y-%m-%d")}
    args.json.write_text(json.dumps(report, indent=2) + "\n")
    print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
