"""Real photographs with 68-point annotations in the 300-W ``.pts`` format.

A ``.pts`` file holds ``version: 1``, ``n_points: 68``, ``{``, 68 ``x y`` lines and ``}``; its
coordinates are 1-based pixel indices (the top-left pixel's centre is (1, 1)). Everything here
returns augment's convention, pixel centres at integer + 0.5, i.e. the file's values minus 0.5.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.paths import atomic_path

N_POINTS = 68
PTS_SHIFT = 0.5
"""Subtracted from ``.pts`` values to move 1-based pixel indices onto pixel centres at integer + 0.5."""
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


@dataclass(frozen=True)
class RealFace:
    """One annotated photograph."""

    name: str
    """File stem (shared by the image and its .pts)."""
    image: Path
    """The image file."""
    landmarks: np.ndarray
    """(68, 2) float64 pixel coordinates, centres at integer + 0.5."""


def read_pts(path: Path | str) -> np.ndarray:
    """(68, 2) float64 landmarks of a 300-W ``.pts`` file, shifted to pixel centres at integer + 0.5."""
    path = Path(path)
    try:
        lines = [ln.strip() for ln in path.read_text().splitlines() if ln.strip()]
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read as a 300-W .pts text file ({exc})") from None
    header = {}
    while lines and ":" in lines[0]:
        key, _, value = lines.pop(0).partition(":")
        header[key.strip()] = value.strip()
    if header.get("n_points") != str(N_POINTS):
        raise InputError(f"{path}: expected 'n_points: {N_POINTS}' in the header, got {header.get('n_points')!r}")
    if len(lines) != N_POINTS + 2 or lines[0] != "{" or lines[-1] != "}":
        raise InputError(f"{path}: expected '{{', {N_POINTS} 'x y' lines and '}}' after the header")
    try:
        rows = [[float(v) for v in ln.split()] for ln in lines[1:-1]]
        if any(len(r) != 2 for r in rows):
            raise ValueError
        pts = np.array(rows, dtype=np.float64)
    except ValueError:
        raise InputError(f"{path}: every point line must be two numbers 'x y'") from None
    if pts.shape != (N_POINTS, 2) or not np.isfinite(pts).all():
        raise InputError(f"{path}: expected {N_POINTS} finite 'x y' pairs, got shape {pts.shape}")
    return pts - PTS_SHIFT


def write_pts(path: Path | str, landmarks: np.ndarray) -> Path:
    """Write (68, 2) landmarks (pixel centres at integer + 0.5) as a 300-W ``.pts`` file (1-based)."""
    pts = np.asarray(landmarks, dtype=np.float64)
    if pts.shape != (N_POINTS, 2):
        raise InputError(f"landmarks for {path}: expected shape ({N_POINTS}, 2), got {pts.shape}")
    body = "\n".join(f"{x + PTS_SHIFT:.6f} {y + PTS_SHIFT:.6f}" for x, y in pts)
    with atomic_path(path) as tmp:
        tmp.write_text(f"version: 1\nn_points: {N_POINTS}\n{{\n{body}\n}}\n")
    return Path(path)


def list_faces(folder: Path | str) -> list[RealFace]:
    """Every image of ``folder`` with its ``.pts`` beside it, sorted by name; an image without one,
    or a folder without images, is an error."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"real-face folder {folder} does not exist")
    images = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not images:
        raise InputError(f"real-face folder {folder}: no {'/'.join(IMAGE_SUFFIXES)} images")
    faces = []
    for img in images:
        pts = img.with_suffix(".pts")
        if not pts.is_file():
            raise InputError(f"{img}: no annotation {pts.name} beside it")
        faces.append(RealFace(img.stem, img, read_pts(pts)))
    return faces


def load_rgb(path: Path | str) -> np.ndarray:
    """(H, W, 3) uint8 RGB of an image file (greyscale and RGBA are converted)."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"), dtype=np.uint8)
    except (OSError, UnidentifiedImageError) as exc:
        raise InputError(f"{path}: cannot read as an image ({exc})") from None
