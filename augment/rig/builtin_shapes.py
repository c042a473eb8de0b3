"""Expression blend shapes and identity modes of the built-in head, as smooth displacement fields.

Every shape is a (V, 3) delta in metres for weight 1. Left-side shapes (``_L``, ``Left``) are built
here; their right-side twins are exact mirror images (see ``mirror_delta`` in ``builtin``).
Eyelid shapes are differences of two eyelid poses of the skin grid (see ``builtin_skin.warp_lids``).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .builtin_face import lid_weight
from .builtin_mesh import HeadMesh, posed_head
from .builtin_parts import loop_angle
from .builtin_skin import EYE_CENTRE, MOUTH_HALF_WIDTH, MOUTH_Y, LidPose, grid_params, smoothstep

JAW_HINGE = np.array([0.0, -0.016, -0.002])
JAW_OPEN_DEG = 21.0
BROW_Y = float(EYE_CENTRE[1]) + 0.021
CORNER = np.array([MOUTH_HALF_WIDTH, MOUTH_Y, 0.080])


def _blob(p: np.ndarray, centre, sigma) -> np.ndarray:
    """(V,) anisotropic Gaussian falloff around ``centre`` with per-axis ``sigma`` (metres)."""
    return np.exp(-((((p - np.asarray(centre)) / np.asarray(sigma)) ** 2).sum(-1)))


class Fields:
    """Per-vertex masks the shapes are built from, computed once from the neutral head."""

    def __init__(self, mesh: HeadMesh) -> None:
        self.mesh = mesh
        self.p = mesh.vertices
        n = len(self.p)
        r = mesh.ranges
        self.skinlike = np.zeros(n)   # skin and things hanging off it (rims, lashes, mouth cavity)
        for k in ("skin", "rim_L", "rim_R", "lashes_L", "lashes_R", "cavity"):
            self.skinlike[r[k]] = 1.0
        self.lower = self._jaw_weights()
        theta, phi, _ = grid_params(mesh.grid)
        lid = np.zeros(n)
        s = r["skin"]
        lid[s] = np.maximum(lid_weight(theta, phi, 1.0), lid_weight(theta, phi, -1.0))
        for k in ("rim_L", "rim_R", "lashes_L", "lashes_R"):
            lid[r[k]] = 1.0
        self.not_lids = self.skinlike * (1.0 - 0.85 * lid)
        x, y = self.p[:, 0], self.p[:, 1]
        front = smoothstep(0.0, 0.05, self.p[:, 2])
        self.mouth = np.exp(-((x / 0.034) ** 4) - ((y - MOUTH_Y) / 0.02) ** 2) * front * self.skinlike
        self.lips = np.exp(-((x / 0.029) ** 4) - ((y - MOUTH_Y) / 0.011) ** 2) * front * self.skinlike

    def _jaw_weights(self) -> np.ndarray:
        """(V,) how much each vertex follows the mandible (1 = lower lip, chin, lower teeth, tongue)."""
        mesh, p = self.mesh, self.p
        w = np.zeros(len(p))
        grid = mesh.grid
        theta, phi, _ = grid_params(grid)
        phi_m = 0.5 * (grid.phi[grid.mouth_seam] + grid.phi[grid.mouth_seam + 1])
        skin = mesh.ranges["skin"]
        rows = grid_params(grid)[2]
        dv = (phi - phi_m) * 0.11                                 # ~metres above the lip line
        corner_x = abs(p[grid.index(grid.mouth_seam, grid.mouth_cols[1]), 0])
        # inside the slit each lip follows its own jaw; towards the corners and beyond, a smooth step
        beyond = smoothstep(corner_x - 0.010, corner_x, np.abs(p[skin, 0]))
        side = (rows > grid.mouth_seam).astype(float)
        w[skin] = (1.0 - beyond) * side + beyond * (0.5 - 0.5 * np.tanh(dv / 0.010))
        w[skin] *= smoothstep(-0.035, 0.015, p[skin, 2]) * smoothstep(-0.150, -0.105, p[skin, 1])
        n = len(mesh.loops["mouth"])
        cav = mesh.ranges["cavity"]
        psi = np.tile(loop_angle(n // 2), 5)
        w[cav[:-1]] = 0.5 - 0.5 * np.tanh(np.sin(psi) / 0.25)
        w[cav[-1]] = 0.5
        for k in ("teeth_lower", "gums_lower", "tongue"):
            w[mesh.ranges[k]] = 1.0
        return w


def _rotate_x(v: np.ndarray, deg: np.ndarray) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.stack([v[:, 0], v[:, 1] * c - v[:, 2] * s, v[:, 1] * s + v[:, 2] * c], 1)


def _rotate_y(v: np.ndarray, deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.stack([v[:, 0] * c + v[:, 2] * s, v[:, 1], -v[:, 0] * s + v[:, 2] * c], 1)


# ---- expressions -----------------------------------------------------------------------------------
def jaw_open(f: Fields) -> np.ndarray:
    """Mandible rotates down about the hinge and slides a little forward (condyle translation)."""
    rel = f.p - JAW_HINGE
    moved = _rotate_x(rel, f.lower * JAW_OPEN_DEG) + JAW_HINGE
    return moved - f.p + f.lower[:, None] * np.array([0.0, 0.0, 0.0035])


def _eye_look(f: Fields, pitch: float, yaw: float, lids: LidPose) -> np.ndarray:
    d = np.zeros_like(f.p)
    idx = f.mesh.ranges["eye_L"]
    rel = f.p[idx] - EYE_CENTRE
    d[idx] = _rotate_y(_rotate_x(rel, np.full(len(idx), -pitch)), yaw) - rel
    if lids != LidPose():
        d += posed_head(f.mesh, lids) - f.p
    return d


def _lids(f: Fields, pose: LidPose) -> np.ndarray:
    return posed_head(f.mesh, pose) - f.p


def _left_corner(f: Fields, move, sigma=(0.020, 0.016, 0.03), centre=CORNER) -> np.ndarray:
    return (_blob(f.p, centre, sigma) * f.skinlike)[:, None] * np.asarray(move)


def _smile(f: Fields) -> np.ndarray:
    cheek = _blob(f.p, (0.040, MOUTH_Y + 0.028, 0.07), (0.018, 0.016, 0.04)) * f.not_lids
    return _left_corner(f, (0.0075, 0.0105, -0.0040)) + cheek[:, None] * np.array([0.001, 0.0040, 0.0018])


def _cheek_puff(f: Fields) -> np.ndarray:
    g = _blob(f.p, (0.045, MOUTH_Y + 0.006, 0.06), (0.020, 0.022, 0.05)) * f.skinlike
    out = f.p * np.array([1.0, 0.0, 0.6])
    out /= np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-9)
    return g[:, None] * out * 0.010


def _lip_part(f: Fields, upper: bool, side: float | None, move) -> np.ndarray:
    w = f.lips * ((1.0 - f.lower) if upper else f.lower)
    if side is not None:
        w = w * smoothstep(-0.006, 0.012, side * f.p[:, 0])
    return w[:, None] * np.asarray(move)


def _mouth_close(f: Fields) -> np.ndarray:
    jaw = jaw_open(f)
    lower = -0.62 * jaw * (f.lips * f.lower)[:, None]
    mid_drop = jaw[np.argmax(f.lips * f.lower)]
    upper = 0.38 * mid_drop[None, :] * (f.lips * (1.0 - f.lower))[:, None]
    return lower + upper


def _brow(f: Fields, centre_x: float, sigma_x: float, move) -> np.ndarray:
    g = _blob(f.p, (centre_x, BROW_Y, 0.07), (sigma_x, 0.020, 0.06)) * f.not_lids
    return g[:, None] * np.asarray(move)


def _funnel(f: Fields) -> np.ndarray:
    m = f.mouth[:, None]
    open_ = _lip_part(f, True, None, (0.0, 0.0030, 0.0)) + _lip_part(f, False, None, (0.0, -0.0040, 0.0))
    return m * np.array([0.0, 0.0, 0.0065]) - m * f.p * np.array([0.22, 0.0, 0.0]) + open_


def left_expressions() -> dict[str, Callable[[Fields], np.ndarray]]:
    """Name → builder for shapes without a side and for the left side of sided ones."""
    L = LidPose
    return {
        "jawOpen": jaw_open,
        "jawForward": lambda f: f.lower[:, None] * np.array([0.0, 0.0, 0.0065]),
        "jawLeft": lambda f: f.lower[:, None] * np.array([0.0085, 0.0, 0.0]),
        "mouthClose": _mouth_close,
        "mouthFunnel": _funnel,
        "mouthPucker": lambda f: f.mouth[:, None] * (np.array([0.0, 0.0, 0.0085]) - f.p * np.array([0.36, 0.0, 0.0])),
        "mouthLeft": lambda f: f.mouth[:, None] * np.array([0.0075, 0.0, -0.001]),
        "mouthRollLower": lambda f: _lip_part(f, False, None, (0.0, 0.0025, -0.0045)),
        "mouthRollUpper": lambda f: _lip_part(f, True, None, (0.0, -0.0022, -0.0040)),
        "mouthShrugLower": lambda f: _lip_part(f, False, None, (0.0, 0.0035, 0.0015))
        + (_blob(f.p, (0, MOUTH_Y - 0.035, 0.08), (0.02, 0.015, 0.04)) * f.skinlike)[:, None] * np.array([0, 0.003, 0.001]),
        "mouthShrugUpper": lambda f: _lip_part(f, True, None, (0.0, 0.0030, 0.0005)),
        "eyeBlink_L": lambda f: _lids(f, L(upper_l=1.0)),
        "eyeWide_L": lambda f: _lids(f, L(upper_l=-0.32, lower_l=-0.12)),
        "eyeSquint_L": lambda f: _lids(f, L(upper_l=0.0, lower_l=0.45)),
        "eyeLookUp_L": lambda f: _eye_look(f, 22.0, 0.0, L(lower_l=-0.05)),
        "eyeLookDown_L": lambda f: _eye_look(f, -24.0, 0.0, L(lower_l=-0.08)),
        "eyeLookIn_L": lambda f: _eye_look(f, 0.0, -26.0, L()),
        "eyeLookOut_L": lambda f: _eye_look(f, 0.0, 26.0, L()),
        "mouthSmile_L": _smile,
        "mouthFrown_L": lambda f: _left_corner(f, (0.0005, -0.0065, -0.0008)),
        "mouthDimple_L": lambda f: _left_corner(f, (0.0030, 0.0005, -0.0045)),
        "mouthStretch_L": lambda f: _left_corner(f, (0.0060, -0.0040, -0.0020), sigma=(0.022, 0.02, 0.03)),
        "mouthPress_L": lambda f: _lip_part(f, True, 1.0, (0, -0.0012, -0.0012)) + _lip_part(f, False, 1.0, (0, 0.0014, -0.0012)),
        "mouthLowerDown_L": lambda f: _lip_part(f, False, 1.0, (0.0, -0.0060, -0.0010)),
        "mouthUpperUp_L": lambda f: _lip_part(f, True, 1.0, (0.0, 0.0050, 0.0010)),
        "browInnerUp_L": lambda f: _brow(f, 0.014, 0.014, (0.0, 0.0075, 0.0005)),
        "browDown_L": lambda f: _brow(f, 0.026, 0.024, (-0.0020, -0.0055, 0.0010)),
        "browOuterUp_L": lambda f: _brow(f, 0.046, 0.016, (0.0, 0.0075, 0.0)),
        "cheekPuff_L": _cheek_puff,
        "cheekSquint_L": lambda f: (_blob(f.p, (0.042, EYE_CENTRE[1] - 0.024, 0.07), (0.016, 0.012, 0.04)) * f.not_lids)[:, None]
        * np.array([0.0, 0.0030, 0.0010]),
        "noseSneer_L": lambda f: (_blob(f.p, (0.013, -0.032, 0.1), (0.009, 0.012, 0.05)) * f.skinlike)[:, None]
        * np.array([0.0005, 0.0040, 0.0008]),
    }


# ---- identity --------------------------------------------------------------------------------------
def identity_fields(f: Fields) -> list[tuple[str, np.ndarray]]:
    """(name, (V, 3) delta per unit N(0, 1) weight) for each identity mode."""
    p = f.p
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    front = smoothstep(0.0, 0.05, z)
    ex = float(EYE_CENTRE[1])

    eyes = np.zeros_like(p)
    for sign in (1.0, -1.0):
        eyes[:, 0] += sign * 0.0022 * _blob(p * np.array([sign, 1, 1]), EYE_CENTRE, (0.016, 0.016, 0.05)) * (sign * x > 0)
    lips = f.lips * f.skinlike
    cheek = sum(_blob(p, (s * 0.047, ex - 0.026, 0.06), (0.016, 0.014, 0.04)) for s in (1.0, -1.0))
    outward = p * np.array([1.0, 0.0, 0.5]) / np.maximum(np.linalg.norm(p * np.array([1, 0, 0.5]), axis=1, keepdims=True), 1e-9)
    modes = [
        ("head_width", np.stack([0.040 * x, 0 * x, 0 * x], 1)),
        ("head_length", np.stack([0 * x, 0 * x, 0.07 * z * smoothstep(0.02, -0.04, z)], 1)),
        ("cranium_height", np.stack([0 * x, 0.10 * np.clip(y - 0.03, 0, None), 0 * x], 1)),
        ("face_length", np.stack([0 * x, -0.055 * np.clip(ex - y, 0, 0.125) * smoothstep(-0.02, 0.03, z), 0 * x], 1)),
        ("jaw_width", np.stack([0.09 * x * np.exp(-((y + 0.085) / 0.035) ** 2) * smoothstep(-0.06, 0.0, z), 0 * x, 0 * x], 1)),
        ("chin", (_blob(p, (0, MOUTH_Y - 0.040, 0.09), (0.022, 0.018, 0.05)))[:, None] * np.array([0, -0.0020, 0.0045])),
        ("nose_length", (_blob(p, (0, -0.030, 0.11), (0.011, 0.016, 0.04)) * f.skinlike)[:, None]
         * np.array([0, -0.0025, 0.0035])),
        ("nose_width", (0.22 * x * _blob(p, (0, -0.037, 0.1), (0.022, 0.012, 0.05)) * f.skinlike)[:, None]
         * np.array([1.0, 0, 0])),
        ("eye_spacing", eyes),
        ("lip_fullness", lips[:, None] * np.stack([0 * x, 0.14 * (y - MOUTH_Y), 0 * x + 0.0016], 1)),
        ("cheekbones", (cheek * f.not_lids)[:, None] * outward * 0.0035),
        ("forehead_slope", np.stack([0 * x, 0 * x, -0.06 * np.clip(y - 0.035, 0, None) * front], 1)),
        ("brow_ridge", (sum(_blob(p, (s * 0.03, BROW_Y, 0.09), (0.02, 0.009, 0.04)) for s in (1.0, -1.0)) * f.not_lids)[:, None]
         * np.array([0, 0.0004, 0.0018])),
        ("mouth_width", (f.mouth * 0.10 * x)[:, None] * np.array([1.0, 0, 0])),
    ]
    return modes
