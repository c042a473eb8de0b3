"""Backgrounds and environment images in numpy/OpenImageIO (no mitsuba): read, normalise, composite."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from .. import portable
from ..errors import InputError, quoted
from ..scene.assets.panoramas import hdri_dirs
from ..scene.model import Background
from ..io.files import read_linear_rgb

__all__ = ["hdri_dirs", "resolve_image", "background_image", "composite", "panorama_crop"]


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
    w = portable.sin((np.arange(h) + 0.5) / h * np.pi)[:, None]
    lum = portable.matmul(env.astype(np.float64), np.array([0.2126, 0.7152, 0.0722]))
    return float((lum * w).sum() / (w.sum() * env.shape[1]))


def resize_nearest(img: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W, C) → (height, width, C) by cover-cropping and nearest sampling (keeps aspect ratio)."""
    h, w = img.shape[:2]
    s = max(width / w, height / h)
    ys = np.clip(((np.arange(height) + 0.5 - height / 2) / s + h / 2).astype(int), 0, h - 1)
    xs = np.clip(((np.arange(width) + 0.5 - width / 2) / s + w / 2).astype(int), 0, w - 1)
    return img[ys][:, xs]


@lru_cache(maxsize=2)
def _panorama(path: str) -> np.ndarray:
    img = read_linear_rgb(Path(path), "background panorama")
    img.setflags(write=False)  # cached: shared by every caller
    return img


def _blur(img: np.ndarray, sigma: float) -> np.ndarray:
    """Separable Gaussian blur of (H, W, 3) with standard deviation ``sigma`` pixels (edges clamped)."""
    if sigma < 0.3:
        return img
    r = int(np.ceil(3 * sigma))
    k = portable.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    for axis in (0, 1):
        pad = [(0, 0)] * 3
        pad[axis] = (r, r)
        p = np.pad(img, pad, mode="edge")
        n = img.shape[axis]
        img = sum(w * np.take(p, np.arange(i, i + n), axis=axis) for i, w in enumerate(k))
    return img


def panorama_crop(pano: np.ndarray, bg: Background, width: int, height: int) -> np.ndarray:
    """(height, width, 3) pinhole view into an equirectangular (H, W, 3) panorama along ``bg``'s yaw and
    pitch with its field of view, bilinear, defocused by ``photo_blur`` and scaled to ``photo_level``."""
    f = 0.5 * width / float(portable.tan(np.radians(bg.photo_fov_deg) / 2))
    x = (np.arange(width) + 0.5 - width / 2) / f
    y = (height / 2 - np.arange(height) - 0.5) / f
    d = np.stack(np.broadcast_arrays(x[None, :], y[:, None], np.ones((1, 1))), -1)
    p, yw = np.radians(bg.photo_pitch_deg), np.radians(bg.photo_yaw_deg)
    cp, sp, cy, sy = (float(v) for v in (portable.cos(p), portable.sin(p), portable.cos(yw), portable.sin(yw)))
    d = portable.matmul(d, np.array([[1, 0, 0], [0, cp, sp], [0, -sp, cp]]))  # pitch about x
    d = portable.matmul(d, np.array([[cy, 0, -sy], [0, 1, 0], [sy, 0, cy]]))  # then yaw about y
    d /= portable.norm(d, axis=-1)[..., None]
    h, w = pano.shape[:2]
    u = (portable.atan2(d[..., 0], d[..., 2]) / (2 * np.pi) + 0.5) * w - 0.5
    up = np.clip(d[..., 1], -1, 1)
    v = portable.atan2(np.sqrt((1 - up) * (1 + up)), up) / np.pi * h - 0.5  # arccos(up)
    u0, v0 = np.floor(u).astype(int), np.clip(np.floor(v).astype(int), 0, h - 2)
    fu, fv = (u - u0)[..., None], np.clip(v - v0, 0, 1)[..., None]
    u0, u1 = u0 % w, (u0 + 1) % w
    img = ((pano[v0, u0] * (1 - fu) + pano[v0, u1] * fu) * (1 - fv)
           + (pano[v0 + 1, u0] * (1 - fu) + pano[v0 + 1, u1] * fu) * fv)
    img = _blur(img, bg.photo_blur * 0.012 * width)
    lum = float(portable.matmul(img, np.array([0.2126, 0.7152, 0.0722])).mean())
    return (img * (bg.photo_level / max(lum, 1e-6))).astype(np.float32)


NOISE_STREAM = 0x6E6F  # the noise pattern's generator: [noise_seed, NOISE_STREAM], apart from other uses of a seed


def background_image(bg: Background, width: int, height: int) -> np.ndarray | None:
    """(H, W, 3) float32 linear background, or None for ``env`` (the renderer shows the envmap itself).
    A noise pattern is a function of ``bg.noise_seed``: the same backdrop data gives the same image."""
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
        rng = np.random.default_rng([bg.noise_seed, NOISE_STREAM])
        for octave in range(4):
            k = rng.normal(size=(5, 2)) * 2 * np.pi * 2**octave
            ph = rng.uniform(0, 2 * np.pi, 5)
            n += 0.5**octave * portable.mean_axis(portable.sin_approx(portable.matmul(pts, k.T) * 0.5 + ph), axis=-1)
        t = np.clip(0.5 + n, 0, 1)[..., None]
        return (c1 * (1 - t) + c2 * t).astype(np.float32)
    if bg.kind == "photo":
        return panorama_crop(_panorama(str(resolve_image(bg.image, "background panorama"))), bg, width, height)
    img = read_linear_rgb(resolve_image(bg.image, "background image"), "background image")
    return resize_nearest(img, width, height).astype(np.float32)


def composite(rgba: np.ndarray, background: np.ndarray | None) -> np.ndarray:
    """(H, W, 4) premultiplied render over (H, W, 3) background → (H, W, 3)."""
    rgb = rgba[..., :3]
    if background is None:
        return np.ascontiguousarray(rgb, dtype=np.float32)
    return (rgb + (1.0 - rgba[..., 3:4]) * background).astype(np.float32)
