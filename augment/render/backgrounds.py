"""Backgrounds and environment images in numpy/OpenImageIO (no mitsuba): read, normalise, composite."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError, quoted
from ..scene.model import Background
from ..io.files import read_linear_rgb


def hdri_dirs() -> list[Path]:
    """Where bare envmap names are looked up: ``$AUGMENT_HDRI_DIR``, then ``<repo>/../shared/hdri``."""
    out = []
    if os.environ.get("AUGMENT_HDRI_DIR"):
        out.append(Path(os.environ["AUGMENT_HDRI_DIR"]))
    out.append(Path(__file__).resolve().parents[3] / "shared" / "hdri")
    return out


def resolve_image(name: str, what: str) -> Path:
    """An existing image path: ``name`` itself, or ``name`` (``.hdr`` added if missing) in ``hdri_dirs()``."""
    p = Path(name).expanduser()
    if p.is_file():
        return p
    for d in hdri_dirs():
        for cand in (d / name, d / f"{name}.hdr", d / f"{name}_1k.hdr"):
            if cand.is_file():
                return cand
    raise InputError(f"{what} {quoted(name)}: file not found (looked in the working folder and {[str(d) for d in hdri_dirs()]})")


def env_mean_radiance(env: np.ndarray) -> float:
    """Solid-angle weighted mean luminance of an equirectangular (H, W, 3) map."""
    h = env.shape[0]
    w = np.sin((np.arange(h) + 0.5) / h * np.pi)[:, None]
    lum = env @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
    return float((lum * w).sum() / (w.sum() * env.shape[1]))


def resize_nearest(img: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W, C) → (height, width, C) by cover-cropping and nearest sampling (keeps aspect ratio)."""
    h, w = img.shape[:2]
    s = max(width / w, height / h)
    ys = np.clip(((np.arange(height) + 0.5 - height / 2) / s + h / 2).astype(int), 0, h - 1)
    xs = np.clip(((np.arange(width) + 0.5 - width / 2) / s + w / 2).astype(int), 0, w - 1)
    return img[ys][:, xs]


def background_image(bg: Background, width: int, height: int, rng: np.random.Generator) -> np.ndarray | None:
    """(H, W, 3) float32 linear background, or None for ``env`` (the renderer shows the envmap itself)."""
    c1, c2 = np.asarray(bg.color, np.float32), np.asarray(bg.color2, np.float32)
    if bg.kind == "env":
        return None
    if bg.kind == "color":
        return np.broadcast_to(c1, (height, width, 3)).astype(np.float32)
    if bg.kind == "gradient":
        t = ((np.arange(height) + 0.5) / height).astype(np.float32)[:, None, None]
        return np.broadcast_to(c1 * (1 - t) + c2 * t, (height, width, 3)).astype(np.float32)
    if bg.kind == "noise":
        cells = max(1.0, bg.noise_scale)
        y, x = np.mgrid[0:height, 0:width].astype(np.float32)
        pts = np.stack([x / width * cells, y / width * cells], -1)
        n = np.zeros((height, width), np.float32)
        for octave in range(4):
            k = rng.normal(size=(5, 2)) * 2 * np.pi * 2**octave
            ph = rng.uniform(0, 2 * np.pi, 5)
            n += 0.5**octave * np.sin(pts @ k.T * 0.5 + ph).mean(-1)
        t = np.clip(0.5 + n, 0, 1)[..., None]
        return (c1 * (1 - t) + c2 * t).astype(np.float32)
    img = read_linear_rgb(resolve_image(bg.image, "background image"), "background image")
    return resize_nearest(img, width, height).astype(np.float32)


def composite(rgba: np.ndarray, background: np.ndarray | None) -> np.ndarray:
    """(H, W, 4) premultiplied render over (H, W, 3) background → (H, W, 3)."""
    rgb = rgba[..., :3]
    if background is None:
        return np.ascontiguousarray(rgb, dtype=np.float32)
    return (rgb + (1.0 - rgba[..., 3:4]) * background).astype(np.float32)
