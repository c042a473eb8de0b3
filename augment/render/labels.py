"""Labels in pure numpy: segmentation classes, camera matrices, projection, bounding boxes, colour.

Camera convention of every label: OpenCV (x right, y down, z forward), pixel (0, 0) is the top-left
corner of the top-left pixel, so pixel centres are at integer + 0.5. ``K @ (R @ X_world + t)`` gives
homogeneous pixel coordinates; ``R, t`` are the world→camera extrinsics.

Segmentation classes (uint8 per pixel) = rig part id + 1, with 0 for background:

====  ===============  ===============================================================
 id   name             what
====  ===============  ===============================================================
 0    background       no geometry hit
 1    skin             face, head, neck, ears, eye sockets
 2    lips             red of the lips (rigs with a lips part)
 3    sclera           white of the eye (the eye shell outside the cornea)
 4    iris_pupil       iris and pupil; also the eye shell inside the cornea disc
 5    (unused)         pupil's own part id + 1; pupils are labelled 4 (iris_pupil)
 6    teeth
 7    gums_tongue
 8    mouth_interior   oral cavity walls
 9    eyelashes
 10   (unused)         eye_overlay shells (lacrimal fluid, blend, occlusion) are not rendered at all
 11   other
 12   hair             scalp hair strands (``scene.assets.hair``)
 13   eyebrows         eyebrow strands (the brows painted in the skin maps stay skin)
 14   facial_hair      stubble, moustache and beard strands
 15   glasses          frames and lenses (clear lenses too: their pixels are the lens's)
 16   headwear         caps, beanies
 17   face_mask        surgical-mask-like sheets over the lower face
 18   occluder         hands and props in front of the face
 19   clothing         the garment on the shoulders and torso (``scene.assets.body``)
 20   body_skin        neck, shoulders and chest below the rig's own neck
====  ===============  ===============================================================

Classes 15-20 are attached meshes (``scene.attached``); their occlusion causes are in
``render.visibility.ATTACHED_CODES``.
"""

from __future__ import annotations

import numpy as np

from .. import portable
from ..io.files import srgb8_to_linear  # noqa: F401  (part of this module's colour API)
from ..rig.model import PART_ID, PART_NAMES

CLASS_NAMES: dict[int, str] = {0: "background", 1: "skin", 2: "lips", 3: "sclera", 4: "iris_pupil", 6: "teeth",
                               7: "gums_tongue", 8: "mouth_interior", 9: "eyelashes", 11: "other",
                               12: "hair", 13: "eyebrows", 14: "facial_hair",
                               15: "glasses", 16: "headwear", 17: "face_mask", 18: "occluder",
                               19: "clothing", 20: "body_skin"}
NOT_RENDERED_PARTS = ("eye_overlay",)
EYE_CLASSES = (3, 4)


def part_to_class() -> np.ndarray:
    """(n_parts,) uint8 segmentation class of each rig part."""
    out = np.arange(1, len(PART_NAMES) + 1, dtype=np.uint8)
    out[PART_ID["pupil"]] = PART_ID["iris"] + 1
    return out


