"""Training and evaluation samples: synthetic frames of augment datasets and real photographs,
each turned into a *loose* crop (``augmentations.LOOSE`` times the protocol box of ``crops``)
kept in memory as uint8, from which every training step draws its augmented inputs."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..dataset.layout import DatasetLayout
from ..io.files import read_image
from ..errors import InputError
from .augmentations import LOOSE
from .crops import BOX_SCALE, crop_face
from .realfaces import list_faces, load_rgb

MIN_IN_FRAME = 0.8
"""Synthetic frames with fewer of their 68 landmarks inside the image are left out."""
SUBSET_SEED = 0
"""Seed of the permutation that picks a ``--max-frames`` subset."""


@dataclass
class Samples:
    """Loose crops and their landmarks."""

    images: np.ndarray
    """(N, L, L, 3) uint8."""
    points: np.ndarray
    """(N, 68, 2) float32 landmarks in loose-crop pixels (centres at integer + 0.5)."""
    names: list[str]
    """Where each sample came from (``seq_000003/cam0/7`` or the photograph's name)."""

    def __len__(self) -> int:
        return len(self.names)

    def digest(self) -> str:
        """Which samples, with which landmarks: a resumed run must train on the same ones (a different
        ``--labels`` set or ``--max-frames`` subset of the same size changes it)."""
        h = hashlib.sha256("\n".join(self.names).encode())
        h.update(np.ascontiguousarray(self.points, dtype="<f4").tobytes())
        return h.hexdigest()[:16]

    @staticmethod
    def concat(parts: Sequence["Samples"]) -> "Samples":
        return Samples(np.concatenate([p.images for p in parts]), np.concatenate([p.points for p in parts]),
                       [n for p in parts for n in p.names])


def loose_size(size: int) -> int:
    """Side of the loose crops kept for a network input of ``size``."""
    return int(round(size * LOOSE))


def _loose(image: np.ndarray, points: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    crop, pts, _ = crop_face(image, points, loose_size(size), BOX_SCALE * LOOSE)
    return (crop * 255.0 + 0.5).astype(np.uint8), pts.astype(np.float32)


def _labels_of(path: Path, key: str) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        if key not in z.files:
            have = sorted(k for k in z.files if k.endswith(("landmarks_2d", "_fixed")) or "landmarks_2d" in k)
            raise InputError(f"{path}: no label array {key!r} (--labels); this dataset has {have}")
        out = {"points": z[key]}
        frame_key = key.rsplit(".", 1)[0] + ".landmarks_in_frame"
        if frame_key in z.files:
            out["in_frame"] = z[frame_key]
        return out


def synthetic_frames(root: Path | str, labels: str = "landmarks_2d", every: int = 1
                     ) -> list[tuple[Path, str, np.ndarray]]:
    """``(image path, name, (68, 2) points)`` of every ``every``-th frame of every sequence and camera
    of the dataset at ``root`` with enough landmarks in the image, with the ``labels`` array of its
    labels.npz (``cam0.landmarks_2d`` and so on)."""
    root = Path(root)
    if not (root / "manifest.jsonl").is_file():
        raise InputError(f"--dataset {root}: not a dataset folder (no manifest.jsonl)")
    frames = []
    for row in DatasetLayout(root).read_manifest():
        seq = f"seq_{int(row['id']):06d}"
        for cam in row["cameras"]:
            lab = _labels_of(root / seq / "labels.npz", f"{cam}.{labels}")
            for f in range(0, len(lab["points"]), every):
                if "in_frame" in lab and lab["in_frame"][f].mean() < MIN_IN_FRAME:
                    continue
                frames.append((root / seq / cam / f"rgb_{f:05d}.png", f"{seq}/{cam}/{f}", lab["points"][f]))
    if not frames:
        raise InputError(f"--dataset {root}: no frames with {MIN_IN_FRAME:.0%} of the landmarks in the image")
    return frames


def subset(frames: list, n: int | None) -> list:
    """``n`` of ``frames``, the first ``n`` of a fixed permutation (``SUBSET_SEED``) kept in their
    order: the same for a given list whatever the training seed, and nested (500 within 1000)."""
    if n is None or n >= len(frames):
        return frames
    keep = np.sort(np.random.default_rng(SUBSET_SEED).permutation(len(frames))[:n])
    return [frames[i] for i in keep]


def load_frames(frames: list[tuple[Path, str, np.ndarray]], size: int) -> Samples:
    """Loose crops of ``synthetic_frames`` entries."""
    images, points, names = [], [], []
    for path, name, pts in frames:
        rgb, _ = read_image(path)
        img, p = _loose(np.asarray(rgb)[..., :3], pts, size)
        images.append(img), points.append(p), names.append(name)
    return Samples(np.stack(images), np.stack(points), names)


def load_synthetic(root: Path | str, size: int, labels: str = "landmarks_2d", every: int = 1) -> Samples:
    """Loose crops of every ``synthetic_frames`` frame of the dataset at ``root``."""
    return load_frames(synthetic_frames(root, labels, every), size)


def load_real(folder: Path | str, size: int) -> Samples:
    """Loose crops of every annotated photograph in ``folder`` (300-W format, see ``realfaces``)."""
    images, points, names = [], [], []
    for face in list_faces(folder):
        img, pts = _loose(load_rgb(face.image), face.landmarks, size)
        images.append(img), points.append(pts), names.append(face.name)
    return Samples(np.stack(images), np.stack(points), names)
