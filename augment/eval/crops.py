"""The face-crop protocol, used alike for synthetic frames and real photographs.

**Box.** A square centred on the bounding box of the 68 ground-truth landmarks, its side
``BOX_SCALE`` (1.35) times the larger side of that bounding box: the 300-W protocol of cropping from
the ground-truth box (no face detector), so that the measured error is the landmark network's alone.

**Resampling.** The box is mapped onto the network's ``size`` × ``size`` input by a similarity
(scale and shift); points are mapped by the same affine. Coordinates everywhere follow augment's
convention: pixel centres at integer + 0.5, so a crop pixel (i, j) covers [j, j+1) × [i, i+1) and
the affine is exact in continuous coordinates. Sampling is bilinear, after a Gaussian pre-filter
when the map shrinks (anti-aliasing); outside the image is black.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

BOX_SCALE = 1.35
"""Side of the square crop box over the larger side of the landmarks' bounding box."""


def landmark_box(points: np.ndarray, box_scale: float = BOX_SCALE) -> np.ndarray:
    """(3,) ``[cx, cy, side]`` of the square box around (68, 2) ``points`` (see the module docstring)."""
    pts = np.asarray(points, dtype=np.float64)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    return np.array([centre[0], centre[1], box_scale * float(np.max(hi - lo))])


def box_affine(box: np.ndarray, size: int) -> np.ndarray:
    """(2, 3) affine from image coordinates to ``size``² crop coordinates for ``box`` ``[cx, cy, side]``."""
    cx, cy, side = (float(v) for v in box)
    s = size / side
    return np.array([[s, 0.0, -s * (cx - side / 2)], [0.0, s, -s * (cy - side / 2)]])


def apply_affine(affine: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (..., 2) mapped by a (2, 3) affine."""
    return np.asarray(points) @ affine[:, :2].T + affine[:, 2]


def compose(outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """The (2, 3) affine ``outer ∘ inner``."""
    a = np.vstack([outer, [0.0, 0.0, 1.0]]) @ np.vstack([inner, [0.0, 0.0, 1.0]])
    return a[:2]


def warp(image: np.ndarray, affine: np.ndarray, size: int) -> np.ndarray:
    """(size, size, C) float32 in [0, 1]: ``image`` (H, W, C) uint8 (or float in [0, 1]) resampled so
    that crop = ``affine`` (2, 3) applied to image coordinates."""
    img = image.astype(np.float32) / 255.0 if image.dtype == np.uint8 else image.astype(np.float32)
    scale = float(np.sqrt(abs(np.linalg.det(affine[:, :2]))))
    if scale < 1.0:  # shrinking: blur to the output's pixel pitch first
        sigma = 0.5 * (1.0 / scale - 1.0)
        img = ndimage.gaussian_filter(img, sigma=(sigma, sigma, 0.0), mode="nearest")
    inv = np.linalg.inv(np.vstack([affine, [0.0, 0.0, 1.0]]))[:2]
    centres = np.arange(size, dtype=np.float64) + 0.5
    gx, gy = np.meshgrid(centres, centres)
    src = apply_affine(inv, np.stack([gx, gy], axis=-1)) - 0.5  # continuous -> array index
    coords = [src[..., 1], src[..., 0]]
    out = np.stack([ndimage.map_coordinates(img[..., c], coords, order=1, mode="constant", cval=0.0)
                    for c in range(img.shape[2])], axis=-1)
    return np.clip(out, 0.0, 1.0).astype(np.float32)


def crop_face(image: np.ndarray, landmarks: np.ndarray, size: int, box_scale: float = BOX_SCALE
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The protocol crop of one face: ``(crop (size, size, 3) float32, landmarks (68, 2) in crop
    pixels, affine (2, 3) image -> crop)``."""
    affine = box_affine(landmark_box(landmarks, box_scale), size)
    return warp(image, affine, size), apply_affine(affine, landmarks), affine
