"""Dataset throughput: frames per hour of `augment run` with 1 and N workers, locally and through Ray.

    python benchmarks/run/run_scaling.py [--recipe recipes/quickstart.yaml] [--workers N] [--set KEY=VALUE ...]
                                     [--no-ray] [--configs local1,localN,localall,ray] [--repeat R]
                                     [--json benchmarks/run/run_scaling.json]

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

With ``--repeat R`` the configurations run R times, interleaved (round 1: every configuration, then
round 2, ...), and each round's N-worker efficiency is taken against the same round's single worker:
this VM's speed drifts by 10 % between minutes, and a baseline measured once flatters or penalises
every ratio taken from it. The median over rounds is reported beside each round's figure.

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
from statistics import median

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.io.paths import atomic_path  # noqa: E402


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
    ap.add_argument("--configs", default="local1,localN,localall,ray",
                    help="which runs, in this order: local1 (the baseline, always run), localN, localall, ray")
    ap.add_argument("--repeat", type=int, default=1, help="rounds of every configuration, interleaved")
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "run" / "run_scaling.json")
    args = ap.parse_args()
    n = args.workers
    configs = chosen_configs(args.configs, n, args.no_ray)
    ceiling = machine_ceiling(n)
    print(f"machine ceiling with {n} concurrent single-thread jobs: "
          + ", ".join(f"{k} {v:.2f}" for k, v in ceiling.items()), flush=True)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for rnd in range(args.repeat):
            round_rows = []
            for k, (backend, workers, threads) in enumerate(configs):
                r = run_once(args.recipe, Path(tmp) / f"run{rnd}_{k}", workers, threads, backend, args.overrides)
                round_rows.append({**r, "round": rnd})
                print(f"round {rnd + 1}: {backend:6s} {workers:2d} worker(s) x {threads or 'all'} thread(s): "
                      f"{r['frames']:5d} frames in {r['wall_s']:7.1f} s = {r['frames_per_hour']:8.0f} frames/hour",
                      flush=True)
            add_ratios(round_rows, ceiling)
            results += round_rows
    print_rows(results)
    medians = median_efficiencies(results)
    if args.repeat > 1:
        print("\nmedian over rounds: " + ", ".join(f"{k} efficiency {v:.2f}" for k, v in medians.items()))
    shares = stage_shares(results[0]["stage_s"])
    print("\nshare of the sequences' time (1 worker, 1 thread): "
          + ", ".join(f"{k} {v * 100:.1f} %" for k, v in shares.items()))
    report = {"recipe": str(args.recipe), "overrides": args.overrides, "repeat": args.repeat,
              "machine_ceiling": ceiling, "results": results, "median_efficiency": medians, "stage_shares": shares,
              "machine": {"cores": os.cpu_count(), "processor": platform.processor(), "python": platform.python_version()},
              "date": time.strftime("%Y-%m-%d")}
    with atomic_path(args.json) as tmp_json:
        tmp_json.write_text(json.dumps(report, indent=2) + "\n")
    print(f"\nwrote {args.json}")
    return 0


def chosen_configs(names: str, n: int, no_ray: bool) -> list[tuple[str, int, int | None]]:
    """(backend, workers, threads per worker or None = all cores) per named run; local1 always first."""
    known = {"local1": ("local", 1, 1), "localN": ("local", n, 1), "localall": ("local", 1, None), "ray": ("ray", n, 1)}
    picked = [x.strip() for x in names.split(",") if x.strip()]
    unknown = [x for x in picked if x not in known]
    if unknown:
        raise SystemExit(f"--configs: unknown {unknown}; expected some of {sorted(known)}")
    if no_ray and "ray" in picked:
        picked.remove("ray")
    return [known["local1"]] + [known[x] for x in picked if x != "local1"]


def add_ratios(rows: list[dict], ceiling: dict[str, float]) -> None:
    """Efficiency, work scaling and speed-up of one round's rows against that round's baselines."""
    single = rows[0]
    all_cores = next((r for r in rows if r["threads_per_worker"] is None), None)
    for r in rows:
        r["efficiency"] = r["frames_per_hour"] / (r["workers"] * single["frames_per_hour"]) \
            if r["threads_per_worker"] == 1 else None
        r["speedup_over_one_all_core_worker"] = None if all_cores is None else \
            r["frames_per_hour"] / all_cores["frames_per_hour"]
        r["efficiency_over_ceiling"] = None if r["efficiency"] is None else r["efficiency"] / max(ceiling.values())
        # how the sequences' own work scales (each worker's seconds per sequence), start-up excluded
        r["work_scaling"] = single["sequence_s"] / r["sequence_s"] if r["threads_per_worker"] == 1 else None
        # what start-up, loading, the tail and exit cost, with the drift of the rendering's own speed
        # between runs (the VM's, not the backend's) divided out
        r["efficiency_per_work_scaling"] = None if r["efficiency"] is None else r["efficiency"] / r["work_scaling"]


def median_efficiencies(results: list[dict]) -> dict[str, float]:
    """Median efficiency over rounds per N-worker configuration ("local xN", "ray xN")."""
    by: dict[str, list[float]] = {}
    for r in results:
        if r["efficiency"] is not None and r["workers"] > 1:
            by.setdefault(f"{r['backend']} x{r['workers']}", []).append(r["efficiency"])
    return {k: median(v) for k, v in by.items()}


def print_rows(results: list[dict]) -> None:
    print("\nround  backend  workers  threads  wall s  fixed s  frames/h  efficiency  work scaling  efficiency / work "
          "scaling  speed-up vs 1 worker on all cores  efficiency / best ceiling")
    for r in results:
        eff = "" if r["efficiency"] is None else f"{r['efficiency']:.2f}"
        work = "" if r["work_scaling"] is None else f"{r['work_scaling']:.2f}"
        per_work = "" if r["efficiency_per_work_scaling"] is None else f"{r['efficiency_per_work_scaling']:.2f}"
        speed = r["speedup_over_one_all_core_worker"]
        print(f"{r['round'] + 1:5d}  {r['backend']:7s} {r['workers']:7d} {str(r['threads_per_worker'] or 'all'):>8s} "
              f"{r['wall_s']:7.1f} {r['fixed_s']:8.1f} {r['frames_per_hour']:9.0f} {eff:>10s} {work:>13s} {per_work:>24s} "
              f"{'' if speed is None else f'{speed:8.2f}':>8s}"
              + ("" if r["efficiency"] is None else f" {r['efficiency_over_ceiling']:25.2f}"))


if __name__ == "__main__":
    sys.exit(main())
