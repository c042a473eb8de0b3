"""Contact sheet of hair styles: bald, short + beard, long, curly, medium + stubble (columns) on the
built-in head and ICT (rows), studio template randomised from a fixed seed.

    PYTHONPATH=. nice -n 10 python3 benchmarks/render/hair_sheet.py [--out docs/hair_sheet.png] [--size 128] [--spp 16]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
COLUMNS = (None, {"family": "short", "length_m": 0.05, "facial": "beard", "facial_length_m": 0.01, "seed": 1},
           {"family": "long", "length_m": 0.25, "fringe": 0.3, "eumelanin": 0.4, "pheomelanin": 0.3, "seed": 2},
           {"family": "curly", "length_m": 0.12, "curl_radius_m": 0.006, "curl_period_m": 0.025, "eumelanin": 6.0,
            "seed": 3},
           {"family": "medium", "length_m": 0.1, "facial": "stubble", "facial_length_m": 0.0015, "eumelanin": 3.0,
            "seed": 4})


def main() -> None:
    from PIL import Image

    from augment.io.paths import atomic_path
    from augment.run.scene_build import scene_renderer
    from augment.rig.builtin import builtin_rig
    from augment.rig.ict import ict_rig
    from augment.scene.model import HairStyle
    from augment.scene.randomize import randomize_scene
    from augment.scene.templates import load_scene

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--out", default=str(HERE.parents[1] / "docs" / "hair_sheet.png"))
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=16)
    args = ap.parse_args()
    sc = randomize_scene(load_scene("studio"), np.random.default_rng(4))
    sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=args.size, height=args.size),),
                             spp=args.spp)
    rows = []
    for rig in (builtin_rig(), ict_rig(args.ict)):
        tiles = []
        for style in COLUMNS:
            scene = dataclasses.replace(sc, hair=None if style is None else HairStyle(**style))
            r = scene_renderer(rig, scene, rng=np.random.default_rng(4))
            tiles.append(r.render_frame(rig.canonical)["cam0"]["rgb8"])
        rows.append(np.concatenate(tiles, axis=1))
    with atomic_path(args.out) as tmp:
        Image.fromarray(np.concatenate(rows, axis=0)).save(tmp, format="PNG")


if __name__ == "__main__":
    main()
