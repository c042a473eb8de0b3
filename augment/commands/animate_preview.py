"""Quick looks at mesh sequences without a renderer: a numpy z-buffer flat-shaded raster (MP4/GIF)
and a PNG of one vertex's trajectory over time (input vs output, like the paper's Fig. 7 and 9).

Orthographic front view (the rig looks down +z), one directional light from the camera side; good
enough to see motion, not a substitute for ``augment render``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import InputError
from ..io.paths import atomic_path
from ..rig.model import PART_ID, FaceRig

LOWER_LIP_LANDMARK = 57
"""iBUG-68 index (0-based) of the lower lip's bottom centre."""

_PART_COLOURS = {"skin": (0.85, 0.68, 0.58), "lips": (0.75, 0.40, 0.40), "sclera": (0.95, 0.95, 0.95),
                 "iris": (0.30, 0.45, 0.60), "pupil": (0.05, 0.05, 0.05), "teeth": (0.95, 0.93, 0.85),
                 "gums_tongue": (0.70, 0.35, 0.35), "mouth_interior": (0.35, 0.15, 0.15),
                 "eyelashes": (0.10, 0.08, 0.06), "other": (0.6, 0.6, 0.6)}


def vertex_index(rig: FaceRig, spec: str | int) -> int:
    """A vertex from ``--plot-vertex``: an integer index or ``lower_lip`` (the iBUG lower-lip landmark)."""
    if isinstance(spec, (int, np.integer)) or str(spec).lstrip("-").isdigit():
        idx = int(spec)
        if not 0 <= idx < rig.n_vertices:
            raise InputError(f"--plot-vertex {idx}: the rig has vertices 0..{rig.n_vertices - 1}")
        return idx
    if spec == "lower_lip":
        return int(rig.landmarks[LOWER_LIP_LANDMARK])
    raise InputError(f"--plot-vertex {spec!r}: expected a vertex index or 'lower_lip'")


def _drawn_triangles(rig: FaceRig) -> tuple[np.ndarray, np.ndarray]:
    """Triangles worth drawing (eye overlay shells are transparent) and their (F, 3) base colours."""
    keep = rig.triangle_parts != PART_ID["eye_overlay"]
    names = {i: n for n, i in PART_ID.items()}
    colours = np.array([_PART_COLOURS.get(names[int(p)], (0.6, 0.6, 0.6)) for p in range(len(PART_ID))], np.float32)
    return rig.triangles[keep], colours[rig.triangle_parts[keep]]


