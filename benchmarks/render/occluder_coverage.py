"""How much of the face a prop in front of it hides: share of the 68 points and of the face's pixels.

    PYTHONPATH=. python3 benchmarks/render/occluder_coverage.py [--draws 48] [--rigs builtin,ict]
        [--row 0.25,0.6/0,0 --row 0.05,0.25/0,0 --row 0.05,0.25/0,0.7]

For each row, a distance range and an offset range (``scene.ranges.accessories.occluder_distance``
and ``occluder_offset``), and each draw: one prop from
``make_occluder`` (kind uniform over ``OCCLUDER_KINDS``, face point uniform, as the scene sampler draws
them) in front of the rig's neutral head, camera at 0.6 m, yaw uniform in [-30, 30] degrees, 128 px,
label pass only. Reports, per range, the mean and the quartiles of the share of landmarks whose
``occluded_by`` is the occluder (fixed-vertex points) and of face pixels covered by class 18, and the
share of draws that hide more than half of the points. The same seeds serve every row, so the rows
differ only in the placement. Writes ``benchmarks/render/occluder_coverage.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.io.paths import atomic_path  # noqa: E402
from augment.run.scene_build import scene_renderer  # noqa: E402
from augment.render.visibility import OCCLUDER  # noqa: E402
from augment.scene.assets.headfit import HeadFit  # noqa: E402
from augment.scene.assets.occluders import OCCLUDER_CLASS, OCCLUDER_KINDS, make_occluder  # noqa: E402
from augment.scene.model import Camera, Light, Scene  # noqa: E402


def coverage(rig, fit: HeadFit, seed: int, fraction: tuple[float, float], offset: tuple[float, float], size: int
             ) -> tuple[float, float]:
    """(share of points hidden by the prop, share of the bare face's pixels under it) of one draw."""
    rng = np.random.default_rng([seed, 7])
    cam = Camera.orbit(0.6, float(rng.uniform(-30.0, 30.0)), 5.0, width=size, height=size, fov_deg=30.0)
    kind = OCCLUDER_KINDS[int(rng.integers(len(OCCLUDER_KINDS)))]
    prop = make_occluder(fit, np.array(cam.position), rng, kind, (0.6, 0.45, 0.35), fraction, offset)
    views = []
    for atts in ((), (prop,)):
        scene = Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=1, seed=0, attachments=atts)
        views.append(scene_renderer(rig, scene).render_frame(rig.canonical, None, rgb=False)["cam0"])
    bare, worn = views
    face = (bare["seg"] > 0) & (bare["seg"] != 19) & (bare["seg"] != 20)  # head pixels, no body
    points = float(np.mean(worn["landmarks_occluded_by_fixed"] == OCCLUDER))
    pixels = float(np.mean(worn["seg"][face] == OCCLUDER_CLASS)) if face.any() else 0.0
    return points, pixels


def summary(values: np.ndarray) -> dict[str, float]:
    q = np.quantile(values, [0.25, 0.5, 0.75])
    return {"mean": float(values.mean()), "q25": float(q[0]), "median": float(q[1]), "q75": float(q[2]),
            "over_half": float(np.mean(values > 0.5))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=48)
    ap.add_argument("--rigs", default="builtin,ict")
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--row", action="append", default=None, help="distance low,high/offset low,high (repeatable)")
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "render" / "occluder_coverage.json")
    args = ap.parse_args()
    rows = args.row or ["0.25,0.6/0,0", "0.05,0.25/0,0", "0.05,0.25/0,0.7"]
    ranges = [tuple(tuple(float(x) for x in half.split(",")) for half in r.split("/")) for r in rows]
    from augment.rig.resolve import resolve_rig

    result = {"draws": args.draws, "size": args.size, "rows": []}
    for name in args.rigs.split(","):
        rig = resolve_rig(name)
        fit = HeadFit.of(rig, rig.canonical)
        for fraction, offset in ranges:
            got = np.array([coverage(rig, fit, s, fraction, offset, args.size) for s in range(args.draws)])
            row = {"rig": name, "distance": list(fraction), "offset": list(offset), "points": summary(got[:, 0]),
                   "pixels": summary(got[:, 1])}
            result["rows"].append(row)
            print(f"{name:8s} {fraction} {offset}: points hidden mean {row['points']['mean']:.3f} (median "
                  f"{row['points']['median']:.3f}, > half {row['points']['over_half']:.2f}); face pixels covered "
                  f"mean {row['pixels']['mean']:.3f} (median {row['pixels']['median']:.3f})", flush=True)
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
