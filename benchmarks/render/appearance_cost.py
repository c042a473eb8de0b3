"""Render cost of the appearance work, side by side in one run: seconds per frame at 256^2 / 64 spp
(full pipeline: upload, path tracing, labels, compositing; median of 3 frames after a warm-up), the
scene build (appearance drawing included) and the worker's peak resident memory, for a source tree
given as ``--before`` (e.g. ``git archive <commit> | tar -x -C /tmp/before``) and this tree.

    PYTHONPATH=. python3 benchmarks/render/appearance_cost.py --before /tmp/augment-before

Each tree runs in its own child process (peak RSS is the child's ``ru_maxrss``); both rigs, the
studio template randomised from a fixed seed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHILD = r"""
import dataclasses, json, resource, sys, time, numpy as np
from augment.render import mitsuba as R
from augment.rig.builtin import builtin_rig
from augment.rig.ict import ict_rig
from augment.scene.randomize import randomize_scene
from augment.scene.templates import load_scene
rig = builtin_rig() if sys.argv[1] == "builtin" else ict_rig(sys.argv[2])
sc = randomize_scene(load_scene("studio"), np.random.default_rng(4))
sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=256, height=256),), spp=64)
t0 = time.perf_counter()
r = R.build_renderer(rig, sc, rng=np.random.default_rng(4))
build = time.perf_counter() - t0
r.render_frame(rig.canonical, frame_index=0)
times = []
for f in range(1, 4):
    t0 = time.perf_counter()
    r.render_frame(rig.canonical, frame_index=f)
    times.append(time.perf_counter() - t0)
print(json.dumps({"build_s": build, "frame_s": float(np.median(times)),
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run(tree: str, rig: str, ict: str) -> dict:
    env = {**os.environ, "PYTHONPATH": tree, "AUGMENT_HDRI_DIR": str(HERE.parents[2] / "shared" / "hdri")}
    out = subprocess.run([sys.executable, "-c", CHILD, rig, ict], env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="source tree of the baseline")
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--out", default=str(HERE / "appearance_cost.json"))
    args = ap.parse_args()
    rows = []
    for rig in ("builtin", "ict"):
        before, after = run(args.before, rig, args.ict), run(str(HERE.parents[1]), rig, args.ict)
        rows.append({"rig": rig, "before": before, "after": after,
                     "time_ratio": after["frame_s"] / before["frame_s"],
                     "memory_ratio": after["peak_rss_mb"] / before["peak_rss_mb"]})
    from augment.io.paths import atomic_path

    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps({"size": 256, "spp": 64, "rows": rows}, indent=1))
    print(f"{'rig':<8} {'s/frame before':>14} {'after':>7} {'ratio':>6} {'build s before':>14} {'after':>6} "
          f"{'peak MB before':>14} {'after':>7} {'ratio':>6}")
    for r in rows:
        b, a = r["before"], r["after"]
        print(f"{r['rig']:<8} {b['frame_s']:>14.2f} {a['frame_s']:>7.2f} {r['time_ratio']:>6.2f} {b['build_s']:>14.1f} "
              f"{a['build_s']:>6.1f} {b['peak_rss_mb']:>14.0f} {a['peak_rss_mb']:>7.0f} {r['memory_ratio']:>6.2f}")


if __name__ == "__main__":
    main()
