"""Training augmentations for 68-point landmark networks, every draw from an explicit
``numpy.random.Generator``.

Geometric: scale, in-plane rotation, translation and a horizontal flip that also permutes the
landmarks (``FLIP_68``: the subject's left and right swap). Photometric: colour jitter (brightness,
contrast, saturation, channel gains), greyscale, Gaussian blur, Gaussian noise, JPEG compression and
occlusion patches. Geometric changes are one affine applied to a *loose* crop, a crop
``LOOSE`` times the protocol box (``crops.BOX_SCALE``), so rotated and shifted boxes stay inside it.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .crops import apply_affine, compose, warp

LOOSE = 1.5
"""Side of the loose training crop over the protocol box."""


def _flip_permutation() -> np.ndarray:
    pairs = [(i, 16 - i) for i in range(8)]                       # jaw
    pairs += [(17 + i, 26 - i) for i in range(5)]                 # brows
    pairs += [(31, 35), (32, 34)]                                 # nostrils
    pairs += [(36, 45), (37, 44), (38, 43), (39, 42), (40, 47), (41, 46)]  # eyes
    pairs += [(48, 54), (49, 53), (50, 52), (55, 59), (56, 58)]   # outer lips
    pairs += [(60, 64), (61, 63), (65, 67)]                       # inner lips
    perm = np.arange(68)
    for a, b in pairs:
        perm[a], perm[b] = b, a
    return perm


FLIP_68 = _flip_permutation()
"""iBUG-68 index of each point's mirror partner: ``flipped[i] = mirrored(points)[FLIP_68[i]]``."""


@dataclass(frozen=True)
class AugmentConfig:
    """Ranges and probabilities of every augmentation (``none()`` turns them all off)."""

    scale: tuple[float, float] = (0.85, 1.15)
    """Zoom factor of the crop, log-uniform."""
    rotation_deg: float = 25.0
    """Standard deviation of the in-plane rotation (clipped at 2.5 sigma)."""
    translate: float = 0.08
    """Standard deviation of the box shift as a fraction of its side, per axis."""
    flip: float = 0.5
    """Probability of a horizontal flip (with the landmark permutation)."""
    colour: float = 0.8
    """Probability of colour jitter."""
    greyscale: float = 0.1
    """Probability of converting to grey."""
    blur: float = 0.2
    """Probability of a Gaussian blur (sigma 0.3 to 2 px of the network input)."""
    noise: float = 0.3
    """Probability of Gaussian noise (std up to 0.05)."""
    jpeg: float = 0.3
    """Probability of a JPEG round trip (quality 20 to 90)."""
    occlusion: float = 0.3
    """Probability of one or two occluding rectangles (10 to 40 % of the side each)."""

    @staticmethod
    def none() -> "AugmentConfig":
        return AugmentConfig(scale=(1.0, 1.0), rotation_deg=0.0, translate=0.0, flip=0.0, colour=0.0,
                             greyscale=0.0, blur=0.0, noise=0.0, jpeg=0.0, occlusion=0.0)


def sample_affine(rng: np.random.Generator, cfg: AugmentConfig, loose: int, size: int
                  ) -> tuple[np.ndarray, bool]:
    """(2, 3) affine from a ``loose``² loose crop to the ``size``² network input, and whether it flips.

    Without augmentation it maps the centred protocol box (side ``loose / LOOSE``) onto the input."""
    s = math.exp(rng.uniform(math.log(cfg.scale[0]), math.log(cfg.scale[1]))) * size * LOOSE / loose
    theta = math.radians(float(np.clip(rng.normal(0.0, 1.0), -2.5, 2.5)) * cfg.rotation_deg)
    shift = rng.normal(0.0, cfg.translate, 2) * loose / LOOSE
    flip = bool(rng.random() < cfg.flip)
    c, si = math.cos(theta) * s, math.sin(theta) * s
    rot = np.array([[c, -si, 0.0], [si, c, 0.0]])
    centre = np.array([[1.0, 0.0, -loose / 2 - shift[0]], [0.0, 1.0, -loose / 2 - shift[1]]])
    out = np.array([[-1.0 if flip else 1.0, 0.0, size / 2], [0.0, 1.0, size / 2]])
    return compose(out, compose(rot, centre)), flip


def geometric(image: np.ndarray, points: np.ndarray, rng: np.random.Generator, cfg: AugmentConfig,
              size: int) -> tuple[np.ndarray, np.ndarray]:
    """Loose crop (L, L, 3) and its (68, 2) points -> input (size, size, 3) float32 and (68, 2) points."""
    affine, flip = sample_affine(rng, cfg, image.shape[0], size)
    pts = apply_affine(affine, points)
    if flip:
        pts = pts[FLIP_68]
    return warp(image, affine, size), pts


def _colour(img: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    grey = img.mean(axis=2, keepdims=True)
    img = grey + rng.uniform(0.5, 1.5) * (img - grey)                   # saturation
    img = img * rng.uniform(0.85, 1.15, 3)                              # channel gains
    img = img.mean() + rng.uniform(0.6, 1.4) * (img - img.mean())       # contrast
    return img * rng.uniform(0.6, 1.4)                                  # brightness


def _jpeg(img: np.ndarray, quality: int) -> np.ndarray:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray((np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)).save(buf, format="JPEG", quality=quality)
    buf.seek(0)
    with Image.open(buf) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float32) / 255.0


def _occlude(img: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    img = img.copy()
    n = img.shape[0]
    for _ in range(int(rng.integers(1, 3))):
        h, w = (rng.uniform(0.1, 0.4, 2) * n).astype(int) + 1
        y, x = int(rng.integers(0, n - h + 1)), int(rng.integers(0, n - w + 1))
        fill = rng.random(3) if rng.random() < 0.5 else rng.random((h, w, 3))
        img[y:y + h, x:x + w] = fill
    return img


def photometric(img: np.ndarray, rng: np.random.Generator, cfg: AugmentConfig) -> np.ndarray:
    """(S, S, 3) float32 in [0, 1] -> the same with colour, grey, blur, noise, JPEG and occlusions."""
    if rng.random() < cfg.colour:
        img = _colour(img, rng)
    if rng.random() < cfg.greyscale:
        img = np.repeat(img.mean(axis=2, keepdims=True), 3, axis=2)
    if rng.random() < cfg.blur:
        sigma = rng.uniform(0.3, 2.0)
        img = ndimage.gaussian_filter(img, sigma=(sigma, sigma, 0.0), mode="nearest")
    if rng.random() < cfg.noise:
        img = img + rng.normal(0.0, rng.uniform(0.0, 0.05), img.shape)
    img = np.clip(img, 0.0, 1.0)
    if rng.random() < cfg.jpeg:
        img = _jpeg(img, int(rng.integers(20, 91)))
    if rng.random() < cfg.occlusion:
        img = _occlude(img, rng)
    return img.astype(np.float32)


def augment(image: np.ndarray, points: np.ndarray, rng: np.random.Generator, cfg: AugmentConfig, size: int
            ) -> tuple[np.ndarray, np.ndarray]:
    """One training sample: loose crop (L, L, 3) uint8 and (68, 2) points -> (size, size, 3) float32
    input and (68, 2) points in its pixels."""
    img, pts = geometric(image, points, rng, cfg, size)
    return photometric(img, rng, cfg), pts
