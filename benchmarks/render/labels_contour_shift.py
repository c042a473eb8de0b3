"""How far the 2D-convention landmarks move from the fixed-vertex ones, per landmark group and yaw bin.

    PYTHONPATH=. python3 benchmarks/render/labels_contour_shift.py [--rigs builtin,ict]
        [--out benchmarks/render/labels_contour_shift.json]

Label-pass renders (no RGB) of the neutral face, 128 px, camera 0.6 m away at yaw 0..75 degrees to
both sides and pitch -10, 0, +10. The shift |landmarks_2d - landmarks_2d_fixed| is divided by the
IOD in pixels (the 3D outer-eye-corner distance times fx / z of the face centre), so it reads as
300-W's normalised error. Groups: the jaw side turned away from the camera (far), the side turned
towards it (near); upper jaw = points 0-3 / 13-16, lower jaw = 4-7 / 9-12. Prints a table and
writes the JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from augment.run.scene_build import scene_renderer
from augment.scene.model import Camera, Light, Scene

YAWS = (0, 15, 30, 45, 60, 75)
PITCHES = (-10.0, 0.0, 10.0)
GROUPS = {"far upper jaw": (range(0, 4), range(13, 17)), "far lower jaw": (range(4, 8), range(9, 13)),
          "near upper jaw": (range(13, 17), range(0, 4)), "near lower jaw": (range(9, 13), range(4, 8))}


def _rig(name: str):
    if name == "builtin":
        from augment.rig.builtin import builtin_rig

        return builtin_rig()
    from augment.rig.ict import ict_rig

    return ict_rig(Path(__file__).resolve().parents[3] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz")


def shifts(rig, yaw: float, pitch: float) -> dict[str, float]:
    """Mean shift per group (in IOD) for one camera; 'far' is the side away from a positive yaw."""
    cam = Camera.orbit(0.6, yaw, pitch, width=128, height=128, fov_deg=30.0)
    view = scene_renderer(rig, Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=1)).render_frame(
        rig.canonical, rgb=False)["cam0"]
    d = np.linalg.norm(view["landmarks_2d"] - view["landmarks_2d_fixed"], axis=1)
    iod_px = float(view["iod"]) * view["K"][0, 0] / float(view["landmarks_3d_camera"][:, 2].mean())
    side = 0 if yaw >= 0 else 1
    return {g: float(d[list(idx[side])].mean() / iod_px) for g, idx in GROUPS.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", default="builtin,ict")
    ap.add_argument("--out", default=str(Path(__file__).resolve().with_suffix(".json")))
    args = ap.parse_args()
    table: dict[str, dict[str, dict[str, float]]] = {}
    for name in args.rigs.split(","):
        rig = _rig(name)
        table[name] = {}
        for yaw in YAWS:
            runs = [shifts(rig, s * yaw, p) for s in ((1, -1) if yaw else (1,)) for p in PITCHES]
            table[name][str(yaw)] = {g: round(float(np.mean([r[g] for r in runs])), 4) for g in GROUPS}
        print(f"\n{name}: mean |landmarks_2d - landmarks_2d_fixed| / IOD, {len(PITCHES)} pitches x both sides")
        print("yaw  " + "  ".join(f"{g:>14s}" for g in GROUPS))
        for yaw, row in table[name].items():
            print(f"{yaw:>3s}  " + "  ".join(f"{row[g]:14.3f}" for g in GROUPS))
    Path(args.out).write_text(json.dumps({"what": __doc__.split("\n\n")[1], "table": table}, indent=1) + "\n")


if __name__ == "__main__":
    main()
