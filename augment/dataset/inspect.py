"""What a dataset holds (counts, coverage histograms), and pictures of it (contact sheet, videos):
the library behind ``augment inspect`` and ``augment preview`` (``commands.dataset``)."""

from __future__ import annotations

import json as jsonlib
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io.paths import atomic_path
from .layout import DatasetLayout
from ..io.files import read_image, write_png


def dataset_summary(root: Path) -> dict[str, Any]:
    """Counts and the distribution of every sampled parameter, from the manifest."""
    rows = DatasetLayout(root).read_manifest()
    if not rows:
        raise InputError(f"{str(root)!r}: the manifest lists no sequence")
    frames = [r["n_frames"] for r in rows]
    cams = [len(r["cameras"]) for r in rows]
    scene = [r["scene"] for r in rows]
    yaw = [np.degrees(np.arctan2(c["position"][0], c["position"][2])) for s in scene for c in s["cameras"]]
    return {
        "sequences": len(rows), "frames": int(np.sum(frames)), "images": int(np.dot(frames, cams)),
        "frames_per_sequence": {"min": int(min(frames)), "max": int(max(frames)), "mean": float(np.mean(frames))},
        "fps": dict(Counter(str(r["fps"]) for r in rows)),
        "performance_sources": dict(Counter(r["performance"]["source"] for r in rows)),
        "takes": dict(Counter(t for r in rows for t in r["performance"]["takes"])),
        "templates": dict(Counter(s["template"] for s in scene)),
        "backgrounds": dict(Counter(s["background"] for s in scene)),
        "camera_yaw_deg": _stats(yaw),
        "fov_deg": _stats([c["fov_deg"] for s in scene for c in s["cameras"]]),
        "exposure_ev": _stats([s["exposure_ev"] for s in scene]),
        "skin_tone_luminance": _stats([float(np.dot(s["material"]["skin_tone"], [0.2126, 0.7152, 0.0722]))
                                       for s in scene]),
    }


def _stats(values: list[float]) -> dict[str, float]:
    v = np.asarray(values, float)
    return {"min": float(v.min()), "max": float(v.max()), "mean": float(v.mean()), "std": float(v.std())}


def coverage_plot(root: Path, path: Path) -> Path:
    """Histograms of the sampled parameters (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = DatasetLayout(root).read_manifest()
    scene = [r["scene"] for r in rows]
    panels = {
        "frames per sequence": [r["n_frames"] for r in rows],
        "camera yaw (deg)": [np.degrees(np.arctan2(c["position"][0], c["position"][2])) for s in scene
                             for c in s["cameras"]],
        "camera pitch (deg)": [np.degrees(np.arctan2(c["position"][1], np.hypot(c["position"][0], c["position"][2])))
                               for s in scene for c in s["cameras"]],
        "field of view (deg)": [c["fov_deg"] for s in scene for c in s["cameras"]],
        "exposure (EV)": [s["exposure_ev"] for s in scene],
        "skin luminance": [float(np.dot(s["material"]["skin_tone"], [0.2126, 0.7152, 0.0722])) for s in scene],
    }
    fig, axes = plt.subplots(2, 4, figsize=(14, 6))
    for ax, (title, values) in zip(axes.flat, panels.items()):
        ax.hist(values, bins=min(20, max(3, len(values))))
        ax.set_title(title)
    for ax, (title, key) in zip(axes.flat[len(panels):], (("template", "template"), ("background", "background"))):
        counts = Counter(s[key] for s in scene)
        ax.bar(list(counts), list(counts.values()))
        ax.set_title(title)
    fig.suptitle(f"{root.name}: {len(rows)} sequences")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    plt.close(fig)
    return path


def _sequence_frames(seq: Path, camera: str, landmarks: bool) -> list[np.ndarray]:
    frames = sorted((seq / camera).glob("rgb_*.png"))
    if not frames:
        raise InputError(f"{str(seq / camera)!r} has no rgb_*.png frames (was the dataset written with png?)")
    lab = jsonlib.loads((seq / "labels.json").read_text())["frames"] if landmarks else None
    out = []
    for i, f in enumerate(frames):
        img = read_image(f)[0][..., :3].copy()
        if lab is not None:
            c = lab[i]["cameras"][camera]
            for (x, y), vis in zip(c["landmarks_2d"], c["landmarks_visible"]):
                xi, yi = int(x), int(y)
                if 0 <= xi < img.shape[1] and 0 <= yi < img.shape[0]:
                    img[max(0, yi - 1):yi + 1, max(0, xi - 1):xi + 1] = (40, 230, 40) if vis else (230, 40, 40)
        out.append(img)
    return out


def contact_sheet(root: Path, path: Path, per_sequence: int = 4, landmarks: bool = True, max_sequences: int = 12
                  ) -> Path:
    """A grid: one row per sequence (first camera), ``per_sequence`` frames spread over its length."""
    rows = DatasetLayout(root).read_manifest()[:max_sequences]
    lines = []
    for r in rows:
        frames = _sequence_frames(root / f"seq_{int(r['id']):06d}", r["cameras"][0], landmarks)
        pick = np.linspace(0, len(frames) - 1, per_sequence).round().astype(int)
        lines.append(np.concatenate([frames[k] for k in pick], axis=1))
    width = max(line.shape[1] for line in lines)
    lines = [np.pad(line, ((0, 0), (0, width - line.shape[1]), (0, 0))) for line in lines]
    write_png(path, np.concatenate(lines, axis=0))
    return path


def sequence_video(seq: Path, camera: str, path: Path, fps: float, landmarks: bool = True) -> Path:
    """MP4 (H.264) of one sequence's frames."""
    import imageio.v3 as iio

    frames = np.stack(_sequence_frames(seq, camera, landmarks))
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, frames, fps=fps, codec="libx264", macro_block_size=1, extension=".mp4")
    return path
