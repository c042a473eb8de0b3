"""Figures of docs/labels.md: the built-in head at 0, 30 and 60 degrees yaw with both 68-point sets.

    PYTHONPATH=. python3 docs/make_label_figures.py [--out docs] [--size 256] [--spp 16]

Green: ``landmarks_2d`` (2D annotation convention, jaw contour on the outline); red: the fixed
vertices (``landmarks_2d_fixed``); hollow where the point is not visible. Only the built-in head is
drawn: pictures of other rigs are derived from their data and stay out of the repository.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from augment.io.files import write_png
from augment.run.scene_build import scene_renderer
from augment.rig.builtin import builtin_rig
from augment.scene.model import Camera, Light, Scene

GREEN, RED = np.array([40, 230, 60], np.uint8), np.array([240, 40, 40], np.uint8)
JAW = list(range(17))


def _disc(img: np.ndarray, x: float, y: float, colour: np.ndarray, radius: float, hollow: bool) -> None:
    h, w = img.shape[:2]
    ys, xs = np.mgrid[0:h, 0:w]
    d = np.hypot(xs + 0.5 - x, ys + 0.5 - y)
    img[(d <= radius) & ((d >= radius - 1.0) if hollow else True)] = colour


def _polyline(img: np.ndarray, pts: np.ndarray, colour: np.ndarray) -> None:
    h, w = img.shape[:2]
    for a, b in zip(pts[:-1], pts[1:]):
        s = np.linspace(0.0, 1.0, int(np.hypot(*(b - a))) * 2 + 2)[:, None]
        p = np.floor(a + s * (b - a)).astype(int)
        ok = (p[:, 0] >= 0) & (p[:, 0] < w) & (p[:, 1] >= 0) & (p[:, 1] < h)
        img[p[ok, 1], p[ok, 0]] = colour


def draw(view: dict[str, np.ndarray], scale: int) -> np.ndarray:
    """The view's RGB, upsampled ``scale`` times, with both sets and their jaw lines drawn."""
    img = np.repeat(np.repeat(view["rgb8"], scale, axis=0), scale, axis=1)
    for key, colour in (("_fixed", RED), ("", GREEN)):
        uv, vis = view[f"landmarks_2d{key}"] * scale, view[f"landmarks_visible{key}"]
        _polyline(img, uv[JAW], colour)
        for (x, y), v in zip(uv, vis):
            _disc(img, x, y, colour, 1.2 * scale, hollow=not v)
    return img


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent))
    ap.add_argument("--size", type=int, default=192, help="render size in pixels (the figure is twice that)")
    ap.add_argument("--spp", type=int, default=16)
    args = ap.parse_args()
    rig = builtin_rig()
    for yaw in (0, 30, 60):
        cam = Camera.orbit(0.6, float(yaw), 5.0, width=args.size, height=args.size, fov_deg=30.0)
        scene = Scene(cameras=(cam,), spp=args.spp, seed=1,
                      lights=(Light(kind="area", position=(0.3, 0.4, 0.8), size=0.5), Light(kind="constant", ev=-2.0)))
        view = scene_renderer(rig, scene).render_frame(rig.canonical)["cam0"]
        path = Path(args.out) / f"labels_yaw{yaw:02d}.png"
        write_png(path, draw(view, 2))
        print(f"{path}  {path.stat().st_size // 1024} KB")


if __name__ == "__main__":
    main()
