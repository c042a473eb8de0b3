"""Render cost of accessories, side by side in one run: seconds per frame at 256^2 / 64 spp (full
pipeline: upload, path tracing, labels, compositing; median of 3 frames after a warm-up), the scene
build (accessory fitting included) and the worker's peak resident memory, for the same randomised
studio scene bare (what every frame was before accessories), with clear glasses, and with
everything at once (sunglasses, a cap, a face mask and a prop).

    PYTHONPATH=. python3 benchmarks/render/accessories_cost.py

Each configuration runs in its own child process (peak RSS is the child's ``ru_maxrss``); both rigs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
CONFIGS = {"bare": "AccessoryRanges.none()",
           "glasses": "AccessoryRanges(glasses=1.0, sunglasses=0.0, headwear=0.0, face_mask=0.0, occluder=0.0)",
           "everything": "AccessoryRanges(glasses=1.0, sunglasses=1.0, headwear=1.0, face_mask=1.0, occluder=1.0, "
                         "headwear_kinds=('cap',), occluder_kinds=('phone',))"}
CHILD = r"""
import dataclasses, json, resource, sys, time, numpy as np
from augment.render import mitsuba as R
from augment.rig.builtin import builtin_rig
from augment.rig.ict import ict_rig
from augment.scene.assets.accessories import AccessoryRanges, sample_accessories
from augment.scene.randomize import randomize_scene
from augment.scene.templates import load_scene
rig = builtin_rig() if sys.argv[1] == "builtin" else ict_rig(sys.argv[2])
sc = randomize_scene(load_scene("studio"), np.random.default_rng(4))
sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=256, height=256),), spp=64)
t0 = time.perf_counter()
atts, what = sample_accessories(rig, rig.canonical, np.array(sc.cameras[0].position), sc.material.skin_tone,
                                eval(sys.argv[3]), np.random.default_rng(4))
r = R.build_renderer(rig, dataclasses.replace(sc, attachments=atts),
                     rng=np.random.default_rng(4))
build = time.perf_counter() - t0
r.render_frame(rig.canonical, frame_index=0)
times = []
for f in range(1, 4):
    t0 = time.perf_counter()
    r.render_frame(rig.canonical, frame_index=f)
    times.append(time.perf_counter() - t0)
print(json.dumps({"build_s": build, "frame_s": float(np.median(times)), "worn": what,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run(rig: str, ict: str, config: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(HERE.parents[1])}
    out = subprocess.run([sys.executable, "-c", CHILD, rig, ict, CONFIGS[config]], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--rigs", nargs="+", default=["builtin", "ict"])
    ap.add_argument("--out", default=str(HERE / "accessories_cost.json"))
    args = ap.parse_args()
    rows = []
    for rig in args.rigs:
        res = {c: run(rig, args.ict, c) for c in CONFIGS}
        for c in CONFIGS:
            rows.append({"rig": rig, "config": c, **res[c], "time_ratio": res[c]["frame_s"] / res["bare"]["frame_s"],
                         "memory_ratio": res[c]["peak_rss_mb"] / res["bare"]["peak_rss_mb"]})
    from augment.io.paths import atomic_path

    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps({"size": 256, "spp": 64, "rows": rows}, indent=1))
    print(f"{'rig':<8} {'config':<11} {'s/frame':>8} {'ratio':>6} {'build s':>8} {'peak MB':>8} {'ratio':>6}")
    for r in rows:
        print(f"{r['rig']:<8} {r['config']:<11} {r['frame_s']:>8.2f} {r['time_ratio']:>6.2f} {r['build_s']:>8.1f} "
              f"{r['peak_rss_mb']:>8.0f} {r['memory_ratio']:>6.2f}")


if __name__ == "__main__":
    main()
