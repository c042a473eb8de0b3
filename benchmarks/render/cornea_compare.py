"""The two cornea models side by side on an ICT eye close-up under the studio template.

    PYTHONPATH=. python3 benchmarks/render/cornea_compare.py --png /tmp/cornea_compare.png

``render.mitsuba.CORNEA``: ``iris_coat`` (the clear disc left out, the iris carries the cornea's
specular layer) against ``dielectric`` (a refracting disc in front of the iris). Per model, on the
iris pixels (class 4) of a 200 px render at 16 spp: mean luminance, the brightest pixel over the
median (the catchlight), the per-pixel noise (RMS difference of two seeds over sqrt 2) relative to
the mean, and seconds per frame.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--png", default="")
    ap.add_argument("--out", default=str(HERE / "cornea_compare.json"))
    args = ap.parse_args()
    from augment.io.files import write_png
    from augment.io.paths import atomic_path
    from augment.render import mitsuba as R
    from augment.run.scene_build import scene_renderer
    from augment.render.materials import LUMA
    from augment.rig.ict import ict_rig
    from augment.scene.model import Camera
    from augment.scene.templates import load_scene

    rig = ict_rig(args.ict)
    lm = rig.canonical[rig.landmarks].astype(np.float64)
    eye = lm[36:42].mean(axis=0) - lm.mean(axis=0)
    cam = Camera.orbit(0.08, 0.0, 3.0, tuple(float(x) for x in eye), width=200, height=200, fov_deg=14.0)
    sc = dataclasses.replace(load_scene("studio"), cameras=(cam,), spp=16, denoise=False)
    rows, tiles = [], []
    for model in ("iris_coat", "dielectric"):
        R.CORNEA = model
        views, secs = [], []
        for seed in (1, 2):
            r = scene_renderer(rig, dataclasses.replace(sc, seed=seed), rng=np.random.default_rng(0))
            t0 = time.perf_counter()
            views.append(r.render_frame(rig.canonical)["cam0"])
            secs.append(time.perf_counter() - t0)
        iris = views[0]["seg"] == 4
        a, b = (v["rgb"][..., :3] @ LUMA for v in views)
        rows.append({"cornea": model, "iris_mean": float(a[iris].mean()),
                     "catchlight_over_median": float(a[iris].max() / np.median(a[iris])),
                     "relative_noise": float(np.sqrt(((a - b)[iris] ** 2).mean() / 2) / a[iris].mean()),
                     "s_per_frame": float(min(secs))})
        tiles.append(views[0]["rgb8"][..., :3])
        r = rows[-1]
        print(f"{model:<11} iris mean {r['iris_mean']:.4f}  max/median {r['catchlight_over_median']:.1f}  "
              f"noise/mean {r['relative_noise']:.2f}  {r['s_per_frame']:.1f} s/frame", flush=True)
    if args.png:
        write_png(Path(args.png), np.concatenate(tiles, 1).astype(np.uint8))
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps({"size": 200, "spp": 16, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