# ---- camera --------------------------------------------------------------------------------------
def look_at_extrinsics(position: np.ndarray, target: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World→camera (R (3, 3), t (3,)) for an OpenCV camera at ``position`` looking at ``target``."""
    position, target, up = (np.asarray(a, dtype=np.float64) for a in (position, target, up))
    forward = target - position
    forward /= portable.norm(forward)
    right = np.cross(forward, up)
    if portable.norm(right) < 1e-9:  # looking along up: pick any perpendicular
        right = np.cross(forward, [1.0, 0.0, 0.0] if abs(forward[0]) < 0.9 else [0.0, 0.0, 1.0])
    right /= portable.norm(right)
    down = np.cross(forward, right)
    R = np.stack([right, down, forward])  # rows: camera axes in world
    return R, -portable.matmul(R, position)


def intrinsics(width: int, height: int, fov_deg: float, principal_offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(3, 3) K for a horizontal field of view, square pixels, principal point offset in pixels."""
    fx = 0.5 * width / float(portable.tan(np.radians(fov_deg) / 2.0))
    return np.array([[fx, 0.0, width / 2.0 + principal_offset[0]],
                     [0.0, fx, height / 2.0 + principal_offset[1]],
                     [0.0, 0.0, 1.0]])


def inverse_intrinsics(K: np.ndarray) -> np.ndarray:
    """(3, 3) K⁻¹ of a zero-skew K in closed form (the same bits everywhere, unlike LAPACK's inverse)."""
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    return np.array([[1.0 / fx, 0.0, -cx / fx], [0.0, 1.0 / fy, -cy / fy], [0.0, 0.0, 1.0]])


def to_camera(points: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, 3) world points → (N, 3) camera coordinates."""
    return portable.matmul(points, R.T) + t


def project(points_world: np.ndarray, K: np.ndarray, R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) world points → ((N, 2) pixel coordinates, (N,) camera z)."""
    cam = to_camera(points_world, R, t)
    z = cam[:, 2]
    uv = portable.matmul(cam, K.T)[:, :2] / np.where(np.abs(z) < 1e-12, 1e-12, z)[:, None]
    return uv, z


def in_frame(uv: np.ndarray, z: np.ndarray, width: int, height: int) -> np.ndarray:
    """(N,) bool: in front of the camera and inside the image."""
    return (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)


def bbox(uv: np.ndarray, width: int, height: int) -> np.ndarray:
    """(4,) [x0, y0, x1, y1] of points clipped to the image (zeros when none lie in front)."""
    if uv.size == 0:
        return np.zeros(4)
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    return np.array([np.clip(lo[0], 0, width), np.clip(lo[1], 0, height),
                     np.clip(hi[0], 0, width), np.clip(hi[1], 0, height)])


def rigid_transform(rotation: np.ndarray | None, translation: np.ndarray | None) -> np.ndarray:
    """(4, 4) transform from a (3, 3) rotation and (3,) translation (either may be None)."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if translation is not None:
        T[:3, 3] = translation
    return T


def euler_to_matrix(yaw_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """(3, 3) R = R_y(yaw) @ R_x(pitch) @ R_z(roll); yaw about +y, pitch about +x, roll about +z."""
    y, p, r = np.radians([yaw_deg, pitch_deg, roll_deg])
    (cy, sy), (cp, sp), (cr, sr) = ((float(portable.cos(a)), float(portable.sin(a))) for a in (y, p, r))
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    Rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return portable.matmul(portable.matmul(Ry, Rx), Rz)


# ---- colour --------------------------------------------------------------------------------------
_XYZ_TO_SRGB = np.array([[3.2404542, -1.5371385, -0.4985314],
                         [-0.9692660, 1.8760108, 0.0415560],
                         [0.0556434, -0.2040259, 1.0572252]])


def kelvin_to_rgb(kelvin: float) -> np.ndarray:
    """(3,) linear sRGB of a black body at ``kelvin`` (Kang et al. 2002 Planckian xy), luminance 1."""
    T = float(np.clip(kelvin, 1667.0, 25000.0))
    if T <= 4000:
        x = -0.2661239e9 / T**3 - 0.2343589e6 / T**2 + 0.8776956e3 / T + 0.179910
    else:
        x = -3.0258469e9 / T**3 + 2.1070379e6 / T**2 + 0.2226347e3 / T + 0.240390
    if T <= 2222:
        y = -1.1063814 * x**3 - 1.34811020 * x**2 + 2.18555832 * x - 0.20219683
    elif T <= 4000:
        y = -0.9549476 * x**3 - 1.37418593 * x**2 + 2.09137015 * x - 0.16748867
    else:
        y = 3.0817580 * x**3 - 5.87338670 * x**2 + 3.75112997 * x - 0.37001483
    xyz = np.array([x / y, 1.0, (1.0 - x - y) / y])
    rgb = np.clip(_XYZ_TO_SRGB @ xyz, 0.0, None)
    return rgb / (0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2])


def linear_to_srgb8(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) linear float → (..., 3) uint8 sRGB (clipped)."""
    c = np.clip(rgb, 0.0, 1.0)
    s = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return np.round(s * 255.0).astype(np.uint8)
