"""Noise of the path tracer's samplers at equal spp: RMSE against a converged render, and time.

ICT with a real Live Link frame under the studio template, one camera. The reference is the mean
of renders at ``--ref-spp`` with the independent sampler (another seed), so it is unbiased for both.

    python benchmarks/render/render_sampler.py [--size 128] [--spp 4 16 64] [--ref-spp 1024]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def render(rig, verts, sc, sampler: str, spp: int, seed: int) -> tuple[np.ndarray, float]:
    from augment.run.scene_build import scene_renderer

    scene = dataclasses.replace(sc, sampler=sampler, spp=spp, seed=seed)
    renderer = scene_renderer(rig, scene, rng=np.random.default_rng(0))  # same materials every time
    renderer.render_frame(verts)  # compile
    t0 = time.perf_counter()
    rgb = renderer.render_frame(verts, frame_index=1)["cam0"]["rgb"]
    return rgb.astype(np.float64), time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, nargs="+", default=[4, 16, 64])
    ap.add_argument("--ref-spp", type=int, default=1024)
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "render" / "render_sampler.json")
    args = ap.parse_args()
    from augment.io.paths import atomic_path
    from augment.perf.livelink import import_take
    from augment.rig.ict import ict_rig
    from augment.scene.templates import load_scene

    rig = ict_rig(None)
    take = import_take(REPO.parent / "shared" / "performances" / "livelinkface-alexdjulin" / "apfel.csv", rig, 30.0)
    verts = rig.evaluate(None, take.weights[int(np.argmax(take.weights[:, take.names.index("jawOpen")]))])
    sc = load_scene("studio")
    sc = dataclasses.replace(sc, denoise=False, cameras=(dataclasses.replace(sc.cameras[0], width=args.size,
                                                                             height=args.size),))
    ref, _ = render(rig, verts, sc, "independent", args.ref_spp, seed=999)
    rows = []
    for spp in args.spp:
        for sampler in ("independent", "multijitter"):
            errs, secs = [], []
            for seed in (1, 2):
                rgb, sec = render(rig, verts, sc, sampler, spp, seed)
                errs.append(float(np.sqrt(((rgb - ref) ** 2).mean())))
                secs.append(sec)
            rows.append({"spp": spp, "sampler": sampler, "rmse": float(np.mean(errs)), "frame_s": float(np.mean(secs))})
            print(f"{spp:5d} spp {sampler:12s} RMSE {rows[-1]['rmse']:.5f}  {rows[-1]['frame_s']:.2f} s/frame", flush=True)
    for spp in args.spp:
        ind, mj = (next(r for r in rows if r["spp"] == spp and r["sampler"] == s) for s in ("independent", "multijitter"))
        print(f"{spp:5d} spp: multijitter / independent RMSE = {mj['rmse'] / ind['rmse']:.2f}, "
              f"time = {mj['frame_s'] / ind['frame_s']:.2f}")
    with atomic_path(args.json) as tmp:
        tmp.write_text(json.dumps({"size": args.size, "ref_spp": args.ref_spp, "scene": "studio", "rig": "ict",
                                   "rows": rows, "date": time.strftime("%Y-%m-%d")}, indent=2) + "\n")


if __name__ == "__main__":
    main()
