"""PyTorch Dataset over a generated dataset folder: per frame or per window of frames, chosen passes.

Each item is a dict of tensors: images ``rgb`` (3, H, W) float in [0, 1] (sRGB as stored), ``depth``
(H, W) metres, ``normal`` (3, H, W), ``seg`` (H, W) int64; labels ``landmarks_2d`` (68, 2) (2D annotation
convention), ``landmarks_2d_fixed`` (68, 2) (fixed vertices), ``landmarks_visible[_fixed]`` (68,),
``landmarks_occluded_by[_fixed]`` (68,) int8 (render.visibility),
``landmarks_3d_camera`` (68, 3), ``K`` (3, 3), ``extrinsics`` (4, 4), ``head_pose`` (4, 4),
``face_bbox`` / ``face_box_landmarks`` / ``face_box_wider`` (4,), the eye and openness labels of
docs/labels.md, and ``vertices`` (V, 3) when asked for. Windows add a leading time axis (T, ...).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from ..errors import InputError
from .layout import DatasetLayout
from .sequence import DEPTH_PNG_UNIT_M, LABEL_KEYS
from .writers import read_image

PASSES = ("rgb", "depth", "normal", "seg")
LABELS = tuple(k for k in LABEL_KEYS if k != "landmarks_3d_world")  # every label array, camera frame only


@dataclass(frozen=True)
class _Item:
    sequence: str
    camera: str
    start: int


class FaceDataset(Dataset):
    """Frames (``window=1``) or windows of ``window`` consecutive frames of every sequence and camera."""

    def __init__(self, root: Path | str, passes: Sequence[str] = ("rgb", "seg"), window: int = 1,
                 stride: int | None = None, vertices: bool = False, cameras: Sequence[str] | None = None) -> None:
        self.root = Path(root)
        bad = [p for p in passes if p not in PASSES]
        if bad:
            raise InputError(f"passes {bad} unknown; available: {list(PASSES)}")
        if window < 1:
            raise InputError(f"window must be >= 1, got {window}")
        self.passes, self.window, self.vertices = tuple(passes), window, vertices
        stride = stride or window
        rows = DatasetLayout(self.root).read_manifest()
        self.items: list[_Item] = []
        for row in rows:
            seq = f"seq_{int(row['id']):06d}"
            for cam in row["cameras"]:
                if cameras is not None and cam not in cameras:
                    continue
                for start in range(0, row["n_frames"] - window + 1, stride):
                    self.items.append(_Item(seq, cam, start))
        self._labels: dict[str, dict[str, np.ndarray]] = {}

    def __len__(self) -> int:
        return len(self.items)

    def _seq_labels(self, seq: str) -> dict[str, np.ndarray]:
        if seq not in self._labels:  # cached per worker; small compared with the images
            with np.load(self.root / seq / "labels.npz", allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
            if self.vertices:
                with np.load(self.root / seq / "geometry.npz", allow_pickle=False) as z:
                    data["vertices"] = z["vertices"]
            self._labels[seq] = data
        return self._labels[seq]

    def _frame(self, item: _Item, f: int) -> dict[str, torch.Tensor]:
        d = self.root / item.sequence / item.camera
        out: dict[str, torch.Tensor] = {}
        for p in self.passes:
            img, _ = read_image(d / f"{p}_{f:05d}.png")
            if p == "rgb":
                out["rgb"] = torch.from_numpy(img.astype(np.float32) / 255.0).permute(2, 0, 1)
            elif p == "depth":
                out["depth"] = torch.from_numpy(img[..., 0].astype(np.float32) * DEPTH_PNG_UNIT_M)
            elif p == "normal":
                out["normal"] = torch.from_numpy(img.astype(np.float32) / 127.5 - 1.0).permute(2, 0, 1)
            else:
                out["seg"] = torch.from_numpy(img[..., 0].astype(np.int64))
        labels = self._seq_labels(item.sequence)
        for k in LABELS:
            key = f"{item.camera}.{k}"
            if key in labels:
                out[k] = torch.from_numpy(np.asarray(labels[key][f]))
        if self.vertices:
            out["vertices"] = torch.from_numpy(labels["vertices"][f])
        out["time_s"] = torch.tensor(float(labels["times"][f]))
        return out

    def __getitem__(self, index: int) -> dict[str, Any]:
        item = self.items[index]
        frames = [self._frame(item, item.start + k) for k in range(self.window)]
        if self.window == 1:
            sample: dict[str, Any] = frames[0]
        else:
            sample = {k: torch.stack([fr[k] for fr in frames]) for k in frames[0]}
        sample["sequence"], sample["camera"], sample["start"] = item.sequence, item.camera, item.start
        return sample
