"""Contact sheet of ICT's gaze: rest, looking to the subject's left, right, up and down (columns), with
ICT's eyeLook shapes alone (top row: the lids move, the eyes do not) and with the eyeballs turned by
``augment.rig.eye_rotation`` (bottom row), studio template, a close-up of the eyes.

    PYTHONPATH=. nice -n 10 python3 benchmarks/render/gaze_sheet.py [--out docs/gaze_sheet.png] [--size 160] [--spp 16]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
LOOKS = ({}, {"eyeLookOut_L": 1.0, "eyeLookIn_R": 1.0}, {"eyeLookIn_L": 1.0, "eyeLookOut_R": 1.0},
         {"eyeLookUp_L": 1.0, "eyeLookUp_R": 1.0}, {"eyeLookDown_L": 1.0, "eyeLookDown_R": 1.0})
"""Full looks (weight 1): the largest turn a take asks for."""


def main() -> None:
    from PIL import Image

    from augment.io.paths import atomic_path
    from augment.render import mitsuba as R
    from augment.rig.eye_rotation import turn_eyes
    from augment.rig.ict import ict_rig
    from augment.scene.model import Camera
    from augment.scene.templates import load_scene

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--out", default=str(HERE.parents[1] / "docs" / "gaze_sheet.png"))
    ap.add_argument("--size", type=int, default=160)
    ap.add_argument("--spp", type=int, default=16)
    args = ap.parse_args()
    rig = ict_rig(args.ict)
    lm = rig.canonical[rig.landmarks].astype(np.float64)
    eyes = lm[36:48].mean(axis=0) - lm.mean(axis=0)  # the face centre is the world origin
    cam = Camera.orbit(0.25, 0.0, 3.0, tuple(float(x) for x in eyes), width=args.size, height=args.size // 2,
                       fov_deg=26.0)
    scene = dataclasses.replace(load_scene("studio"), cameras=(cam,), spp=args.spp)
    w = np.zeros((len(LOOKS), rig.n_expressions), np.float32)
    for t, look in enumerate(LOOKS):
        for name, value in look.items():
            w[t, rig.expression_index(name)] = value
    lids = rig.evaluate(None, w)
    turned, _ = turn_eyes(rig, lids, w, "sheet")
    r = R.build_renderer(rig, scene, rng=np.random.default_rng(4))
    rows = [np.concatenate([r.render_frame(m)["cam0"]["rgb8"] for m in meshes], axis=1) for meshes in (lids, turned)]
    with atomic_path(args.out) as tmp:
        Image.fromarray(np.concatenate(rows, axis=0)).save(tmp, format="PNG")


if __name__ == "__main__":
    main()