def rasterize(vertices: np.ndarray, triangles: np.ndarray, colours: np.ndarray, size: int,
              bounds: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(size, size, 3) uint8 flat-shaded orthographic front view of one mesh (V, 3).

    bounds: (lo (2,), hi (2,)) of x, y mapped onto the image (shared by every frame so nothing jumps).
    Each triangle is tested on the pixels of its bounding box (boxes are a few pixels at preview
    sizes); the nearest fragment (largest z) wins via one sort.
    """
    lo, hi = bounds
    span = float(max(hi - lo)) * 1.05
    centre = (lo + hi) / 2
    px = (vertices[:, :2] - centre) / span * size + size / 2
    px[:, 1] = size - px[:, 1]  # image rows grow downwards
    tri = px[triangles]  # (F, 3, 2)
    z = vertices[triangles, 2]  # (F, 3)
    corner = vertices[triangles[:, 0]]
    normal = np.cross(vertices[triangles[:, 1]] - corner, vertices[triangles[:, 2]] - corner)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-20
    light = np.array([0.3, 0.4, 1.0]) / np.linalg.norm([0.3, 0.4, 1.0])
    shade = 0.25 + 0.75 * np.clip(normal @ light, 0.0, 1.0)
    front = np.flatnonzero(normal[:, 2] > 0)  # back faces are hidden in a closed-ish mesh: skip them
    tri, z, shade, colours = tri[front], z[front], shade[front], colours[front]
    tmin = np.floor(tri.min(1)).astype(np.int64)
    extent = np.ceil(tri.max(1) - tmin).max(1).astype(np.int64) + 1  # (F,) box side in pixels
    pix, depth, face = [], [], []
    # Boxes grouped by size: most triangles cover a few pixels, so testing every one against the
    # largest box would cost ~100x more.
    for lo_k, hi_k in ((0, 2), (2, 4), (4, 8), (8, 16), (16, 10 ** 9)):
        sel = np.flatnonzero((extent > lo_k) & (extent <= hi_k))
        if sel.size:
            k = int(min(extent[sel].max(), size))
            p, d, f = _fragments(tri[sel], z[sel], tmin[sel], k, size)
            pix.append(p), depth.append(d), face.append(sel[f])
    image = np.full((size * size, 3), 0.12, np.float32)
    if not pix:  # nothing faces the camera
        return (image * 255).astype(np.uint8).reshape(size, size, 3)
    pix, depth, f_idx = np.concatenate(pix), np.concatenate(depth), np.concatenate(face)
    order = np.argsort(depth, kind="stable")  # far first: later (nearer) writes win
    image[pix[order]] = colours[f_idx[order]] * shade[f_idx[order], None]
    return (np.clip(image, 0, 1) * 255).astype(np.uint8).reshape(size, size, 3)


def _fragments(tri: np.ndarray, z: np.ndarray, tmin: np.ndarray, k: int, size: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels covered by (F, 3, 2) triangles, tested on k×k boxes from ``tmin``: (pixel, depth, triangle)."""
    oy, ox = np.mgrid[0:k, 0:k]
    cx = tmin[:, None, 0] + ox.ravel()[None] + 0.5  # (F, k²) pixel centres
    cy = tmin[:, None, 1] + oy.ravel()[None] + 0.5
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    den = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
    den = np.where(np.abs(den) < 1e-12, 1e-12, den)[:, None]
    dx, dy = cx - c[:, None, 0], cy - c[:, None, 1]
    w0 = ((b[:, 1] - c[:, 1])[:, None] * dx + (c[:, 0] - b[:, 0])[:, None] * dy) / den
    w1 = ((c[:, 1] - a[:, 1])[:, None] * dx + (a[:, 0] - c[:, 0])[:, None] * dy) / den
    w2 = 1 - w0 - w1
    inside = (w0 >= -1e-6) & (w1 >= -1e-6) & (w2 >= -1e-6) & (cx >= 0) & (cx < size) & (cy >= 0) & (cy < size)
    f_idx, k_idx = np.nonzero(inside)
    depth = w0[f_idx, k_idx] * z[f_idx, 0] + w1[f_idx, k_idx] * z[f_idx, 1] + w2[f_idx, k_idx] * z[f_idx, 2]
    pix = cy[f_idx, k_idx].astype(np.int64) * size + cx[f_idx, k_idx].astype(np.int64)
    return pix, depth, f_idx


def write_preview(path: Path | str, rig: FaceRig, vertices: np.ndarray, fps: float, size: int = 256) -> Path:
    """MP4 (``.mp4``) or GIF (``.gif``) of a (T, V, 3) sequence, atomically."""
    import imageio.v2 as imageio

    path = Path(path)
    if path.suffix not in (".mp4", ".gif"):
        raise InputError(f"preview {str(path)!r}: expected a .mp4 or .gif path")
    vertices = np.asarray(vertices, np.float32)
    tris, colours = _drawn_triangles(rig)
    used = np.unique(tris)
    lo, hi = vertices[:, used, :2].min((0, 1)), vertices[:, used, :2].max((0, 1))
    frames = [rasterize(v, tris, colours, size, (lo, hi)) for v in vertices]
    with atomic_path(path) as tmp:
        if path.suffix == ".gif":
            imageio.mimsave(tmp, frames, format="GIF", duration=1000.0 / fps, loop=0)
        else:
            imageio.mimsave(tmp, frames, format="FFMPEG", fps=fps, codec="libx264", macro_block_size=16)
    return path


def plot_vertex(path: Path | str, times: np.ndarray, output: np.ndarray, vertex: int, label: str,
                inputs: Sequence[tuple[str, np.ndarray, np.ndarray]] = ()) -> Path:
    """PNG of vertex ``vertex``'s x, y, z (mm, relative to its first output position) over time.

    output: (T, V, 3) at ``times``; inputs: (name, times (S,), vertices (S, V, 3)) drawn as dots
    (NaN frames are gaps), e.g. the observed key-frames or the noisy input.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ref = np.asarray(output)[0, vertex].astype(np.float64)
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    for axis, ax in enumerate(axes):
        for name, t_in, v_in in inputs:
            ax.plot(t_in, (np.asarray(v_in)[:, vertex, axis] - ref[axis]) * 1e3, ".", ms=3, label=name, alpha=0.7)
        ax.plot(times, (np.asarray(output)[:, vertex, axis] - ref[axis]) * 1e3, "-", lw=1.2, label="output")
        ax.set_ylabel(f"{'xyz'[axis]} (mm)")
        ax.grid(alpha=0.3)
    axes[0].set_title(f"vertex {vertex} ({label})")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return path
