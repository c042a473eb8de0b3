"""Render cost of hair geometry: seconds per frame at 256^2 / 64 spp (full frame: upload, path
tracing, labels, compositing), the scene build (hair growing included) and the worker's peak resident
memory, with each listed style against a bare head, on both rigs (the studio template randomised from
a fixed seed). ``--mix N`` adds N styles drawn from the default ``scene.ranges.hair`` (the default
style mix; its mean ratio is the figure the default probability is set by).

    PYTHONPATH=. nice -n 10 python3 benchmarks/render/hair_cost.py [--styles short,long,beard,mix3] [--mix 6] [--frames 2]

Each style runs in its own child process, which times hair and bare frames alternately (the same
renderer settings and load, so the ratio holds on a shared machine); the bare renderer is built after
the hair peak RSS is read. The bare peak RSS comes from a child of its own. Besides the wall-clock
ratio, the CPU-time ratio (the process's user + system seconds per frame, all render threads) is
reported: it holds better when other jobs come and go on the shared cores during a frame.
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
    "short": {"family": "short", "length_m": 0.05},
    "long": {"family": "long", "length_m": 0.25, "fringe": 0.3},
    "beard": {"family": "short", "length_m": 0.04, "facial": "beard", "facial_length_m": 0.01},
}
CHILD = r"""
import dataclasses, json, resource, sys, time, numpy as np
from augment.render import mitsuba as R
from augment.run.scene_build import scene_renderer
from augment.rig.builtin import builtin_rig
from augment.rig.ict import ict_rig
from augment.scene.model import HairStyle
from augment.scene.randomize import randomize_scene
from augment.scene.templates import load_scene
rig = builtin_rig() if sys.argv[1] == "builtin" else ict_rig(sys.argv[2])
style = json.loads(sys.argv[3])
frames = int(sys.argv[4])
sc = randomize_scene(load_scene("studio"), np.random.default_rng(4))
sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=256, height=256),), spp=64)
def build(st):
    t0 = time.perf_counter()
    r = scene_renderer(rig, dataclasses.replace(sc, hair=None if st is None else HairStyle(**st)),
                       rng=np.random.default_rng(4))
    r.render_frame(rig.canonical, frame_index=0)
    return r, time.perf_counter() - t0
def frame(r, f):
    t0, c0 = time.perf_counter(), time.process_time()
    r.render_frame(rig.canonical, frame_index=f)
    return time.perf_counter() - t0, r.timings["upload"], time.process_time() - c0
hair, build_s = build(style)
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
out = {"build_s": build_s, "strands": sum(len(i) for _, _, i in hair.hair), "peak_rss_mb": rss}
if style is not None:
    bare = build(None)[0]
    t = [[frame(r, f) for r in (hair, bare)] for f in range(1, frames + 1)]
    out.update(frame_s=float(np.median([a[0][0] for a in t])), bare_frame_s=float(np.median([a[1][0] for a in t])),
               upload_s=float(np.median([a[0][1] for a in t])),
               time_ratio=float(np.median([a[0][0] / a[1][0] for a in t])),
               cpu_ratio=float(np.median([a[0][2] / a[1][2] for a in t])))
print(json.dumps(out))
"""


def mix_styles(n: int, seed: int = 7) -> dict[str, dict]:
    """``n`` styles drawn from the default hair ranges (probability 1), named mix0..mix<n-1>."""
    import dataclasses

    import numpy as np

    from augment.scene.assets.hair_style import HairRanges, sample_hair_style

    ranges = HairRanges(probability=1.0)
    rng = np.random.default_rng(seed)
    return {f"mix{i}": dataclasses.asdict(sample_hair_style(rng, ranges)) for i in range(n)}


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
    ap.add_argument("--mix", type=int, default=0)
    ap.add_argument("--frames", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "hair_cost.json"))
    args = ap.parse_args()
    drawn = mix_styles(max(args.mix, 16))  # mixK in --styles names the K-th drawn style
    styles = {k: STYLES.get(k) or drawn[k] for k in args.styles.split(",") if k} | {
        k: drawn[k] for k in list(drawn)[:args.mix]}
    rows = []
    for rig in args.rigs.split(","):
        base = run(rig, args.ict, None, args.frames)
        for name, style in styles.items():
            after = run(rig, args.ict, style, args.frames)
            rows.append({"rig": rig, "style": name, "hair": style, "before": base, "after": after,
                         "time_ratio": after["time_ratio"], "cpu_ratio": after["cpu_ratio"],
                         "memory_ratio": after["peak_rss_mb"] / base["peak_rss_mb"]})
            print(json.dumps(rows[-1]), flush=True)
    from augment.io.paths import atomic_path

    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps({"size": 256, "spp": 64, "rows": rows}, indent=1))
    print(f"{'rig':<8} {'style':<6} {'family':<7} {'facial':<9} {'strands':>7} {'s/frame bare':>12} {'hair':>6} "
          f"{'ratio':>6} {'cpu':>5} {'upload s':>8} {'build s bare':>12} {'hair':>5} {'peak MB bare':>12} {'hair':>5} "
          f"{'ratio':>6}")
    for r in rows:
        b, a = r["before"], r["after"]
        print(f"{r['rig']:<8} {r['style']:<6} {r['hair']['family']:<7} {r['hair'].get('facial', 'none'):<9} "
              f"{a['strands']:>7} {a['bare_frame_s']:>12.2f} {a['frame_s']:>6.2f} {r['time_ratio']:>6.2f} {r['cpu_ratio']:>5.2f} "
              f"{a['upload_s']:>8.3f} {b['build_s']:>12.1f} {a['build_s']:>5.1f} {b['peak_rss_mb']:>12.0f} "
              f"{a['peak_rss_mb']:>5.0f} {r['memory_ratio']:>6.2f}")
    for rig in args.rigs.split(","):
        for key in ("time_ratio", "cpu_ratio"):
            mix = [r[key] for r in rows if r["rig"] == rig and r["style"].startswith("mix")]
            if mix:
                print(f"{rig}: mean {key} over the {len(mix)} drawn styles {sum(mix) / len(mix):.2f}")


if __name__ == "__main__":
    main()
