"""Rigid eyeball rotation from the eyeLook weights, for rigs whose eyeLook shapes move only the lids.

ICT's eyeLook{Up,Down,In,Out}_{L,R} shapes move the lids and the eye overlays but leave the eyeballs
exactly in place, so an ICT face driven by a real take never looks anywhere but straight ahead. The
built-in head bakes the turn into its shapes (``builtin_shapes._eye_look``). For a rig that needs it
(``needs_eye_rotation``), ``turn_eyes`` rotates each eyeball (its sclera, iris and pupil vertices,
the cornea dome being part of the sclera shell) rigidly about its centre, per frame:

- yaw (about the rig's +y) = ``YAW_PER_UNIT`` × (out − in), outwards for out (the left eye towards +x,
  the right eye towards −x);
- pitch (about the rig's +x) = ``PITCH_PER_UNIT`` × (up − down), upwards for up (both eyes);
- the pitch is applied first, then the yaw (a Fick gimbal: the horizontal axis turns with the yaw).

The gains are Live Link Face's own: the app records the eye rotation it tracks next to the eyeLook
weights, and ``benchmarks/render/gaze_gains.py`` fits one to the other on every shared take (a line
with an intercept, correlation 0.98-0.9999): the yaw is 0.59-0.62 rad per unit of (out − in) in all
seven takes and both eyes, the pitch 0.47-0.61 rad per unit of (up − down), 0.53 pooled.

The centre of each eye is fitted per frame: the least-squares sphere through the eye's sclera vertices
in the back half of the ball (along z), where the shell is a clean sphere (the front half holds the
cornea dome). Everything is elementwise float64 in a fixed order (``portable``): the same bits on
every CPU and thread count. Vertices outside the eyeballs are returned untouched (the same bits).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import portable as P
from .model import FaceRig

YAW_PER_UNIT = 0.60
"""Eye yaw in radians per unit of (eyeLookOut − eyeLookIn): Live Link Face's tracked eye yaw over its
weights, pooled over the shared takes (0.6005 left, 0.6017 right; a full look-out is 34.4°)."""
PITCH_PER_UNIT = 0.53
"""Eye pitch in radians per unit of (eyeLookUp − eyeLookDown), the same fit pooled (0.5275 left,
0.5281 right; a full look-up is 30.4°)."""
EYE_PARTS = ("sclera", "iris", "pupil")
"""Parts that make up an eyeball and turn with it (the lids' overlays and lashes stay with the lids)."""
STILL_M = 1e-7
"""An eyeLook shape whose largest delta on the eyeball vertices is below this (metres) leaves the eyes still."""
CHUNK = 256
"""Frames turned at a time (memory stays bounded on long sequences; each frame is its own computation)."""
LOOK = ("eyeLookUp", "eyeLookDown", "eyeLookIn", "eyeLookOut")
METADATA_KEY = "eyelook_turns_eyes"
"""Rig metadata flag (bool): whether the rig's eyeLook shapes already turn the eyeballs; when absent
it is detected from the shapes' deltas on the eye parts (``STILL_M``)."""


@dataclass(frozen=True)
class EyePivots:
    """Which vertices turn and which channels drive them, per eye (0 = the subject's left, +x; 1 = right)."""

    vertices: tuple[np.ndarray, np.ndarray]
    """(n_e,) vertex indices of each eyeball (``EYE_PARTS``)."""
    back: tuple[np.ndarray, np.ndarray]
    """(m_e,) indices of each eye's sclera vertices behind the ball's middle (z): the sphere fit's points."""
    channels: np.ndarray
    """(2, 4) expression indices of eyeLook Up, Down, In, Out for the left (``_L``) and right (``_R``) eye."""


def eye_vertices(rig: FaceRig) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) vertex indices of the eyeballs: ``EYE_PARTS`` vertices with x > 0 and x < 0."""
    idx = rig.part_vertices(*EYE_PARTS)
    x = rig.canonical[idx, 0]
    return idx[x > 0], idx[x < 0]


def _look_channels(rig: FaceRig) -> np.ndarray | None:
    names = {n: i for i, n in enumerate(rig.expression_names)}
    wanted = [[f"{k}_{s}" for k in LOOK] for s in ("L", "R")]
    if not all(n in names for row in wanted for n in row):
        return None
    return np.array([[names[n] for n in row] for row in wanted], np.int64)


def needs_eye_rotation(rig: FaceRig) -> bool:
    """Whether ``turn_eyes`` should turn this rig's eyes: it has all eight eyeLook shapes and both
    eyeballs, and its eyeLook shapes do not move the eyeballs (``METADATA_KEY`` if the rig states it,
    else every delta on the eyeball vertices below ``STILL_M``). ICT: True; built-in head: False."""
    channels = _look_channels(rig)
    left, right = eye_vertices(rig)
    if channels is None or not len(left) or not len(right):
        return False
    stated = rig.metadata.get(METADATA_KEY)
    if stated is not None:
        return not bool(stated)
    eyes = np.concatenate([left, right])
    deltas = np.asarray(rig.expression_basis)[channels.ravel()][:, eyes]
    return bool(np.max(np.abs(deltas)) < STILL_M)


@functools.lru_cache(maxsize=4)
def eye_pivots(rig: FaceRig) -> EyePivots:
    """The rig's ``EyePivots`` (memoised per rig object); ValueError if it lacks eyeLook shapes or eyes."""
    channels = _look_channels(rig)
    if channels is None:
        raise ValueError(f"rig {rig.name!r} has no eyeLook{{Up,Down,In,Out}}_{{L,R}} shapes to turn the eyes by")
    sclera = rig.part_vertices("sclera")
    backs = []
    for side in (1.0, -1.0):
        mine = sclera[np.sign(rig.canonical[sclera, 0]) == side]
        if len(mine) < 8:
            raise ValueError(f"rig {rig.name!r}: too few sclera vertices ({len(mine)}) to fit an eyeball")
        z = rig.canonical[mine, 2].astype(np.float64)
        backs.append(mine[z < 0.5 * (z.min() + z.max())])
    return EyePivots(eye_vertices(rig), (backs[0], backs[1]), channels)


