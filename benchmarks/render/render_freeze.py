"""How much of a bare ``mi.render`` is Python-side tracing, and why ``dr.freeze`` cannot remove it here.

    python benchmarks/render/render_freeze.py [--size 256] [--spp 16]

ICT, studio template. Times ``mi.render`` of an unchanged scene plainly and as a frozen function
(``dr.freeze`` records the kernels once and replays them without tracing), then uploads a new frame's
vertices (Mitsuba rebuilds its Embree scene) and renders both ways again with the same seed: a
correct replay would match the plain render.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--spp", type=int, default=16)
    args = ap.parse_args()
    from augment.render.variant import choose_variant

    choose_variant()
    from augment.perf.livelink import import_take
    from augment.render import mitsuba as R
    from augment.run.scene_build import scene_renderer
    from augment.rig.ict import ict_rig
    from augment.scene.templates import load_scene

    mi, dr = R.mi, R.dr
    rig = ict_rig(None)
    take = import_take(Path(__file__).resolve().parents[3] / "shared/performances/livelinkface-alexdjulin/apfel.csv", rig, 30.0)
    sc = load_scene("studio")
    sc = dataclasses.replace(sc, spp=args.spp, denoise=False,
                             cameras=tuple(dataclasses.replace(c, width=args.size, height=args.size) for c in sc.cameras))
    renderer = scene_renderer(rig, sc)
    renderer.render_frame(rig.evaluate(None, take.weights[100]), frame_index=0)
    scene = renderer.mi_scene

    def plain(seed: int) -> np.ndarray:
        return np.array(mi.render(scene, sensor=0, spp=args.spp, seed=dr.opaque(mi.UInt32, seed)))

    @dr.freeze
    def frozen_render(scene, seed):
        return mi.render(scene, sensor=0, spp=args.spp, seed=seed)

    def frozen(seed: int) -> np.ndarray:
        return np.array(frozen_render(scene, mi.UInt32(seed)))

    times = {}
    for name, fn in (("plain", plain), ("frozen", frozen)):
        fn(1)  # compile / record
        t = []
        for k in range(5):
            t0 = time.perf_counter()
            fn(k + 2)
            t.append(time.perf_counter() - t0)
        times[name] = float(np.median(t))
    same = np.abs(plain(9) - frozen(9)).max()
    renderer._upload(renderer.world_vertices(rig.evaluate(None, take.weights[300]), None))
    a, b = plain(9), frozen(9)
    print(f"{args.size}² / {args.spp} spp, unchanged scene: plain {times['plain']:.3f} s, frozen {times['frozen']:.3f} s "
          f"(tracing ≈ {times['plain'] - times['frozen']:.3f} s a render); frozen vs plain max |Δ| {same:.2g}")
    print(f"after a vertex upload: frozen replay NaN pixels {int(np.isnan(b).sum())}, max |Δ| to plain "
          f"{np.nanmax(np.abs(a - b)):.3g} (recordings {frozen_render.n_recordings})")


if __name__ == "__main__":
    main()
