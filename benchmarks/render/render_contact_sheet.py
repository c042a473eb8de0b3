"""Contact sheet of rendered frames: ICT and the built-in head, real Live Link frames, every template.

Row 1: ICT under each template as written; row 2: ICT under a randomized version (seeded);
row 3: the built-in head under each template. Columns are templates; frames are taken from the
real 'apfel' take (speech). Labels overlaid on row 2: visible landmarks green, hidden red.

    python benchmarks/render/render_contact_sheet.py [--out docs/contact_sheet.png] [--size 192] [--spp 32]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np


def _dots(img: np.ndarray, uv: np.ndarray, visible: np.ndarray) -> np.ndarray:
    out = img.copy()
    for (x, y), v in zip(np.round(uv - 0.5).astype(int), visible):
        if 0 <= x < img.shape[1] and 0 <= y < img.shape[0]:
            out[max(0, y - 1):y + 1, max(0, x - 1):x + 1] = (40, 230, 60) if v else (230, 40, 40)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[2] / "docs" / "contact_sheet.png"))
    ap.add_argument("--size", type=int, default=192)
    ap.add_argument("--spp", type=int, default=32)
    ap.add_argument("--take", default=str(Path(__file__).resolve().parents[3] / "shared" / "performances"
                                          / "livelinkface-alexdjulin" / "apfel.csv"))
    args = ap.parse_args()
    from augment.io.files import write_png
    from augment.perf.livelink import import_take
    from augment.run.scene_build import scene_renderer
    from augment.rig.builtin import builtin_rig
    from augment.rig.ict import ict_rig
    from augment.scene.randomize import randomize_scene
    from augment.scene.templates import load_scene, template_names

    names = [n for n in ("studio", "office", "outdoor", "overcast", "night", "hdri") if n in template_names()]
    rows = []
    for rig, randomized in ((ict_rig(), False), (ict_rig(), True), (builtin_rig(), False)):
        take = import_take(args.take, rig, 30.0)
        frames = np.linspace(30, len(take.times) - 30, len(names)).astype(int)
        tiles = []
        for col, (name, f) in enumerate(zip(names, frames)):
            sc = load_scene(name)
            if randomized:
                sc = randomize_scene(sc, np.random.default_rng(100 + col))
            cams = tuple(dataclasses.replace(c, width=args.size, height=args.size) for c in sc.cameras[:1])
            sc = dataclasses.replace(sc, cameras=cams, spp=args.spp)
            view = scene_renderer(rig, sc).render_frame(rig.evaluate(None, take.weights[f]), frame_index=int(f))
            v = next(iter(view.values()))
            tile = v["rgb8"]
            if randomized:
                tile = _dots(tile, v["landmarks_2d"], v["landmarks_visible"])
            tiles.append(tile)
            print(f"{rig.name:8s} {name:9s} frame {f:4d} visible landmarks {int(v['landmarks_visible'].sum())}")
        rows.append(np.concatenate(tiles, axis=1))
    write_png(args.out, np.concatenate(rows, axis=0))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
