"""Contact sheet of ICT's gaze: rest, looking to the subject's left, right, up and down (columns), with
ICT's eyeLook shapes alone (top row: the lids move, the eyes do not) and with the eyeballs turned by
``augment.rig.eye_rotation`` (bottom row), studio template, a close-up of the eyes.

    PYTHONPATH=. nice -n 10 python3 benchmarks/render/gaze_sheet.py [--out docs/gaze_sheet.png] [--size 160] [--spp 16]

It also measures where the turned ball cuts through the lids (``gaze_sheet.json``): per look of the
left eye, on a frontal 200 x 140 px close-up, the eyeball pixels (sclera, iris) of the turned render
where the lids-only render, with the same lids, shows skin, as a share of the eye opening.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CUT_LOOKS = ({"eyeLookOut_L": 1.0}, {"eyeLookIn_L": 1.0}, {"eyeLookUp_L": 1.0}, {"eyeLookDown_L": 1.0},
             {"eyeLookOut_L": 0.5}, {"eyeLookIn_L": 0.5}, {"eyeLookOut_L": 0.7, "eyeLookUp_L": 0.7},
             {"eyeLookIn_L": 0.7, "eyeLookDown_L": 0.7})
LOOKS = ({}, {"eyeLookOut_L": 1.0, "eyeLookIn_R": 1.0}, {"eyeLookIn_L": 1.0, "eyeLookOut_R": 1.0},
         {"eyeLookUp_L": 1.0, "eyeLookUp_R": 1.0}, {"eyeLookDown_L": 1.0, "eyeLookDown_R": 1.0})
"""Full looks (weight 1): the largest turn a take asks for."""


def _meshes(rig, looks) -> tuple[np.ndarray, np.ndarray]:
    """((T, V, 3) lids only, (T, V, 3) eyes turned) of the mean face for one weight dict per frame."""
    from augment.rig.eye_rotation import turn_eyes

    w = np.zeros((len(looks), rig.n_expressions), np.float32)
    for t, look in enumerate(looks):
        for name, value in look.items():
            w[t, rig.expression_index(name)] = value
    lids = rig.evaluate(None, w)
    return lids, turn_eyes(rig, lids, w, "sheet")[0]


def lid_cuts(rig) -> list[dict]:
    """Per ``CUT_LOOKS`` entry: eyeball pixels over the lids-only render's skin, and the eye opening."""
    from augment.run.scene_build import scene_renderer
    from augment.scene.model import Camera, Light, Scene

    lm = rig.canonical[rig.landmarks].astype(np.float64)
    eye = lm[42:48].mean(axis=0) - lm.mean(axis=0)
    cam = Camera.orbit(0.12, 0.0, 3.0, tuple(float(x) for x in eye), width=200, height=140, fov_deg=22.0)
    r = scene_renderer(rig, Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=1),
                       rng=np.random.default_rng(4))
    out = []
    for look, a, b in zip(CUT_LOOKS, *_meshes(rig, CUT_LOOKS)):
        ball = [np.isin(r.render_frame(m, rgb=False)["cam0"]["seg"], (3, 4)) for m in (a, b)]  # sclera, iris
        cut = int((ball[1] & ~ball[0]).sum())
        out.append({"look": look, "cut_px": cut, "opening_px": int(ball[0].sum()),
                    "cut_share": round(cut / max(int(ball[0].sum()), 1), 4)})
    return out


def main() -> None:
    import json

    from PIL import Image

    from augment.io.paths import atomic_path
    from augment.run.scene_build import scene_renderer
    from augment.rig.ict import ict_rig
    from augment.scene.model import Camera
    from augment.scene.templates import load_scene

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--out", default=str(HERE.parents[1] / "docs" / "gaze_sheet.png"))
    ap.add_argument("--size", type=int, default=160)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--json", default=str(HERE / "gaze_sheet.json"))
    args = ap.parse_args()
    rig = ict_rig(args.ict)
    lm = rig.canonical[rig.landmarks].astype(np.float64)
    eyes = lm[36:48].mean(axis=0) - lm.mean(axis=0)  # the face centre is the world origin
    cam = Camera.orbit(0.25, 0.0, 3.0, tuple(float(x) for x in eyes), width=args.size, height=args.size // 2,
                       fov_deg=26.0)
    scene = dataclasses.replace(load_scene("studio"), cameras=(cam,), spp=args.spp)
    lids, turned = _meshes(rig, LOOKS)
    r = scene_renderer(rig, scene, rng=np.random.default_rng(4))
    rows = [np.concatenate([r.render_frame(m)["cam0"]["rgb8"] for m in meshes], axis=1) for meshes in (lids, turned)]
    with atomic_path(args.out) as tmp:
        Image.fromarray(np.concatenate(rows, axis=0)).save(tmp, format="PNG")
    cuts = lid_cuts(rig)
    with atomic_path(args.json) as tmp:
        Path(tmp).write_text(json.dumps({"lid_cuts": cuts}, indent=1) + "\n")
    for c in cuts:
        print(c)


if __name__ == "__main__":
    main()
