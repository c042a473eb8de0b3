"""Before/after contact sheet of two realism.py labels: the same frames, one row per label.

    PYTHONPATH=. python3 docs/make_realism_sheet.py before photo_skin_office --out docs/realism_sheet.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

FRAMES = ("builtin_studio_s0_y+00", "builtin_office_s0_y+16", "builtin_outdoor_s0_y-42", "builtin_night_s0_y+34",
          "ict_studio_s0_y+00", "ict_office_s0_y+16", "ict_outdoor_s0_y-42", "ict_hdri_s1_y-50")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("labels", nargs="+")
    ap.add_argument("--frames-dir", default="/tmp/augment-realism")
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", type=int, default=112)
    args = ap.parse_args()
    from augment.io.files import read_image, write_png

    rows = []
    for label in args.labels:
        tiles = []
        for name in FRAMES:
            img = read_image(Path(args.frames_dir) / label / f"{name}.png")[0][..., :3]
            idx = (np.arange(args.size) * img.shape[0] / args.size).astype(int)
            tiles.append(img[idx][:, idx])
        rows.append(np.concatenate(tiles, 1))
    write_png(Path(args.out), np.concatenate(rows, 0).astype(np.uint8))


if __name__ == "__main__":
    main()
