"""Eye close-ups of both rigs under the studio template: one row per rig, one tile per drawn iris class.

    PYTHONPATH=. python3 docs/make_eyes_sheet.py --out docs/eyes_sheet.png
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

CLASSES = ("brown", "hazel", "blue", "green")


def _tile(rig, material, size: int, spp: int) -> np.ndarray:
    from augment.run.scene_build import scene_renderer
    from augment.scene.model import Camera
    from augment.scene.templates import load_scene

    lm = rig.canonical[rig.landmarks].astype(np.float64)
    eye = lm[36:42].mean(axis=0) - lm.mean(axis=0)  # the subject's right eye
    cam = Camera.orbit(0.1, 0.0, 3.0, tuple(float(x) for x in eye), width=size, height=size * 3 // 4, fov_deg=16.0)
    sc = dataclasses.replace(load_scene("studio"), cameras=(cam,), spp=spp, material=material, seed=5)
    return scene_renderer(rig, sc, rng=np.random.default_rng(5)).render_frame(rig.canonical)["cam0"]["rgb8"][..., :3]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--ict", default=str(Path(__file__).resolve().parents[2] / "shared" / "ict-facekit"
                                         / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--size", type=int, default=160)
    ap.add_argument("--spp", type=int, default=64)
    args = ap.parse_args()
    from augment.io.files import write_png
    from augment.rig.builtin import builtin_rig
    from augment.rig.ict import ict_rig
    from augment.scene.assets.eyes import IRIS_POPULATION
    from augment.scene.model import Material

    rows = []
    for rig in (builtin_rig(), ict_rig(args.ict)):
        tiles = []
        for name in CLASSES:
            _, outer, inner = IRIS_POPULATION[name]
            tiles.append(_tile(rig, Material(iris_color=outer, iris_collarette=inner), args.size, args.spp))
        rows.append(np.concatenate(tiles, 1))
    write_png(Path(args.out), np.concatenate(rows, 0).astype(np.uint8))


if __name__ == "__main__":
    main()
