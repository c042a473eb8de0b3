"""Procedural glasses fitted to a rest head: two lens rims, a bridge and two temples, and the lenses.

Fitting (rig space): each lens is centred near its eye (nose gap ``bridge``), as wide as the eye
centre's distance from that gap, and sits ``clearance`` in front of the furthest-forward rendered
surface inside its outline (brow, lashes, nose side), so expressions rarely push skin through it.
The bridge arcs over the nose at the lenses' upper third; each temple runs from a hinge at the
lens's outer edge straight back along the side of the head (never inside the skin, 3 mm off it)
to behind the ear, then hooks down. Styles:

- ``rectangular``: rounded-rectangle lenses, thick plastic rims (rectangular profile);
- ``round``: near-circular lenses, thin metal wire;
- ``aviator``: teardrop lenses deeper at the nose, thin metal wire and a second, straight top bar.

Frames are opaque (class 15, hides points: ``ACCESSORY``). Clear lenses are a thin dielectric sheet
that does not hide the points behind it (the eye is seen through it, so trackers must still find
it); sunglass lenses are dark tinted and do hide them.
"""

from __future__ import annotations

import numpy as np

from ..attached import AttachedMaterial, AttachedMesh
from . import meshgen as G
from .headfit import HeadFit

GLASSES_CLASS = 15
GLASSES_STYLES = ("rectangular", "round", "aviator")
_OUTLINE_N = 48


def _lens_outline(style: str, half_w: float, half_h: float, nasal_sign: float) -> np.ndarray:
    """(N, 2) closed lens outline about its centre; ``nasal_sign``: the x direction of the nose."""
    if style == "rectangular":
        return G.superellipse(_OUTLINE_N, half_w, half_h, 5.0)
    ring = G.superellipse(_OUTLINE_N, half_w, half_h, 2.2)
    if style == "aviator":  # deeper towards the lower nasal corner
        low = np.clip(-ring[:, 1] / half_h, 0.0, 1.0)
        nasal = 0.5 + 0.5 * np.clip(ring[:, 0] * nasal_sign / half_w, -1.0, 1.0)
        ring = np.stack([ring[:, 0], ring[:, 1] * (1.0 + 0.35 * low * nasal)], axis=1)
    return ring


def _temple(fit: HeadFit, sign: float, hinge: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(M, 3) temple path from ``hinge`` back along side ``sign`` to behind the ear, then down."""
    z_back = float(fit.landmarks[0, 2]) - rng.uniform(0.05, 0.065)
    zs = np.linspace(hinge[2] - 0.004, z_back, 14)
    x = float(abs(hinge[0]))
    path = []
    for z in zs:
        x = max(x, fit.side_x(sign, float(hinge[1]), float(z)) + 0.003)  # never inside the head
        path.append([sign * x, hinge[1], z])
    drop = rng.uniform(0.015, 0.025)
    for k in (1, 2, 3):
        f = k / 3.0
        path.append([sign * (x - 0.002 * f), hinge[1] - drop * f * f, z_back - 0.012 * f])
    return np.array([hinge] + path)


def make_glasses(fit: HeadFit, rng: np.random.Generator, style: str, sunglasses: bool) -> tuple[AttachedMesh, ...]:
    """(frame, lenses) attached rigidly to the head; see the module docstring."""
    bridge = rng.uniform(0.007, 0.010)
    eye_x = 0.5 * (abs(float(fit.eye_centre(0)[0] - fit.anchor[0])) + abs(float(fit.eye_centre(1)[0] - fit.anchor[0])))
    half_w = max(0.6 * fit.eye_width, (eye_x - bridge) * rng.uniform(0.98, 1.12))
    aspect = {"rectangular": (0.55, 0.72), "round": (0.85, 1.0), "aviator": (0.78, 0.9)}[style]
    half_h = half_w * rng.uniform(*aspect)
    lift = rng.uniform(0.0, 0.25) * half_h
    metal = style != "rectangular"
    rim_prof = G.circle(8) * rng.uniform(0.0008, 0.0012) if metal else \
        G.superellipse(12, rng.uniform(0.0015, 0.0028), rng.uniform(0.0018, 0.003), 4.0)
    clearance = rng.uniform(0.006, 0.010)
    cy = float(0.5 * (fit.eye_centre(0)[1] + fit.eye_centre(1)[1])) + lift
    centres, z_lens = [], 0.0
    for sign in (-1.0, 1.0):
        cx = float(fit.anchor[0]) + sign * (bridge + half_w)
        z = fit.front_z((cx - half_w, cx + half_w), (cy - half_h, cy + half_h))
        z_lens = max(z_lens, z + clearance)
        centres.append(cx)
    parts, lenses = [], []
    for sign, cx in zip((-1.0, 1.0), centres):
        o = _lens_outline(style, half_w, half_h, -sign)
        loop = np.stack([cx + o[:, 0], cy + o[:, 1], np.full(len(o), z_lens)], axis=1)
        parts.append(G.sweep(loop, rim_prof, np.array([0.0, 0.0, 1.0]), closed=True))
        lenses.append(G.fan(loop + np.array([0.0, 0.0, -0.0005])))
        hinge = np.array([cx + sign * (half_w + 0.002), cy + 0.3 * half_h, z_lens - 0.002])
        parts.append(G.sweep(_temple(fit, sign, hinge, rng), rim_prof * 1.1, np.array([0.0, 1.0, 0.0])))
    y_b = cy + 0.45 * half_h
    nose_z = fit.front_z((-0.004, 0.004), (y_b - 0.004, y_b + 0.004), fit.skin) + 0.003
    left_in = np.array([float(fit.anchor[0]) - bridge - 0.1 * half_w, y_b, z_lens])
    right_in = np.array([float(fit.anchor[0]) + bridge + 0.1 * half_w, y_b, z_lens])
    top = np.array([float(fit.anchor[0]), y_b + 0.002, max(z_lens, nose_z)])
    s = np.linspace(0.0, 1.0, 9)[:, None]
    arc = (1 - s) ** 2 * left_in + 2 * s * (1 - s) * top + s ** 2 * right_in
    parts.append(G.sweep(arc, rim_prof, np.array([0.0, 0.0, 1.0])))
    if style == "aviator":
        y_t = cy + 0.85 * half_h
        bar = np.stack([np.linspace(centres[0], centres[1], 9), np.full(9, y_t), np.full(9, max(z_lens, nose_z))], 1)
        parts.append(G.sweep(bar, rim_prof, np.array([0.0, 0.0, 1.0])))
    v, f = G.merge(*parts)
    frame_color = tuple(float(c) for c in (rng.uniform(0.4, 0.8, 3) if metal else
                                           rng.uniform(0.01, 0.12) * (1 + 0.4 * rng.uniform(-1, 1, 3))))
    frame_mat = AttachedMaterial(color=frame_color, roughness=float(rng.uniform(0.15, 0.4)),
                                 metallic=1.0 if metal else 0.0, specular=0.5)
    if sunglasses:
        tint = rng.uniform(0.04, 0.2) * np.array([1.0, rng.uniform(0.8, 1.0), rng.uniform(0.6, 1.0)])
    else:
        tint = np.full(3, rng.uniform(0.93, 0.98))
    lens_mat = AttachedMaterial(kind="thin_glass", color=tuple(float(c) for c in tint), ior=1.5)
    lv, lf = G.merge(*lenses)
    return (AttachedMesh("glasses_frame", v, f, frame_mat, GLASSES_CLASS),
            AttachedMesh("glasses_lenses", lv, lf, lens_mat, GLASSES_CLASS, hides_points=sunglasses))
