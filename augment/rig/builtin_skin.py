"""Skin of the built-in head: a (θ, φ) grid over a star-shaped head with analytic facial features.

The skin is one grid of columns (azimuth θ about the vertical axis, θ = 0 looks down +z, θ > 0 towards
+x, the subject's left) and rows (elevation φ, top to bottom) closed by a pole at the crown and one at
the bottom of the neck. Three slits are cut along duplicated "seam" rows: the mouth and the two eyes.
A parameter-space warp pulls the seam rows apart into an almond (the eyes) or leaves them touching
(the lips); eyelid closure is the same warp with other amounts, so blinks keep the grid's topology.

Surface: the radius along each grid direction comes from a smooth union of superellipsoids (cranium,
face, neck) found by bisection, plus radial feature offsets (nose, lips, brows, cheekbones, chin, ears,
eye sockets) and, around each eye, a blend onto a sphere just outside the eyeball (the eyelids).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# ---- layout constants (metres / radians) -----------------------------------------------------------
N_COLUMNS = 96           # even, so that θ = 0 and θ = π are columns (the mirror plane)
N_ROWS = 66              # rows between the poles, seams included
SEAM_GAP = 1.5e-4        # radians between the two rows of a seam
EYE_CENTRE = np.array([0.0325, 0.006, 0.0615])   # left eyeball centre; the right one is mirrored
EYE_RADIUS = 0.0120
LID_GAP = 0.0014         # lid skin sits this far outside the eyeball
MOUTH_Y = -0.066         # height of the lip line on the face
MOUTH_RADIUS = 0.1168    # distance from the origin to the middle of the lip line (sets the seam's elevation)
MOUTH_CORNER_DROP = 0.012  # the lip line dips this much (rad) at the corners, where the face is closer
MOUTH_HALF_WIDTH = 0.0255
EYE_CANTHUS_REACH = 0.86  # canthi lie this fraction of the lid sphere's angular radius from its centre
EYE_OPEN_UP = 0.068      # upper lid warp amplitude (rad) at the middle of the eye
EYE_OPEN_DOWN = 0.056    # lower lid warp amplitude (rad)
EYE_TILT = 0.010         # lateral canthus higher than the medial one (rad)
LID_FALLOFF_UP = 0.20    # rows above the seam follow the upper lid over this many radians
LID_FALLOFF_DOWN = 0.15
BLINK_SHUT = 0.90        # fraction of the lower-lid amplitude the upper lid travels past the seam


def smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    """Hermite step from 0 (x ≤ e0) to 1 (x ≥ e1); e0 > e1 gives the falling step."""
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def gauss(x: np.ndarray, c: float, w: float) -> np.ndarray:
    return np.exp(-(((x - c) / w) ** 2))


def direction(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """(..., 3) unit vectors for azimuth θ (0 → +z, π/2 → +x) and elevation φ (π/2 → +y)."""
    c = np.cos(phi)
    return np.stack([c * np.sin(theta), np.sin(phi), c * np.cos(theta)], axis=-1)


# ---- grid topology ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class SkinGrid:
    """Topology of the skin grid. Vertex 0 is the crown pole, then rows × columns, then the neck pole."""

    theta: np.ndarray          # (C,) column azimuths, theta[0] = -π, theta[C/2] = 0, mirror-symmetric
    phi: np.ndarray            # (R,) row elevations, top to bottom
    eye_seam: int              # upper row of the eye seam; the lower row is eye_seam + 1
    mouth_seam: int            # upper row of the mouth seam
    eye_cols: tuple[int, int]  # left eye inner / outer canthus columns
    mouth_cols: tuple[int, int]  # right / left mouth corner columns

    @property
    def n_vertices(self) -> int:
        return self.theta.size * self.phi.size + 2

    def index(self, row: np.ndarray | int, col: np.ndarray | int) -> np.ndarray:
        return 1 + np.asarray(row) * self.theta.size + np.mod(col, self.theta.size)

    def mirror_column(self, col: np.ndarray | int) -> np.ndarray:
        return np.mod(-np.asarray(col), self.theta.size)


def _quantiles(density: np.ndarray, grid: np.ndarray, n: int) -> np.ndarray:
    """n points spread over ``grid`` with spacing inversely proportional to ``density``."""
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(grid))])
    return np.interp(np.linspace(0.0, cum[-1], n), cum, grid)


def _column_azimuths() -> np.ndarray:
    half = np.linspace(0.0, np.pi, 2001)
    dens = 1.0 + 2.4 * np.exp(-((half / 0.85) ** 4)) + 0.9 * gauss(half, 1.66, 0.22)
    pos = _quantiles(dens, half, N_COLUMNS // 2 + 1)           # 0 … π
    return np.concatenate([-pos[::-1], pos[1:-1]])              # -π … just below π


def eye_centre_direction() -> tuple[float, float]:
    """(θ, φ) of the left eyeball centre seen from the origin."""
    x, y, z = EYE_CENTRE
    return float(np.arctan2(x, z)), float(np.arctan2(y, np.hypot(x, z)))


def _row_elevations(phi_eye: float, phi_mouth: float) -> tuple[np.ndarray, int, int]:
    grid = np.linspace(np.pi / 2, -np.pi / 2, 4001)[1:-1]
    dens = (1.0 + 2.6 * np.exp(-(((grid + 0.26) / 0.68) ** 4)) + 1.6 * gauss(grid, phi_mouth, 0.12)
            + 1.0 * gauss(grid, phi_eye, 0.10) + 1.0 * gauss(grid, phi_mouth + 0.17, 0.06)
            + 1.2 * gauss(grid, -1.22, 0.16))   # the rounded cut at the bottom of the neck
    segments = [(np.pi / 2, phi_eye), (phi_eye, phi_mouth), (phi_mouth, -np.pi / 2)]
    weights = []
    for a, b in segments:
        m = (grid <= a) & (grid >= b)
        weights.append(np.trapezoid(dens[m], -grid[m]))
    counts = np.round(np.array(weights) / sum(weights) * (N_ROWS - 1)).astype(int)
    rows = []
    for (a, b), n in zip(segments, counts):
        m = (grid <= a) & (grid >= b)
        seg = _quantiles(dens[m][::-1], grid[m][::-1], n + 1)[::-1]   # a … b (descending)
        rows.append(seg)
    top = rows[0][1:-1]                      # exclude the pole and the eye line
    mid = rows[1][1:-1]
    low = rows[2][1:-1]
    g = SEAM_GAP / 2
    phi = np.concatenate([top, [phi_eye + g, phi_eye - g], mid, [phi_mouth + g, phi_mouth - g], low])
    eye_seam = top.size
    mouth_seam = eye_seam + 2 + mid.size
    return phi, eye_seam, mouth_seam


def make_grid() -> SkinGrid:
    theta = _column_azimuths()
    th_e, ph_e = eye_centre_direction()
    phi_m = float(np.arcsin(MOUTH_Y / MOUTH_RADIUS))
    phi, eye_seam, mouth_seam = _row_elevations(ph_e, phi_m)
    reach = EYE_CANTHUS_REACH * np.arcsin(1.35 * (EYE_RADIUS + LID_GAP) / np.hypot(EYE_CENTRE[0], EYE_CENTRE[2]))
    cols = [int(np.argmin(np.abs(theta - (th_e + s * reach)))) for s in (-1.0, 1.0)]
    mouth = int(np.argmin(np.abs(theta - np.arctan2(MOUTH_HALF_WIDTH, 0.092))))
    c0 = N_COLUMNS // 2
    return SkinGrid(theta=theta, phi=phi, eye_seam=eye_seam, mouth_seam=mouth_seam,
                    eye_cols=(cols[0], cols[1]), mouth_cols=(2 * c0 - mouth, mouth))


def grid_params(grid: SkinGrid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-vertex (θ, φ) before warping and the row index (-1 crown pole, R neck pole)."""
    th, ph = np.meshgrid(grid.theta, grid.phi)
    rows = np.repeat(np.arange(grid.phi.size), grid.theta.size)
    theta = np.concatenate([[0.0], th.ravel(), [0.0]])
    phi = np.concatenate([[np.pi / 2], ph.ravel(), [-np.pi / 2]])
    return theta, phi, np.concatenate([[-1], rows, [grid.phi.size]])


