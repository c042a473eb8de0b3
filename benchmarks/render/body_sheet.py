"""Contact sheet of the body below the head (docs/body_sheet.png) and a framing check over every template.

    PYTHONPATH=. python3 benchmarks/render/body_sheet.py            # the sheet: both rigs, 4 templates, yaw 0 / 30
    PYTHONPATH=. python3 benchmarks/render/body_sheet.py --check    # every template at its camera range ends

The check renders labels only (64 px) with each template camera moved to the ends of the default
``scene.ranges`` (distance x1.25 and fov x1.2, pitch +15 and -12 degrees, yaw +-35) and reports, per
template and rig, the share of the image's bottom row that is body (classes 19, 20) in its middle
third, where a cut-off bust would show backdrop.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from augment.run.scene_build import scene_renderer
from augment.render.labels import euler_to_matrix, rigid_transform
from augment.rig.builtin import builtin_rig
from augment.rig.ict import ict_rig
from augment.scene.assets.body import dress_scene
from augment.scene.assets.garments import BodyRanges
from augment.scene.model import Camera
from augment.scene.randomize import randomize_scene
from augment.scene.templates import load_scene, template_names

HERE = Path(__file__).resolve().parent
SHEET_TEMPLATES = ("studio", "office", "outdoor", "overcast")


def _rigs(ict: str) -> dict:
    return {"builtin": builtin_rig(), "ict": ict_rig(ict)}


def sheet(ict: str, out: Path, size: int = 128) -> None:
    from augment.io.files import write_png

    rows = []
    for rig in _rigs(ict).values():
        tiles = []
        for i, template in enumerate(SHEET_TEMPLATES):
            rng = np.random.default_rng(10 + i)
            sc = randomize_scene(load_scene(template), rng)
            sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=size, height=size),),
                                     spp=16, denoise=False)
            sc, _ = dress_scene(sc, rig, rig.canonical, BodyRanges(), np.random.default_rng(20 + i))
            r = scene_renderer(rig, sc, rng=np.random.default_rng(30 + i))
            for yaw in (0.0, 30.0):
                pose = rigid_transform(euler_to_matrix(yaw, 0.0, 0.0), None)
                tiles.append(r.render_frame(rig.canonical, pose)[sc.cameras[0].name]["rgb8"][..., :3])
        rows.append(np.concatenate(tiles, axis=1))
    write_png(out, np.concatenate(rows, axis=0))


def check(ict: str, size: int = 64) -> None:
    print(f"{'template':<10} {'rig':<8} " + " ".join(f"{c:>14}" for c in ("far,up+15", "far,down-12", "far,yaw+35")))
    for name, rig in _rigs(ict).items():
        for template in template_names():
            base = load_scene(template)
            sc, _ = dress_scene(base, rig, rig.canonical, BodyRanges(), np.random.default_rng(1))
            shares = []
            for dpitch, dyaw in ((15.0, 0.0), (-12.0, 0.0), (0.0, 35.0)):
                c = base.cameras[0]
                d = np.subtract(c.position, c.target)
                dist = float(np.linalg.norm(d))
                yaw0 = float(np.degrees(np.arctan2(d[0], d[2])))
                pitch0 = float(np.degrees(np.arcsin(d[1] / dist)))
                cam = Camera.orbit(dist * 1.25, yaw0 + dyaw, pitch0 + dpitch, c.target, width=size, height=size,
                                   fov_deg=c.fov_deg * 1.2, name=c.name)
                r = scene_renderer(rig, dataclasses.replace(sc, cameras=(cam,), spp=1))
                seg = r.render_frame(rig.canonical, rgb=False)[cam.name]["seg"]
                shares.append(float(np.isin(seg[-1, size // 3: 2 * size // 3], (19, 20)).mean()))
            print(f"{template:<10} {name:<8} " + " ".join(f"{s:>14.2f}" for s in shares))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--out", default=str(HERE.parents[1] / "docs" / "body_sheet.png"))
    ap.add_argument("--check", action="store_true", help="the framing check instead of the sheet")
    args = ap.parse_args()
    if args.check:
        check(args.ict)
    else:
        sheet(args.ict, Path(args.out))


if __name__ == "__main__":
    main()
