"""Measures of one rest head that accessories are fitted to (pure numpy, rig space, metres).

``HeadFit`` is made once per sequence from the identity's rest vertices: landmarks, the skin's
vertices, and queries of the surface (how far the head reaches sideways at a height and depth, how
far forward inside a window, where a ray along -z first meets the front of the face). Every query
is a max/min over vertices or a per-triangle barycentric test: elementwise, the same bits everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import portable
from ...rig.model import PART_ID, FaceRig


@dataclass(frozen=True)
class HeadFit:
    """A rest head's geometry for fitting (rig space)."""

    rig: FaceRig
    """The rig (triangles and parts)."""
    rest: np.ndarray
    """(V, 3) float64 rest vertices."""
    landmarks: np.ndarray
    """(68, 3) float64 rest landmark positions."""
    anchor: np.ndarray
    """(3,) the face centre (mean landmark; world origin)."""
    skin: np.ndarray
    """(S, 3) float64 rest vertices of the skin-like parts (skin, lips, other)."""
    solid: np.ndarray
    """(P, 3) float64 rest vertices of every rendered surface glasses must clear (skin, eyes, lashes)."""

    @staticmethod
    def of(rig: FaceRig, rest: np.ndarray) -> "HeadFit":
        rest = np.asarray(rest, np.float64)
        parts = rig.vertex_parts
        skin = np.isin(parts, [PART_ID["skin"], PART_ID["lips"], PART_ID["other"]])
        solid = skin | np.isin(parts, [PART_ID["sclera"], PART_ID["eyelashes"]])
        lm = rest[rig.landmarks]
        return HeadFit(rig, rest, lm, portable.mean_axis(lm, axis=0), rest[skin], rest[solid])

    def eye_centre(self, side: int) -> np.ndarray:
        """(3,) mean of an eye's six landmarks; side 0: the subject's right (-x), 1: left (+x)."""
        return portable.mean_axis(self.landmarks[36 + 6 * side:42 + 6 * side], axis=0)

    @property
    def eye_width(self) -> float:
        """Mean corner-to-corner eye width."""
        lm = self.landmarks
        return 0.5 * (float(portable.norm(lm[39] - lm[36])) + float(portable.norm(lm[45] - lm[42])))

    def front_z(self, x: tuple[float, float], y: tuple[float, float], points: np.ndarray | None = None) -> float:
        """Largest z of ``points`` (default ``solid``) inside the window x0 <= x <= x1, y0 <= y <= y1."""
        p = self.solid if points is None else points
        m = (p[:, 0] >= x[0]) & (p[:, 0] <= x[1]) & (p[:, 1] >= y[0]) & (p[:, 1] <= y[1])
        return float(p[m, 2].max()) if m.any() else float(self.landmarks[27, 2])

    def side_x(self, sign: float, y: float, z: float, dy: float = 0.012, dz: float = 0.008) -> float:
        """How far (|x|) the skin reaches on side ``sign`` (+1: +x) near height y and depth z; 0 if nowhere."""
        p = self.skin
        m = (np.abs(p[:, 1] - y) < dy) & (np.abs(p[:, 2] - z) < dz) & (p[:, 0] * sign > 0)
        return float(np.abs(p[m, 0]).max()) if m.any() else 0.0

    def project_front(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where rays along -z through (G, 2) points first meet the skin: ((G,) rig triangle or -1,
        (G, 3) barycentric weights, (G,) z of the hit; -inf where none)."""
        rig = self.rig
        skin_tri = np.flatnonzero(np.isin(rig.triangle_parts, [PART_ID["skin"], PART_ID["lips"]]))
        c = self.rest[rig.triangles[skin_tri]]
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        keep = (c[:, :, 0].max(1) >= lo[0]) & (c[:, :, 0].min(1) <= hi[0]) & \
               (c[:, :, 1].max(1) >= lo[1]) & (c[:, :, 1].min(1) <= hi[1])
        skin_tri, c = skin_tri[keep], c[keep]
        best_z = np.full(len(xy), -np.inf)
        best_t = np.full(len(xy), -1, np.int64)
        best_b = np.zeros((len(xy), 3))
        for start in range(0, len(skin_tri), 2048):  # (G, T) blocks bound the memory
            cc = c[start:start + 2048]
            x0, y0 = cc[None, :, 0, 0], cc[None, :, 0, 1]
            e1x, e1y = cc[None, :, 1, 0] - x0, cc[None, :, 1, 1] - y0
            e2x, e2y = cc[None, :, 2, 0] - x0, cc[None, :, 2, 1] - y0
            det = e1x * e2y - e2x * e1y
            px, py = xy[:, 0:1] - x0, xy[:, 1:2] - y0
            safe = np.where(np.abs(det) < 1e-14, 1.0, det)
            b1 = (px * e2y - e2x * py) / safe
            b2 = (e1x * py - px * e1y) / safe
            b0 = 1.0 - b1 - b2
            inside = (np.abs(det) >= 1e-14) & (b0 >= 0) & (b1 >= 0) & (b2 >= 0)
            z = b0 * cc[None, :, 0, 2] + b1 * cc[None, :, 1, 2] + b2 * cc[None, :, 2, 2]
            z = np.where(inside, z, -np.inf)
            j = np.argmax(z, axis=1)
            zj = z[np.arange(len(xy)), j]
            better = zj > best_z
            best_z[better] = zj[better]
            best_t[better] = skin_tri[start + j[better]]
            best_b[better] = np.stack([b0, b1, b2], -1)[np.arange(len(xy)), j][better]
        return best_t, best_b, best_z

    def radial_shell(self, centre: np.ndarray, n_az: int, n_el: int) -> np.ndarray:
        """(n_el, n_az) largest distance of the skin from ``centre`` (3,) per direction bin (elevation
        from -90 to 90 degrees, azimuth from +z towards +x); empty bins take the nearest filled
        elevation's value in the same azimuth column, then the overall median."""
        d = self.skin - centre
        r = portable.norm(d, axis=1)
        el = portable.asin(np.clip(d[:, 1] / np.where(r < 1e-12, 1.0, r), -1.0, 1.0))
        az = portable.atan2(d[:, 0], d[:, 2]) % (2 * np.pi)
        i = np.clip(((el + np.pi / 2) / np.pi * n_el).astype(np.int64), 0, n_el - 1)
        j = np.clip((az / (2 * np.pi) * n_az).astype(np.int64), 0, n_az - 1)
        out = np.full(n_el * n_az, -np.inf)
        np.maximum.at(out, i * n_az + j, r)
        out = out.reshape(n_el, n_az)
        for col in range(n_az):
            filled = np.flatnonzero(np.isfinite(out[:, col]))
            if len(filled):
                nearest = filled[np.argmin(np.abs(np.arange(n_el)[:, None] - filled[None, :]), axis=1)]
                out[:, col] = out[nearest, col]
        return np.where(np.isfinite(out), out, float(np.median(r)))
