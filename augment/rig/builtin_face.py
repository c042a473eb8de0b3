"""Surface of the built-in head's skin: base head radius by bisection plus radial facial features.

All functions are pure: (θ, φ) directions in, radii or points in metres out.
"""

from __future__ import annotations

import numpy as np

from .builtin_skin import (EYE_CANTHUS_REACH, EYE_CENTRE, EYE_OPEN_DOWN, EYE_OPEN_UP, EYE_RADIUS, LID_GAP,
                           eye_centre_direction, MOUTH_HALF_WIDTH, MOUTH_Y, LidPose, SkinGrid,
                           direction, gauss, grid_params, smoothstep, warp_lids, warp_mouth)

# Base volumes: (centre, semi-axes, exponents per axis) of superellipsoids, smooth-unioned.
CRANIUM = (np.array([0.0, 0.014, -0.010]), np.array([0.0755, 0.100, 0.099]), np.array([2.35, 2.2, 2.2]))
FACE = (np.array([0.0, -0.048, 0.018]), np.array([0.065, 0.068, 0.075]), np.array([2.15, 4.0, 2.4]))
NECK = (np.array([0.0, -0.020]), np.array([0.056, 0.053]))   # (x, z) axis centre, (x, z) radii
NECK_BOTTOM = -0.190
EYE_Y = float(EYE_CENTRE[1])
LID_AXES = (EYE_RADIUS + LID_GAP) * np.array([1.35, 1.06, 1.0])   # eyelids lie on this ellipsoid
LID_CREASE = 0.0025   # smooth-max width where the lids meet the eye socket
LID_FOLD = 0.0009     # depth of the upper-lid crease groove