def grid_polygons(grid: SkinGrid) -> tuple[np.ndarray, np.ndarray]:
    """Outward (CCW) quads (Q, 4) and pole triangles (T, 3) with the three slits left open."""
    C, R = grid.theta.size, grid.phi.size
    i = np.arange(C)
    quads = []
    for j in range(R - 1):
        keep = np.ones(C, dtype=bool)
        if j == grid.eye_seam:
            a, b = grid.eye_cols
            keep[a:b] = False
            keep[grid.mirror_column(b) : grid.mirror_column(a)] = False
        if j == grid.mouth_seam:
            a, b = grid.mouth_cols
            keep[a:b] = False
        q = np.stack([grid.index(j, i), grid.index(j + 1, i), grid.index(j + 1, i + 1), grid.index(j, i + 1)], 1)
        quads.append(q[keep])
    top = np.stack([np.zeros(C, int), grid.index(0, i), grid.index(0, i + 1)], 1)
    bottom = np.full(C, grid.n_vertices - 1)
    bot = np.stack([bottom, grid.index(R - 1, i + 1), grid.index(R - 1, i)], 1)
    return np.concatenate(quads).astype(np.int64), np.concatenate([top, bot]).astype(np.int64)


def warp_mouth(grid: SkinGrid, theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Elevations (V,) bent so the lip line stays level towards the corners (rows keep their order)."""
    a, b = grid.mouth_cols
    s = theta / grid.theta[b]
    phi_m = 0.5 * (grid.phi[grid.mouth_seam] + grid.phi[grid.mouth_seam + 1])
    bend = -MOUTH_CORNER_DROP * np.minimum(s * s, 1.0) * smoothstep(2.2, 1.0, np.abs(s))
    fall = smoothstep(0.16, 0.0, np.abs(phi - phi_m))
    return phi + bend * fall


# ---- eyelid warp -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class LidPose:
    """Eyelid pose of both eyes (``_l`` = subject's left, +x)."""

    upper_l: float = 0.0
    """Upper lid closure: 0 neutral, 1 shut onto the lower lid, < 0 opened wider."""
    lower_l: float = 0.0
    """Lower lid rise as a fraction of its neutral opening (squint); < 0 lowers it."""
    upper_r: float = 0.0
    """As ``upper_l`` for the right eye."""
    lower_r: float = 0.0
    """As ``lower_l`` for the right eye."""


def _eye_span(grid: SkinGrid) -> tuple[float, float]:
    a, b = grid.eye_cols
    return 0.5 * (grid.theta[a] + grid.theta[b]), 0.5 * (grid.theta[b] - grid.theta[a])


def warp_lids(grid: SkinGrid, theta: np.ndarray, phi: np.ndarray, pose: LidPose) -> np.ndarray:
    """Warped elevations (V,) that open the eye seams into almonds (or close them for a blink)."""
    centre, half = _eye_span(grid)
    phi_e = 0.5 * (grid.phi[grid.eye_seam] + grid.phi[grid.eye_seam + 1])
    out = phi.copy()
    for sign, upper, lower in ((1.0, pose.upper_l, pose.lower_l), (-1.0, pose.upper_r, pose.lower_r)):
        s = (sign * theta - centre) / half                    # -1 medial canthus … +1 lateral
        inside = np.clip(1.0 - s * s, 0.0, None)
        h_up = EYE_OPEN_UP * inside ** 0.62 * (1.0 - 0.10 * s)
        h_lo = EYE_OPEN_DOWN * inside ** 0.85 * (1.0 + 0.12 * s)
        tilt = EYE_TILT * s * smoothstep(2.0, 1.0, np.abs(s))
        amp_up = (1.0 - upper) * h_up - upper * BLINK_SHUT * h_lo
        amp_lo = -(1.0 - lower) * h_lo
        t_up = (phi - phi_e) / LID_FALLOFF_UP
        t_lo = (phi_e - phi) / LID_FALLOFF_DOWN
        fall_up = smoothstep(1.0, 0.0, t_up) * (t_up >= 0)
        fall_lo = smoothstep(1.0, 0.0, t_lo) * (t_lo > 0)
        side = (np.abs(s) < 2.5) & (sign * theta > 0)
        out = out + side * (fall_up * (amp_up + tilt) + fall_lo * (amp_lo + tilt))
    return out
