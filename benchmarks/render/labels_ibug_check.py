"""How far each rig's frontal 68 points sit from the mean near-frontal 300-W annotation, in IOD.

    PYTHONPATH=. nice -n 10 python3 benchmarks/render/labels_ibug_check.py [--rigs builtin,ict] [--worst 12]

Real shapes: the near-frontal faces of ../shared/real-faces/helen_train (nose tip within 4 % IOD of
the outer-eye-corner midline, eyes level within 5 degrees). Every shape, real or rendered, is put in
one frame by a similarity transform: origin at the midpoint of the outer eye corners 36 and 45, x
along 36 → 45, unit = that distance (IOD). The rigs are label-pass renders, frontal, 5 degrees above
(as a face camera usually is), 128 px. Prints, per rig and set, the points furthest from the real
mean (dx: + towards the image's right, dy: + down), and the mean per group. Prints only: statistics
of the research-only photographs are not written to files.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from augment.run.scene_build import scene_renderer
from augment.scene.model import Camera, Light, Scene

REAL = Path(__file__).resolve().parents[3] / "shared" / "real-faces" / "helen_train"
GROUPS = {"jaw side 0-3,13-16": [0, 1, 2, 3, 13, 14, 15, 16], "jaw low 4-12": list(range(4, 13)),
          "brows 17-26": list(range(17, 27)), "nose 27-35": list(range(27, 36)), "eyes 36-47": list(range(36, 48)),
          "mouth 48-67": list(range(48, 68))}


def normalise(p: np.ndarray) -> np.ndarray:
    """(68, 2) points in the eye-corner frame (unit IOD)."""
    a, b = p[36], p[45]
    d = b - a
    iod = float(np.hypot(*d))
    c, s = d / iod
    rot = np.array([[c, s], [-s, c]])
    return (p - (a + b) / 2) @ rot.T / iod


def real_mean() -> tuple[np.ndarray, int]:
    shapes = []
    for f in sorted(REAL.glob("*.pts")):
        text = f.read_text()
        body = text[text.index("{") + 1:text.index("}")].split()
        pts = np.array(body, dtype=np.float64).reshape(-1, 2)
        if pts.shape != (68, 2):
            continue
        n = normalise(pts)
        tilt = np.degrees(np.arctan2(*(pts[45] - pts[36])[::-1]))
        if abs(n[30, 0]) < 0.04 and abs(tilt) < 5:
            shapes.append(n)
    return np.mean(shapes, axis=0), len(shapes)


def rig_shapes(name: str) -> dict[str, np.ndarray]:
    if name == "builtin":
        from augment.rig.builtin import builtin_rig

        rig = builtin_rig()
    else:
        from augment.rig.ict import ict_rig

        rig = ict_rig(REAL.parents[1] / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz")
    cam = Camera.orbit(0.6, 0.0, 5.0, width=128, height=128, fov_deg=30.0)
    view = scene_renderer(rig, Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=1)).render_frame(
        rig.canonical, rgb=False)["cam0"]
    return {"landmarks_2d": normalise(view["landmarks_2d"].astype(np.float64)),
            "landmarks_2d_fixed": normalise(view["landmarks_2d_fixed"].astype(np.float64))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", default="builtin,ict")
    ap.add_argument("--worst", type=int, default=12)
    args = ap.parse_args()
    mean, n = real_mean()
    print(f"{n} near-frontal real shapes")
    for name in args.rigs.split(","):
        for key, shape in rig_shapes(name).items():
            d = shape - mean
            err = np.hypot(d[:, 0], d[:, 1])
            print(f"\n{name} {key}: mean {err.mean():.3f} IOD; " +
                  "; ".join(f"{g} {err[idx].mean():.3f}" for g, idx in GROUPS.items()))
            for i in np.argsort(-err)[:args.worst]:
                print(f"  {i:2d}  |d| {err[i]:.3f}  dx {d[i, 0]:+.3f}  dy {d[i, 1]:+.3f}")


if __name__ == "__main__":
    main()