def _superellipsoid(p: np.ndarray, centre: np.ndarray, axes: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Pseudo signed distance (m) of points (..., 3) to a superellipsoid with exponents ``n`` per axis."""
    q = np.abs((p - centre) / axes)
    return ((q ** n).sum(-1) ** (1.0 / n.mean()) - 1.0) * axes.min()


def _smooth_union(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1.0 - h) + a * h - k * h * (1.0 - h)


def head_sdf(p: np.ndarray) -> np.ndarray:
    """(...,) pseudo signed distance of the featureless head + neck (negative inside)."""
    d = _smooth_union(_superellipsoid(p, *CRANIUM), _superellipsoid(p, *FACE), 0.030)
    (cx, cz), (rx, rz) = NECK
    neck = (np.hypot(p[..., 0] / rx, (p[..., 2] - cz) / rz) - 1.0) * rz
    neck = np.maximum(neck, p[..., 1] + 0.02)
    d = _smooth_union(d, neck, 0.018)
    return -_smooth_union(-d, p[..., 1] - NECK_BOTTOM, 0.02)   # rounded cut at the bottom of the neck


def base_radius(dirs: np.ndarray, iters: int = 26) -> np.ndarray:
    """(V,) distance from the origin to the featureless head along unit ``dirs`` (V, 3)."""
    lo = np.full(dirs.shape[0], 0.01)
    hi = np.full(dirs.shape[0], 0.40)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        inside = head_sdf(dirs * mid[:, None]) < 0
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    return 0.5 * (lo + hi)


# ---- facial features (radial offsets, metres) -----------------------------------------------------
def _nose(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    top, tip, base = EYE_Y + 0.004, -0.0265, -0.0425
    t = np.clip((top - y) / (top - tip), 0.0, 1.0)
    profile = 0.0045 + 0.0195 * t ** 1.25
    profile = profile * smoothstep(base - 0.0015, tip - 0.002, y) ** 0.55
    profile = profile * smoothstep(top + 0.022, top - 0.004, y) + 0.0035 * gauss(y, tip - 0.001, 0.006)
    width = 0.0085 + 0.0035 * t + 0.006 * smoothstep(tip + 0.008, base, y)
    u = np.clip(np.abs(x) / width, 0.0, 1.0)
    body = profile * (1.0 - u ** 2.4) ** 2.2   # rounded dorsum, soft shoulders
    alar = 0.0075 * np.exp(-(((np.abs(x) - 0.0165) / 0.0062) ** 2 + ((y - base - 0.0045) / 0.0062) ** 2))
    groove = -0.0012 * np.exp(-((np.hypot(np.abs(x) - 0.0165, (y - base - 0.0045) * 1.1) - 0.0068) / 0.0018) ** 2)
    nostril = -0.0035 * np.exp(-(((np.abs(x) - 0.0068) / 0.0028) ** 2 + ((y - base - 0.0012) / 0.0022) ** 2))
    return body + alar + groove * (y < base + 0.012) + nostril


def lip_borders(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Heights (m) of the upper and lower vermilion borders above / below the lip line at ``x``."""
    ax = np.clip(np.abs(x) / MOUTH_HALF_WIDTH, 0.0, 1.0)
    border_u = 0.0085 * (1.0 - 0.5 * ax ** 2) + 0.0010 * gauss(np.abs(x), 0.0055, 0.003)
    border_l = 0.0100 * (1.0 - 0.55 * ax ** 2)
    return border_u, border_l


def lip_mask(x: np.ndarray, y: np.ndarray, above: np.ndarray) -> np.ndarray:
    """(V,) bool: red of the lips; ``above`` tells upper-lip rows from lower-lip rows at the lip line."""
    border_u, border_l = lip_borders(x)
    taper = np.sqrt(np.clip(1.0 - (np.abs(x) / (MOUTH_HALF_WIDTH * 0.97)) ** 2, 0.0, 1.0)) ** 0.5
    up = y - MOUTH_Y
    inside = np.abs(x) < MOUTH_HALF_WIDTH * 0.97
    return inside & np.where(above, (up > -0.003) & (up < border_u * taper), (up < 0.003) & (-up < border_l * taper))


def _lips(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    ax = np.abs(x) / MOUTH_HALF_WIDTH
    fade = smoothstep(1.08, 0.35, ax)
    up = y - MOUTH_Y
    border_u, border_l = lip_borders(x)
    upper = 0.0042 * gauss(up, 0.45 * border_u, 0.55 * border_u) * (up >= 0)
    lower = 0.0042 * gauss(-up, 0.50 * border_l, 0.60 * border_l) * (up < 0)
    crease = -0.0020 * gauss(up, 0.0, 0.0016)
    above = smoothstep(0.022, border_u, up) * (up > border_u)
    # philtrum: two soft columns from the cupid's bow up to the nose, a shallow dip between them
    philtrum = above * (0.0014 * gauss(x, 0.0, 0.012) + 0.0007 * gauss(np.abs(x), 0.0052, 0.0018)
                        - 0.0005 * gauss(x, 0.0, 0.0022))
    vermilion_edge = 0.0006 * gauss(up, border_u, 0.0009) * fade   # the white roll along the upper lip
    groove = -0.0022 * gauss(-up, border_l + 0.0075, 0.0045) * gauss(x, 0.0, 0.018)
    modiolus = -0.0018 * np.exp(-(((np.abs(x) - MOUTH_HALF_WIDTH) / 0.005) ** 2 + (up / 0.006) ** 2))
    return fade * (upper + lower + crease) + philtrum + vermilion_edge + groove + modiolus


def _brows_cheeks_chin(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    ax = np.abs(x)
    brow_y = EYE_Y + 0.019 + 0.0035 * (1.0 - ((ax - 0.032) / 0.03) ** 2)
    brow = 0.0042 * gauss(y, brow_y, 0.008) * smoothstep(0.066, 0.040, ax) * smoothstep(0.0, 0.012, ax)
    glabella = 0.0030 * np.exp(-((x / 0.012) ** 2 + ((y - EYE_Y - 0.014) / 0.010) ** 2))
    cheekbone = 0.0065 * np.exp(-(((ax - 0.047) / 0.018) ** 2 + ((y - EYE_Y + 0.026) / 0.013) ** 2))
    hollow = -0.0030 * np.exp(-(((ax - 0.054) / 0.013) ** 2 + ((y - MOUTH_Y - 0.004) / 0.016) ** 2))
    apple = 0.0045 * np.exp(-(((ax - 0.034) / 0.014) ** 2 + ((y - EYE_Y + 0.038) / 0.014) ** 2))
    # nasolabial fold: a shallow groove from the side of the nose to beyond the mouth corner
    t = np.clip((EYE_Y - 0.048 - y) / 0.030, 0.0, 1.0)
    fold_x = 0.020 + 0.011 * t
    fold = (-0.0016 * gauss(ax, fold_x, 0.0028) * smoothstep(-0.05, -0.045, -y + EYE_Y - 0.046)
            * smoothstep(MOUTH_Y - 0.018, MOUTH_Y - 0.004, y))
    cheekbone = cheekbone + apple + fold
    chin = 0.0060 * np.exp(-((x / 0.014) ** 2 + ((y - MOUTH_Y + 0.036) / 0.011) ** 2))
    socket = -0.015 * np.exp(-(((ax - EYE_CENTRE[0]) / 0.019) ** 2 + ((y - EYE_Y + 0.001) / 0.0135) ** 2))
    return brow + glabella + cheekbone + hollow + chin + socket


def _ears(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Radial relief of the ears: a shell that stands out most towards its back rim, a helix rim,
    a concha bowl in front and a tragus; the back slopes down to the head (no overhang is possible)."""
    a = (np.abs(theta) - 1.64) * 0.078                 # towards the back of the head
    b = (phi + 0.10) * 0.078                           # up
    a, b = a * 0.966 - b * 0.259, a * 0.259 + b * 0.966   # tilt the ear back by 15°
    u, w = a / 0.0165, b / 0.031
    q = np.hypot(u, w)
    shell = 0.004 + 0.012 * smoothstep(-0.9, 0.55, u) * smoothstep(-1.0, -0.55, w)
    edge = np.where(u > 0.0, smoothstep(1.05, 0.55, q), smoothstep(1.0, 0.75, q))
    rim = 0.0025 * gauss(q, 0.80, 0.09) * smoothstep(-0.6, 0.0, u + w)
    concha = -0.0050 * np.exp(-(((u + 0.15) / 0.38) ** 2 + ((w + 0.06) / 0.30) ** 2))
    tragus = 0.0030 * np.exp(-(((u + 0.78) / 0.16) ** 2 + ((w + 0.05) / 0.15) ** 2))
    return edge * np.maximum(shell + rim + concha + tragus, 0.0)


def _lid_radius(dirs: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(V,) outer hit distance of the rays ``dirs`` with the lid ellipsoid around ``centre``.

    Rays that miss get their closest approach, 3 cm deeper, so a smooth max with the face ignores them."""
    ax = LID_AXES
    d = dirs / ax
    c = centre / ax
    a = (d * d).sum(1)
    b = d @ c
    disc = b * b - a * (c @ c - 1.0)
    t = (b + np.sqrt(np.clip(disc, 0.0, None))) / a
    return t - 0.03 * smoothstep(0.0, -1e-5, disc)


def lid_weight(theta: np.ndarray, phi: np.ndarray, side: float) -> np.ndarray:
    """(V,) 1 near the eye on ``side`` (+1 left, -1 right), 0 well away from it."""
    c = EYE_CENTRE * np.array([side, 1.0, 1.0])
    th_c = np.arctan2(c[0], c[2])
    ph_c = np.arctan2(c[1], np.hypot(c[0], c[2]))
    q = ((theta - th_c) / 0.36) ** 2 + ((phi - ph_c) / 0.26) ** 2
    return smoothstep(1.0, 0.6, q)


def lid_band(theta: np.ndarray, phi: np.ndarray, side: float) -> np.ndarray:
    """(V,) 1 over the eye opening and the lid skin just round it, which lie on the lid ellipsoid."""
    th_e, ph_e = eye_centre_direction()
    reach = EYE_CANTHUS_REACH * np.arcsin(LID_AXES[0] / np.hypot(EYE_CENTRE[0], EYE_CENTRE[2]))
    s = (side * theta - th_e) / (reach * 1.12)
    # the band hugs the almond: tall over the middle of the eye, thin at the canthi, where the face
    # stands far in front of the lid ellipsoid (a tall band there would sink the closed lid into a pit)
    inside = np.clip(1.0 - (s * 1.12) ** 2, 0.0, 1.0)
    up = EYE_OPEN_UP * inside ** 0.62 + 0.045 * (1.0 - 0.75 * np.clip(s * s, 0, 1))
    down = EYE_OPEN_DOWN * inside ** 0.85 + 0.035 * (1.0 - 0.75 * np.clip(s * s, 0, 1))
    t = np.where(phi > ph_e, (phi - ph_e) / up, (ph_e - phi) / down)
    q = s ** 4 + t ** 2
    return smoothstep(1.0, 0.55, q) * (side * theta > 0)


def _lid_fold(theta: np.ndarray, phi: np.ndarray, side: float) -> np.ndarray:
    """(V,) 0..1 groove of the upper-lid crease, an arc a little above the lid band."""
    th_e, ph_e = eye_centre_direction()
    reach = EYE_CANTHUS_REACH * np.arcsin(LID_AXES[0] / np.hypot(EYE_CENTRE[0], EYE_CENTRE[2]))
    s = (side * theta - th_e) / (reach * 1.05)
    arc = ph_e + (EYE_OPEN_UP + 0.050) * np.sqrt(np.clip(1.0 - s * s, 0.0, 1.0))
    return gauss(phi, arc, 0.018) * smoothstep(1.0, 0.6, np.abs(s)) * (side * theta > 0)


def _smooth_max(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    return -_smooth_union(-a, -b, k)


def skin_surface(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """(V, 3) skin points along the (warped) grid directions."""
    dirs = direction(theta, phi)
    r0 = base_radius(dirs)
    p0 = dirs * r0[:, None]
    x, y = p0[:, 0], p0[:, 1]
    front = smoothstep(0.25, 0.65, dirs[:, 2])
    r = r0 + front * (_nose(x, y) + _lips(x, y) + _brows_cheeks_chin(x, y)) + _ears(theta, phi)
    for side in (1.0, -1.0):
        w = lid_weight(theta, phi, side)
        near = w > 0
        lid = _lid_radius(dirs[near], EYE_CENTRE * np.array([side, 1.0, 1.0])) - 0.03 * (1.0 - w[near])
        band = lid_band(theta[near], phi[near], side)
        r[near] = band * lid + (1.0 - band) * _smooth_max(r[near], lid, LID_CREASE) - LID_FOLD * _lid_fold(
            theta[near], phi[near], side)
    return dirs * r[:, None]


def skin_points(grid: SkinGrid, pose: LidPose | None = None, neutral: np.ndarray | None = None) -> np.ndarray:
    """(V_skin, 3) skin vertices of ``grid`` with eyelids in ``pose``.

    With the ``neutral`` points given, only vertices the eyelid warp moves are re-evaluated."""
    theta, phi, _ = grid_params(grid)
    phi = warp_mouth(grid, theta, phi)
    warped = warp_lids(grid, theta, phi, LidPose() if pose is None else pose)
    if neutral is None:
        return skin_surface(theta, warped)
    moved = np.flatnonzero(warped != warp_lids(grid, theta, phi, LidPose()))
    out = neutral.copy()
    out[moved] = skin_surface(theta[moved], warped[moved])
    return out
