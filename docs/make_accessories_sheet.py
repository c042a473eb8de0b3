"""Contact sheet of the accessories on both rigs: one row per rig, one column per item.

    PYTHONPATH=. python3 docs/make_accessories_sheet.py [--out docs/accessories_sheet.png] [--size 128] [--spp 32]

Columns: clear rectangular glasses, round sunglasses, aviators, a cap, a beanie, a face mask (jaw
half open), a hand, a microphone (placed as the default ranges place props). The studio template, 20 degrees of yaw, fixed seeds.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from augment.io.files import write_png
from augment.run.scene_build import scene_renderer
from augment.rig.builtin import builtin_rig
from augment.rig.ict import ict_rig
from augment.scene.assets.accessories import AccessoryRanges
from augment.scene.assets.glasses import make_glasses
from augment.scene.assets.headfit import HeadFit
from augment.scene.assets.occluders import make_occluder
from augment.scene.assets.wearables import make_headwear, make_mask
from augment.scene.model import Camera
from augment.scene.templates import load_scene

HERE = Path(__file__).resolve().parent


def _items(fit: HeadFit, cam: Camera) -> list[tuple]:
    g = np.random.default_rng
    at = np.array(cam.position)
    defaults = AccessoryRanges()
    placement = (defaults.occluder_distance, defaults.occluder_offset)  # where the default ranges put props
    return [make_glasses(fit, g(1), "rectangular", False), make_glasses(fit, g(2), "round", True),
            make_glasses(fit, g(3), "aviator", False), (make_headwear(fit, g(4), "cap"),),
            (make_headwear(fit, g(5), "beanie"),), (make_mask(fit, g(6)),),
            (make_occluder(fit, at, g(7), "hand", (0.5, 0.33, 0.26), *placement),),
            (make_occluder(fit, at, g(8), "microphone", (0.5, 0.33, 0.26), *placement),)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE / "accessories_sheet.png"))
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=32)
    ap.add_argument("--ict", default=str(HERE.parents[1] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    args = ap.parse_args()
    rows = []
    for rig in (builtin_rig(), ict_rig(args.ict)):
        fit = HeadFit.of(rig, rig.canonical)
        base = load_scene("studio")
        cam = Camera.orbit(0.55, 20.0, 5.0, width=args.size, height=args.size, fov_deg=28.0)
        w = np.zeros(len(rig.expression_names))
        w[rig.expression_names.index("jawOpen")] = 0.5
        tiles = []
        for k, atts in enumerate(_items(fit, cam)):
            scene = dataclasses.replace(base, cameras=(cam,), spp=args.spp, attachments=tuple(atts))
            verts = rig.evaluate(None, w) if k == 5 else rig.canonical
            tiles.append(scene_renderer(rig, scene).render_frame(verts, frame_index=0)["cam0"]["rgb8"])
        rows.append(np.concatenate(tiles, axis=1))
    write_png(args.out, np.concatenate(rows, axis=0))


if __name__ == "__main__":
    main()