def eye_angles(weights: np.ndarray, pivots: EyePivots) -> tuple[np.ndarray, np.ndarray]:
    """(yaw (T, 2), pitch (T, 2)) radians per eye (left, right) from (T, E) expression weights clipped
    to [0, 1]. Yaw > 0 turns the gaze towards +x (the subject's left), pitch > 0 upwards."""
    w = np.clip(np.asarray(weights, np.float64)[:, pivots.channels], 0.0, 1.0)  # (T, 2, 4) up, down, in, out
    outward = w[..., 3] - w[..., 2]
    yaw = YAW_PER_UNIT * outward * np.array([1.0, -1.0])  # the right eye's outward is −x
    pitch = PITCH_PER_UNIT * (w[..., 0] - w[..., 1])
    return yaw, pitch


def sphere_centres(points: np.ndarray) -> np.ndarray:
    """(T, 3) centres of the least-squares spheres through (T, n, 3) points (algebraic fit:
    |p|² = 2 c·p + k about the points' mean; normal equations summed in index order, solved by
    fixed-order elimination)."""
    p = np.asarray(points, np.float64)
    mean = P.mean_axis(p, axis=1)  # (T, 3)
    q = p - mean[:, None, :]
    a = np.concatenate([2.0 * q, np.ones(q.shape[:2] + (1,))], axis=2)  # (T, n, 4)
    rhs = P.sum_axis(q * q, axis=2)  # (T, n)
    m = P.sum_axis(a[:, :, :, None] * a[:, :, None, :], axis=1)  # (T, 4, 4)
    b = P.sum_axis(a * rhs[:, :, None], axis=1)  # (T, 4)
    return mean + _solve_spd(m, b)[:, :3]


def _solve_spd(m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(T, n) solutions of the (T, n, n) symmetric positive definite systems m x = b (Gaussian
    elimination without pivoting, in index order)."""
    m, b = m.copy(), b.copy()
    n = m.shape[1]
    for i in range(n):
        for r in range(i + 1, n):
            f = m[:, r, i] / m[:, i, i]
            m[:, r, i:] -= f[:, None] * m[:, i, i:]
            b[:, r] -= f * b[:, i]
    x = np.empty_like(b)
    for i in range(n - 1, -1, -1):
        acc = b[:, i].copy()
        for k in range(i + 1, n):
            acc -= m[:, i, k] * x[:, k]
        x[:, i] = acc / m[:, i, i]
    return x


def eye_rotations(yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations R_y(yaw) R_x(−pitch) for (...) angles: the rest gaze +z goes to
    (sin yaw cos pitch, sin pitch, cos yaw cos pitch)."""
    cy, sy, cp, sp = P.cos(yaw), P.sin(yaw), P.cos(pitch), P.sin(pitch)
    zero = np.zeros_like(cy)
    rows = [[cy, -sy * sp, sy * cp], [zero, cp, sp], [-sy, -cy * sp, cy * cp]]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def rotate_eyes(vertices: np.ndarray, pivots: EyePivots, yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """(T, V, 3) float32: each eyeball of the (T, V, 3) meshes turned by its (T, 2) yaw and pitch
    (radians; eye 0 = left) about its fitted centre; every other vertex is copied bit for bit."""
    out = np.array(vertices, np.float32, copy=True)
    for s in range(0, len(out), CHUNK):
        frames = slice(s, s + CHUNK)
        for e in range(2):
            src = out[frames, pivots.vertices[e]].astype(np.float64)
            centre = sphere_centres(out[frames, pivots.back[e]])[:, None, :]  # (t, 1, 3)
            rot = eye_rotations(yaw[frames, e], pitch[frames, e])  # (t, 3, 3)
            turned = centre + P.matmul(src - centre, np.swapaxes(rot, -1, -2))
            out[frames, pivots.vertices[e]] = turned.astype(np.float32)
    return out


def turn_eyes(rig: FaceRig, vertices: np.ndarray, weights: np.ndarray, weights_from: str
              ) -> tuple[np.ndarray, dict[str, Any]]:
    """((T, V, 3) float32 meshes with the eyes turned by the (T, E) weights' eyeLook channels, a
    JSON-ready record for meta.json). ``weights_from`` says where the weights came from."""
    pivots = eye_pivots(rig)
    yaw, pitch = eye_angles(weights, pivots)
    out = rotate_eyes(vertices, pivots, yaw, pitch)
    deg = 180.0 / np.pi
    return out, {"applied": True, "weights": weights_from, "yaw_rad_per_unit": YAW_PER_UNIT,
                 "pitch_rad_per_unit": PITCH_PER_UNIT,
                 "yaw_deg_max_abs": round(float(np.max(np.abs(yaw), initial=0.0)) * deg, 4),
                 "pitch_deg_max_abs": round(float(np.max(np.abs(pitch), initial=0.0)) * deg, 4)}
