"""How far the brow (iBUG 17-26) and inner-lip (60-67) landmarks lie from the visible brows and lips.

    PYTHONPATH=. nice -n 10 python3 benchmarks/render/labels_brow_lips_check.py [--rigs builtin,ict] [--size 192]
        [--out benchmarks/render/labels_brow_lips.json]

Label-pass renders (no RGB) at 0.6 m, 5 degrees above, frontal and 30 degrees yaw, of the neutral
identity with eyebrow strands (``HairStyle(family="none")``, 350 strands a brow, class 13), in five
expressions: neutral (mouth closed), jawOpen 0.07 (barely open), jawOpen 0.5, brows raised (inner
and outer up) and brows lowered (browDown). Measured per visible point, in pixels, for both the
2D-convention labels ``landmarks_2d`` and the fixed vertices ``landmarks_2d_fixed``
(``render.structures``):

- brow: vertical distance to the brow's centre line (the middle of the strand-brow run in the point's
  pixel column; what ``landmarks_2d`` snaps to, so 0 there by construction); ``brow_signed`` the
  same, positive where the point lies below the line; ``brow_centroid`` to a second definition, the
  mean row of the brow pixels in the point's column and the two beside it;
- inner lip where the mouth is open (mouth pixels in the point's column between the outer lips 51
  and 57): distance to the nearest pixel edge between lips and mouth;
- inner lip where it is closed: distance between the upper and lower inner lip points 61/67, 62/66,
  63/65 (annotators put both on the seam). A corner (60, 64) beyond the opening is not measured.

The ICT rig comes from ../shared/ict-facekit.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from augment.io.paths import atomic_path
from augment.run.scene_build import scene_renderer
from augment.render.structures import BROW, brow_centre_rows, lip_edge_points, opening_columns
from augment.scene.model import Camera, HairStyle, Light, Scene

ICT = Path(__file__).resolve().parents[3] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"
BROWS, INNER = list(range(17, 27)), list(range(60, 68))
PAIRS = ((61, 67), (62, 66), (63, 65))
EXPRESSIONS = {"neutral": {}, "jaw0.07": {"jawOpen": 0.07}, "jaw0.5": {"jawOpen": 0.5},
               "brows_up": {n: 1.0 for n in ("browInnerUp_L", "browInnerUp_R", "browOuterUp_L", "browOuterUp_R")},
               "brows_down": {"browDown_L": 1.0, "browDown_R": 1.0}}
BROWS_ON = HairStyle(family="none", brow_strands=350, facial="none", seed=0)


def load(name: str):
    if name == "builtin":
        from augment.rig.builtin import builtin_rig

        return builtin_rig()
    from augment.rig.ict import ict_rig

    return ict_rig(ICT)


def measure(view: dict, key: str) -> dict[str, list[float]]:
    """Per group, the distances (px) of the visible points of ``view[key]`` to their structure."""
    uv, seen, seg = view[key], view["landmarks_visible"], view["seg"]
    iod = float(np.linalg.norm(view["landmarks_2d_fixed"][36] - view["landmarks_2d_fixed"][45]))
    centre = brow_centre_rows(seg, uv[BROWS], 0.2 * iod)
    brow = [float(v - c) for v, c, s in zip(uv[BROWS, 1], centre, seen[BROWS]) if s and np.isfinite(c)]
    out = {"brow": [abs(x) for x in brow], "brow_signed": brow,
           "brow_centroid": [abs(x) for x, s in zip(brow_centroid_offsets(seg, uv[BROWS], 0.2 * iod), seen[BROWS])
                             if s and np.isfinite(x)]}
    edge = lip_edge_points(seg)
    open_at = opening_columns(seg, uv)
    on_edge = [i for i in range(8) if seen[INNER[i]] and open_at[i] and len(edge)]
    d = np.sqrt(((uv[INNER][on_edge, None] - edge[None]) ** 2).sum(axis=2)).min(axis=1) if on_edge else []
    out["inner_lip_edge"] = [float(x) for x in d]
    out["inner_lip_closed_gap"] = [float(np.linalg.norm(uv[a] - uv[b])) for a, b in PAIRS
                                   if seen[a] and seen[b] and not open_at[a - 60] and not open_at[b - 60]]
    return out


def brow_centroid_offsets(seg: np.ndarray, pts: np.ndarray, reach: float) -> np.ndarray:
    """(N,) row of each point minus the mean row of the strand-brow pixels within ``reach`` rows of it
    in its column and the two beside it (a second definition of the centre line); NaN where none."""
    out = np.full(len(pts), np.nan)
    for i, (u, v) in enumerate(pts):
        c = int(np.floor(u))
        ys, _ = np.nonzero(seg[:, max(c - 1, 0):c + 2] == BROW)
        ys = ys[np.abs(ys + 0.5 - v) <= reach] + 0.5
        if len(ys):
            out[i] = v - ys.mean()
    return out


def _stat(fn, d: list[float]) -> float | None:
    return float(fn(d)) if d else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", default="builtin,ict")
    ap.add_argument("--size", type=int, default=192)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("labels_brow_lips.json"))
    args = ap.parse_args()
    rows = []
    print(f"{'rig':8} {'yaw':>4} {'expression':11} {'group':21} {'n':>3} {'2d mean':>8} {'2d max':>7} "
          f"{'fixed mean':>10} {'fixed max':>9}")
    for name in args.rigs.split(","):
        rig = load(name)
        for yaw in (0.0, 30.0):
            cam = Camera.orbit(0.6, yaw, 5.0, width=args.size, height=args.size, fov_deg=30.0)
            renderer = scene_renderer(rig, Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=1,
                                                 hair=BROWS_ON))
            for expr, weights in EXPRESSIONS.items():
                e = np.zeros(rig.n_expressions, np.float32)
                for n, w in weights.items():
                    e[rig.expression_index(n)] = w
                view = renderer.render_frame(rig.evaluate(None, e), rgb=False)["cam0"]
                conv, fixed = measure(view, "landmarks_2d"), measure(view, "landmarks_2d_fixed")
                for group, d in conv.items():
                    f = fixed[group]
                    if not d and not f:
                        continue
                    row = {"rig": name, "yaw": yaw, "expression": expr, "group": group, "n": len(d),
                           "mean_px": _stat(np.mean, d), "max_px": _stat(np.max, d),
                           "fixed_mean_px": _stat(np.mean, f), "fixed_max_px": _stat(np.max, f)}
                    rows.append(row)
                    fmt = lambda x: "-" if x is None else f"{x:.2f}"  # noqa: E731
                    print(f"{name:8} {yaw:4.0f} {expr:11} {group:21} {len(d):3d} {fmt(row['mean_px']):>8} "
                          f"{fmt(row['max_px']):>7} {fmt(row['fixed_mean_px']):>10} {fmt(row['fixed_max_px']):>9}")
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps({"size": args.size, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
