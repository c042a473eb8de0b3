"""Render cost of what a scene carries, side by side in one run: seconds per frame at 256^2 / 64 spp
(full pipeline: upload, path tracing, labels, compositing; median of 3 frames after a warm-up), the
scene build (drawing and fitting included) and the worker's peak resident memory, for each
configuration of ``frame_cost_child.CONFIGS`` (bare, body, glasses, everything) on this tree and,
with ``--before TREE``, the bare scene of another source tree (e.g. ``git worktree add /tmp/before
<commit>``), which is then the baseline of every ratio; otherwise the baseline is this tree's bare scene.

    PYTHONPATH=. python3 benchmarks/render/frame_cost.py [--before /tmp/before] [--configs bare body] \
        [--rigs builtin ict] [--yaw 20]

Each configuration runs in its own child process (``frame_cost_child.py``; peak RSS is the child's
``ru_maxrss``), in turn, so run it on quiet cores: the ratios are only as steady as the machine.
Hair has its own interleaved benchmark, ``hair_cost.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
CHILD = HERE / "frame_cost_child.py"
CONFIGS = ("bare", "body", "glasses", "everything")


def run(tree: Path, rig: str, ict: str, config: str, yaw: float) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "AUGMENT_HDRI_DIR": str(REPO.parent / "shared" / "hdri")}
    out = subprocess.run([sys.executable, str(CHILD), rig, ict, config, str(yaw)], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def measure(args: argparse.Namespace) -> list[dict]:
    rows = []
    for rig in args.rigs:
        runs = [("before", run(Path(args.before), rig, args.ict, "bare", args.yaw))] if args.before else []
        runs += [(c, run(REPO, rig, args.ict, c, args.yaw)) for c in args.configs]
        base = runs[0][1]
        rows += [{"rig": rig, "config": name, **res, "time_ratio": res["frame_s"] / base["frame_s"],
                  "memory_ratio": res["peak_rss_mb"] / base["peak_rss_mb"]} for name, res in runs]
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", help="source tree whose bare scene is the baseline")
    ap.add_argument("--configs", nargs="+", choices=CONFIGS, default=list(CONFIGS))
    ap.add_argument("--rigs", nargs="+", choices=["builtin", "ict"], default=["builtin", "ict"])
    ap.add_argument("--yaw", type=float, default=20.0, help="head yaw in degrees")
    ap.add_argument("--ict", default=str(REPO.parent / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--out", default=str(HERE / "frame_cost.json"))
    args = ap.parse_args()
    rows = measure(args)
    from augment.io.paths import atomic_path

    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps({"size": 256, "spp": 64, "yaw_deg": args.yaw, "before": args.before, "rows": rows},
                                  indent=1))
    print(f"{'rig':<8} {'config':<11} {'s/frame':>8} {'ratio':>6} {'build s':>8} {'peak MB':>8} {'ratio':>6}")
    for r in rows:
        print(f"{r['rig']:<8} {r['config']:<11} {r['frame_s']:>8.2f} {r['time_ratio']:>6.2f} {r['build_s']:>8.1f} "
              f"{r['peak_rss_mb']:>8.0f} {r['memory_ratio']:>6.2f}")


if __name__ == "__main__":
    main()
