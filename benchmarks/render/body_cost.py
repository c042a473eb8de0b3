"""Render cost of the body below the head, side by side in one run: seconds per frame at 256^2 /
64 spp (full pipeline: upload, path tracing, labels, compositing; median of 3 frames after a warm-up,
the head yawed 20 degrees so the neck's vertices move), the scene build (the body drawn included)
and the worker's peak resident memory, without and with the body (``scene.ranges.body``).

    PYTHONPATH=. python3 benchmarks/render/body_cost.py

Each configuration runs in its own child process (peak RSS is the child's ``ru_maxrss``); both rigs,
the studio template randomised from a fixed seed, the same garment draw for every run.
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
from augment.render.labels import euler_to_matrix, rigid_transform
from augment.rig.builtin import builtin_rig
from augment.rig.ict import ict_rig
from augment.scene.assets.body import dress_scene
from augment.scene.assets.garments import BodyRanges
from augment.scene.randomize import randomize_scene
from augment.scene.templates import load_scene
rig = builtin_rig() if sys.argv[1] == "builtin" else ict_rig(sys.argv[2])
sc = randomize_scene(load_scene("studio"), np.random.default_rng(4))
sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=256, height=256),), spp=64)
t0 = time.perf_counter()
if sys.argv[3] == "on":
    sc, _ = dress_scene(sc, rig, rig.canonical, BodyRanges(), np.random.default_rng(7))
r = R.build_renderer(rig, sc, rng=np.random.default_rng(4))
build = time.perf_counter() - t0
pose = rigid_transform(euler_to_matrix(20.0, 0.0, 0.0), None)
r.render_frame(rig.canonical, pose, frame_index=0)
times = []
for f in range(1, 4):
    t0 = time.perf_counter()
    r.render_frame(rig.canonical, pose, frame_index=f)
    times.append(time.perf_counter() - t0)
print(json.dumps({"build_s": build, "frame_s": float(np.median(times)),
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run(rig: str, ict: str, body: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(HERE.parents[1])}
    out = subprocess.run([sys.executable, "-c", CHILD, rig, ict, body], env=env, check=True, capture_output=True,
                         text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--out", default=str(HERE / "body_cost.json"))
    args = ap.parse_args()
    rows = []
    for rig in ("builtin", "ict"):
        before, after = run(rig, args.ict, "off"), run(rig, args.ict, "on")
        rows.append({"rig": rig, "without": before, "with": after, "time_ratio": after["frame_s"] / before["frame_s"],
                     "memory_ratio": after["peak_rss_mb"] / before["peak_rss_mb"]})
    from augment.io.paths import atomic_path

    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps({"size": 256, "spp": 64, "rows": rows}, indent=1))
    print(f"{'rig':<8} {'s/frame without':>15} {'with':>6} {'ratio':>6} {'build s without':>15} {'with':>6} "
          f"{'peak MB without':>15} {'with':>6} {'ratio':>6}")
    for r in rows:
        b, a = r["without"], r["with"]
        print(f"{r['rig']:<8} {b['frame_s']:>15.2f} {a['frame_s']:>6.2f} {r['time_ratio']:>6.2f} {b['build_s']:>15.1f} "
              f"{a['build_s']:>6.1f} {b['peak_rss_mb']:>15.0f} {a['peak_rss_mb']:>6.0f} {r['memory_ratio']:>6.2f}")


if __name__ == "__main__":
    main()
