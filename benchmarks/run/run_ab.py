"""A/B wall time of `augment run` between two code trees (e.g. a git worktree of an earlier commit),
interleaved round by round so that the VM's drift hits both alike. Prints a table and writes JSON.

    git worktree add /tmp/base HEAD~1
    python benchmarks/run/run_ab.py --base /tmp/base [--recipe recipes/quickstart.yaml] [--workers 2] \
        [--rounds 3] [--backend local|ray] [--ray-address auto] [--json benchmarks/run/run_ab.json]

Each round runs: this tree with one local worker on one thread (the single-worker baseline), this tree
with ``--workers`` workers of one thread on ``--backend``, and the base tree the same. Efficiency = one worker's wall /
(workers × wall), as in ``run_scaling.py``; "this / base" is the ratio of the two multi-worker walls.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.io.paths import atomic_path  # noqa: E402


def wall_s(tree: Path, recipe: str, workers: int, backend: str = "local", ray_address: str | None = None) -> float:
    """Seconds of one `augment run` of ``recipe`` (relative to ``tree``) with the code of ``tree``."""
    with tempfile.TemporaryDirectory(prefix="run_ab_") as out:
        cmd = [sys.executable, "-m", "augment.cli", "run", str(tree / recipe), "--out", out, "--workers", str(workers),
               "--threads", "1", "--backend", backend, "--no-progress"]
        if ray_address:  # a running Ray instance (``ray start --head``), joined instead of started
            cmd += ["--ray-address", ray_address]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tree, env=dict(os.environ, PYTHONPATH=str(tree)))
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} (in {tree}) failed:\n{proc.stdout}\n{proc.stderr}")
    return wall


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--base", required=True, help="the other code tree (a git worktree)")
    p.add_argument("--recipe", default="recipes/quickstart.yaml", help="recipe path inside both trees")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--backend", choices=("local", "ray"), default="local", help="backend of the multi-worker runs")
    p.add_argument("--ray-address", default=None, help="with --backend ray: join this running instance")
    p.add_argument("--json", default=str(REPO / "benchmarks" / "run" / "run_ab.json"))
    args = p.parse_args()
    base = Path(args.base).resolve()
    rows = []
    for r in range(args.rounds):
        one = wall_s(REPO, args.recipe, 1)
        this, other = (wall_s(tree, args.recipe, args.workers, args.backend, args.ray_address) for tree in (REPO, base))
        rows.append({"round": r + 1, "one_worker_s": one, "this_s": this, "base_s": other,
                     "this_efficiency": one / (args.workers * this), "base_efficiency": one / (args.workers * other),
                     "this_over_base": this / other})
        x = rows[-1]
        print(f"round {x['round']}: 1 worker {one:.1f} s | this {this:.1f} s (efficiency {x['this_efficiency']:.3f}) | "
              f"base {other:.1f} s ({x['base_efficiency']:.3f}) | this / base {x['this_over_base']:.3f}", flush=True)
    res = {"recipe": args.recipe, "workers": args.workers, "backend": args.backend, "ray_address": args.ray_address,
           "base": str(base), "rounds": rows,
           **{f"median_{k}": median(r[k] for r in rows) for k in ("this_efficiency", "base_efficiency", "this_over_base")}}
    print(f"median: efficiency this {res['median_this_efficiency']:.3f}, base {res['median_base_efficiency']:.3f}; "
          f"this / base {res['median_this_over_base']:.3f}")
    with atomic_path(Path(args.json)) as tmp:
        tmp.write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
