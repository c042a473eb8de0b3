"""Render cost of hair geometry, side by side in one run: seconds per frame at 256^2 / 64 spp (full
frame: upload, path tracing, labels, compositing; median of the timed frames after a warm-up), the
scene build (hair growing included) and the worker's peak resident memory, without hair and with
each listed style, on both rigs (the studio template randomised from a fixed seed).

    PYTHONPATH=. nice -n 10 python3 benchmarks/render/hair_cost.py [--styles short,long,beard] [--frames 2]

Each configuration runs in its own child process (peak RSS is the child's ``ru_maxrss``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
STYLES = {
    "none": None,
    "short": {"family": "short", "length_m": 0.05},
    "long": {"family": "long", "length_m": 0.25, "fringe": 0.3},
    "beard": {"family": "short", "length_m": 0.04, "facial": "beard", "facial_length_m": 0.01},
}
CHILD = r"""
import dataclasses, json, resource, sys, time, numpy as np
from augment.render import mitsuba as R
from augment.rig.builtin import builtin_rig
from augment.rig.ict import ict_rig
from augment.scene.model import HairStyle
from augment.scene.randomize import randomize_scene
from augment.scene.templates import load_scene
rig = builtin_rig() if sys.argv[1] == "builtin" else ict_rig(sys.argv[2])
style = json.loads(sys.argv[3])
frames = int(sys.argv[4])
sc = randomize_scene(load_scene("studio"), np.random.default_rng(4))
sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=256, height=256),), spp=64,
                         hair=None if style is None else HairStyle(**style))
t0 = time.perf_counter()
r = R.build_renderer(rig, sc, rng=np.random.default_rng(4))
build = time.perf_counter() - t0
r.render_frame(rig.canonical, frame_index=0)
times, uploads = [], []
for f in range(1, frames + 1):
    t0 = time.perf_counter()
    r.render_frame(rig.canonical, frame_index=f)
    times.append(time.perf_counter() - t0)
    uploads.append(r.timings["upload"])
print(json.dumps({"build_s": build, "frame_s": float(np.median(times)), "upload_s": float(np.median(uploads)),
                  "strands": sum(len(i) for _, _, i in r.hair),
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run(rig: str, ict: str, style: dict | None, frames: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(HERE.parents[1]), "AUGMENT_HDRI_DIR": str(HERE.parents[2] / "shared" / "hdri")}
    out = subprocess.run([sys.executable, "-c", CHILD, rig, ict, json.dumps(style), str(frames)], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--rigs", default="builtin,ict")
    ap.add_argument("--styles", default="short,long,beard")
    ap.add_argument("--frames", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "hair_cost.json"))
    args = ap.parse_args()
    rows = []
    for rig in args.rigs.split(","):
        base = run(rig, args.ict, None, args.frames)
        for name in args.styles.split(","):
            after = run(rig, args.ict, STYLES[name], args.frames)
            rows.append({"rig": rig, "style": name, "before": base, "after": after,
                         "time_ratio": after["frame_s"] / base["frame_s"],
                         "memory_ratio": after["peak_rss_mb"] / base["peak_rss_mb"]})
            print(json.dumps(rows[-1]), flush=True)
    from augment.io.paths import atomic_path

    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps({"size": 256, "spp": 64, "rows": rows}, indent=1))
    print(f"{'rig':<8} {'style':<6} {'strands':>7} {'s/frame none':>12} {'hair':>6} {'ratio':>6} {'upload s':>8} "
          f"{'build s none':>12} {'hair':>5} {'peak MB none':>12} {'hair':>5} {'ratio':>6}")
    for r in rows:
        b, a = r["before"], r["after"]
        print(f"{r['rig']:<8} {r['style']:<6} {a['strands']:>7} {b['frame_s']:>12.2f} {a['frame_s']:>6.2f} "
              f"{r['time_ratio']:>6.2f} {a['upload_s']:>8.3f} {b['build_s']:>12.1f} {a['build_s']:>5.1f} "
              f"{b['peak_rss_mb']:>12.0f} {a['peak_rss_mb']:>5.0f} {r['memory_ratio']:>6.2f}")


if __name__ == "__main__":
    main()
