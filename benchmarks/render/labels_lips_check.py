"""How far the inner-lip landmarks (iBUG 60-67) lie from the lips' inner edge in the segmentation.

    PYTHONPATH=. nice -n 10 python3 benchmarks/render/labels_lips_check.py [--rigs ict,builtin] [--size 256]

Label-pass renders (no RGB), frontal, 5 degrees above, 0.6 m, of the neutral identity with the jaw
open (jawOpen 0.2, 0.5, 0.8). The lips' inner edge is every pixel edge between a lips pixel (class 2)
and a mouth pixel (teeth 6, gums and tongue 7, mouth interior 8); each visible inner-lip point's
distance to the nearest such edge is printed in pixels (the 2D labels are landmarks_2d; 60-67 are
fixed vertices in both sets). The ICT rig comes from ../shared/ict-facekit.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from augment.render import mitsuba as R
from augment.scene.model import Camera, Light, Scene

ICT = Path(__file__).resolve().parents[3] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"
LIPS, MOUTH = 2, (6, 7, 8)
INNER = tuple(range(60, 68))


def inner_edge(seg: np.ndarray) -> np.ndarray:
    """(M, 2) midpoints of the pixel edges between a lips pixel and a mouth pixel."""
    lips, mouth = seg == LIPS, np.isin(seg, MOUTH)
    pts = []
    for a, b in ((lips, mouth), (mouth, lips)):
        ys, xs = np.nonzero(a[:, :-1] & b[:, 1:])
        pts.append(np.stack([xs + 1.0, ys + 0.5], 1))
        ys, xs = np.nonzero(a[:-1, :] & b[1:, :])
        pts.append(np.stack([xs + 0.5, ys + 1.0], 1))
    return np.concatenate(pts)


def load(name: str):
    if name == "builtin":
        from augment.rig.builtin import builtin_rig

        return builtin_rig()
    from augment.rig.ict import ict_rig

    return ict_rig(ICT)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", default="ict,builtin")
    ap.add_argument("--size", type=int, default=256)
    args = ap.parse_args()
    cam = Camera.orbit(0.6, 0.0, 5.0, width=args.size, height=args.size, fov_deg=30.0)
    for name in args.rigs.split(","):
        rig = load(name)
        renderer = R.build_renderer(rig, Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=1))
        for jaw in (0.2, 0.5, 0.8):
            e = np.zeros(rig.n_expressions, np.float32)
            e[rig.expression_index("jawOpen")] = jaw
            view = renderer.render_frame(rig.evaluate(None, e), rgb=False)["cam0"]
            edge = inner_edge(view["seg"])
            uv = view["landmarks_2d"][list(INNER)]
            seen = view["landmarks_visible"][list(INNER)]
            dist = np.linalg.norm(uv[:, None] - edge[None], axis=2).min(axis=1) if len(edge) else np.full(8, np.inf)
            row = "  ".join(f"{i}:{d:.2f}{'' if s else '(hidden)'}" for i, d, s in zip(INNER, dist, seen))
            print(f"{name} {args.size}px jawOpen {jaw}: mouth opening {view['mouth_openness'] * 1e3:.1f} mm; "
                  f"px from the lips' inner edge  {row}")


if __name__ == "__main__":
    main()
