"""Props between the camera and the face: a hand, a cup, a phone, a microphone (class 18).

Each is made about its own origin (+z towards the camera, +y up), then placed in the world frame
(face centre at the origin) on the line from a face point to the scene's first camera, a random
fraction of the way, turned to face the camera with a random roll. They stay where they are while
the head moves (``follow="world"``), as a held or standing object does over a short sequence, and
hide the landmarks behind them (``OCCLUDER``).
"""

from __future__ import annotations

import numpy as np

from ... import portable
from ..attached import AttachedMaterial, AttachedMesh
from ..attached import unit_rows
from . import meshgen as G
from .headfit import HeadFit

OCCLUDER_CLASS = 18
OCCLUDER_KINDS = ("hand", "cup", "phone", "microphone")
FACE_POINTS = (30, 8, 62, 3, 13, 37, 44)
"""Landmarks an occluder is put in front of: nose tip, chin, mouth, jaw sides, eyes."""


def outward(point: np.ndarray, view: np.ndarray, angle: float) -> np.ndarray:
    """(3,) unit direction across the line of sight ``view`` (3,) away from the face centre (the origin)
    through ``point`` (3,): a prop moved this way covers the point's side of the face and reaches
    past its outline, as a hand or held object does, instead of sitting over the middle of the face.
    Points on the line of sight through the centre (the nose tip seen head-on) go ``angle`` round it."""
    d = unit_rows(view[None, :])[0]
    along = point[0] * d[0] + point[1] * d[1] + point[2] * d[2]
    across = point - along * d
    if float(np.sqrt(across[0] * across[0] + across[1] * across[1] + across[2] * across[2])) > 0.01:
        return unit_rows(across[None, :])[0]
    basis = G.frame_towards(d, angle)
    return basis[:, 0]


def _hand(rng: np.random.Generator) -> G.Mesh:
    """A palm and four fingers with a thumb, fingers up, palm towards the camera (about 18 cm tall)."""
    s = rng.uniform(0.9, 1.1)
    parts = [G.place(G.superquadric((0.042 * s, 0.05 * s, 0.014 * s), 0.7), np.eye(3), [0.0, 0.0, 0.0])]
    spread = rng.uniform(0.0, 0.12)
    for k, (x, length) in enumerate(((-0.027, 0.065), (-0.009, 0.078), (0.009, 0.074), (0.027, 0.06))):
        turn = (k - 1.5) * spread
        c, sn = float(portable.cos(np.float64(turn))), float(portable.sin(np.float64(turn)))
        rot = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])
        centre = np.array([x * s, (0.045 + length / 2) * s, 0.0]) + np.array([-sn, c - 1.0, 0.0]) * length * s / 2
        parts.append(G.place(G.superquadric((0.0085 * s, length * s / 2, 0.008 * s), 1.0, 12, 8), rot, centre))
    ca, sa = float(portable.cos(np.float64(0.9))), float(portable.sin(np.float64(0.9)))
    thumb = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
    parts.append(G.place(G.superquadric((0.01 * s, 0.032 * s, 0.009 * s), 1.0, 12, 8), thumb, [0.05 * s, 0.0, 0.004]))
    return G.merge(*parts)


def _cup(rng: np.random.Generator) -> G.Mesh:
    r, h = rng.uniform(0.035, 0.045), rng.uniform(0.08, 0.11)
    body = G.place(G.superquadric((r, r, h / 2), 0.25, 24, 10), np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]),
                   [0.0, 0.0, 0.0])
    a = np.linspace(-np.pi / 2, np.pi / 2, 9)
    arc = np.stack([r + 0.022 * portable.cos(a), 0.025 * portable.sin(a), np.zeros_like(a)], 1)
    return G.merge(body, G.sweep(arc, G.circle(6) * 0.005, np.array([0.0, 0.0, 1.0])))


def _phone(rng: np.random.Generator) -> G.Mesh:
    return G.superquadric((rng.uniform(0.034, 0.039), rng.uniform(0.07, 0.08), 0.0045), 0.15, 32, 12)


def _microphone(rng: np.random.Generator) -> G.Mesh:
    length = rng.uniform(0.12, 0.17)
    handle = G.sweep(np.array([[0.0, -length, 0.0], [0.0, -0.02, 0.0]]), G.circle(12) * 0.012, np.array([1.0, 0, 0]))
    head = G.superquadric((0.025, 0.025, 0.025), 1.0, 16, 10)
    return G.merge(handle, head)


def make_occluder(fit: HeadFit, camera_position: np.ndarray, rng: np.random.Generator, kind: str,
                  skin_tone: tuple[float, float, float], fraction: tuple[float, float],
                  offset: tuple[float, float] = (0.0, 0.0)) -> AttachedMesh:
    """One prop of ``kind`` placed ``fraction`` (low, high) of the way from a face point to the camera,
    its centre moved ``offset`` (low, high) of its half-size off that point (``outward``)."""
    v, f = {"hand": _hand, "cup": _cup, "phone": _phone, "microphone": _microphone}[kind](rng)
    face = fit.landmarks[FACE_POINTS[int(rng.integers(len(FACE_POINTS)))]] - fit.anchor
    cam = np.asarray(camera_position, np.float64)
    along, jitter, roll = rng.uniform(*fraction), rng.normal(0.0, 0.01, 3), float(rng.uniform(-0.6, 0.6))
    off, turn = float(rng.uniform(*offset)), float(rng.uniform(0.0, 2 * np.pi))
    half_size = 0.5 * float(max(np.ptp(v[:, 0]), np.ptp(v[:, 1])))
    at = face + along * (cam - face) + off * half_size * outward(face, cam - face, turn) + jitter
    rot = G.frame_towards(cam - at, roll)
    v, f = G.place((v, f), rot, at)
    if kind == "hand":
        mat = AttachedMaterial(color=tuple(float(c) for c in skin_tone), roughness=0.5, specular=0.35, sheen=0.1)
    elif kind == "microphone":
        mat = AttachedMaterial(color=(0.05, 0.05, 0.055), roughness=0.35, metallic=1.0)
    else:
        color = np.clip(rng.uniform(0.02, 0.7) * (1 + 0.5 * rng.uniform(-1, 1, 3)), 0.0, 1.0)
        mat = AttachedMaterial(color=tuple(float(c) for c in color), roughness=float(rng.uniform(0.1, 0.5)))
    return AttachedMesh(f"occluder_{kind}", v, f, mat, OCCLUDER_CLASS, follow="world")
