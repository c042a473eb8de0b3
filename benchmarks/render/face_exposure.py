"""How bright faces come out: the median 8-bit sRGB luma of the face's skin pixels per frame, by scene
template, in rendered datasets, against the same figure on real photographs.

    PYTHONPATH=. python3 benchmarks/render/face_exposure.py --dataset datasets_out/sim2real[=LABEL] ... \
        [--real ../shared/real-faces] [--every 3] [--out benchmarks/render/face_exposure.json]

Rendered frames: the pixels of segmentation class ``skin`` (at least 50), every ``--every``-th frame of
every sequence. Real photographs (HELEN and AFW, every 5th): the pixels inside the polygon of jaw points
2-14 and the nose bridge point 29 (cheeks, nose and mouth; no hair or background). Luma is
0.2126 R' + 0.7152 G' + 0.0722 B' of the 8-bit values. Per template: frames, median, 10th and 90th
percentiles of the per-frame medians, the mean share of skin pixels with a channel at 254 or more, and
the share of frames with more than 20 % of the skin clipped. Only these aggregates are written.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from matplotlib.path import Path as PolyPath
from PIL import Image

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.io.paths import atomic_path  # noqa: E402

LUMA = np.array([0.2126, 0.7152, 0.0722])
MIN_PIXELS = 50


def _summary(medians: list[float], clipped: list[float]) -> dict:
    m, c = np.asarray(medians), np.asarray(clipped)
    out = {"frames": int(len(m)), "median": round(float(np.median(m)), 1),
           "p10": round(float(np.percentile(m, 10)), 1), "p90": round(float(np.percentile(m, 90)), 1)}
    if len(c):
        out |= {"clipped_share": round(float(c.mean()), 4), "frames_over_20pc_clipped": round(float((c > 0.2).mean()), 3)}
    return out


def dataset_rows(root: Path, every: int) -> dict[str, dict]:
    by: dict[str, tuple[list, list]] = defaultdict(lambda: ([], []))
    for seq in sorted(root.glob("seq_*")):
        meta = seq / "meta.json"
        if not meta.is_file():
            continue
        template = json.loads(meta.read_text())["scene"]["template"]
        for f in sorted((seq / "cam0").glob("rgb_*.png"))[::every]:
            rgb = np.asarray(Image.open(f).convert("RGB"), np.float64)
            skin = np.asarray(Image.open(f.with_name(f.name.replace("rgb_", "seg_")))) == 1
            if skin.sum() < MIN_PIXELS:
                continue
            px = rgb[skin]
            for key in (template, "all"):
                by[key][0].append(float(np.median(px @ LUMA)))
                by[key][1].append(float((px.max(axis=1) >= 254).mean()))
    return {k: _summary(*v) for k, v in sorted(by.items())}


def real_row(folder: Path) -> dict:
    medians = []
    for pts_file in sorted(folder.glob("*/*.pts"))[::5]:
        pts = np.loadtxt(pts_file, skiprows=3, comments="}") - 1.0
        img = np.asarray(Image.open(pts_file.with_suffix(".jpg")).convert("RGB"), np.float64)
        h, w = img.shape[:2]
        ys, xs = np.mgrid[0:h, 0:w]
        inside = PolyPath(np.concatenate([pts[2:15], pts[[29]]])).contains_points(
            np.c_[xs.ravel(), ys.ravel()]).reshape(h, w)
        medians.append(float(np.median(img[inside] @ LUMA)))
    return _summary(medians, [])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dataset", action="append", default=[], help="dataset folder, optionally =LABEL (repeatable)")
    p.add_argument("--real", default=str(REPO.parent / "shared" / "real-faces"))
    p.add_argument("--every", type=int, default=3)
    p.add_argument("--out", default=str(REPO / "benchmarks" / "render" / "face_exposure.json"))
    args = p.parse_args()
    result = {"command": " ".join(sys.argv), "real": real_row(Path(args.real)), "datasets": {}}
    print(f"real photographs: {result['real']}")
    for spec in args.dataset:
        path, _, label = spec.partition("=")
        rows = dataset_rows(Path(path), args.every)
        result["datasets"][label or Path(path).name] = rows
        print(f"\n{label or path}")
        for template, r in rows.items():
            print(f"  {template:9s} {r}")
    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
