"""PyTorch Dataset over a generated dataset folder: per frame or per window of frames, chosen passes.

Each item is a dict of tensors: images ``rgb`` (3, H, W) float in [0, 1] (sRGB as stored), ``depth``
(H, W) metres, ``normal`` (3, H, W), ``seg`` (H, W) int64; with ``exr=`` the float EXR channels
``exr_rgb`` (3, H, W) linear, ``exr_alpha`` / ``exr_depth`` (H, W) metres, ``exr_seg`` (H, W) int64,
``exr_normal`` / ``exr_position`` (3, H, W), ``exr_uv`` (2, H, W); labels ``landmarks_2d`` (68, 2) (2D
annotation convention), ``landmarks_2d_fixed`` (68, 2) (fixed vertices), ``landmarks_visible[_fixed]`` /
``landmarks_in_frame[_fixed]`` (68,), ``landmarks_occluded_by[_fixed]`` (68,) int8 (render.visibility),
``landmarks_3d_world`` / ``landmarks_3d_camera`` (68, 3), ``K`` (3, 3), ``extrinsics`` (4, 4), ``head_pose``
(4, 4), ``face_bbox`` / ``face_box_landmarks`` / ``face_box_wider`` (4,), the eye and openness labels of
docs/labels.md, ``image_size`` (2,) = (W, H), ``time_s`` (); and ``vertices`` (V, 3) rig space with
``rig_to_world`` (4, 4) when asked for. Windows add a leading time axis (T, ...). ``collate`` batches
items of different image sizes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import torch
from torch.utils.data import Dataset, default_collate

from ..errors import InputError
from .layout import DatasetLayout
from .sequence import DEPTH_PNG_UNIT_M, LABEL_KEYS
from ..io.files import read_image

PASSES = ("rgb", "depth", "normal", "seg")
EXR_PASSES = {"rgb": ("R", "G", "B"), "alpha": ("A",), "depth": ("depth",), "seg": ("seg",),
              "normal": ("normal.x", "normal.y", "normal.z"), "position": ("position.x", "position.y", "position.z"),
              "uv": ("uv.x", "uv.y")}
"""EXR pass name → its channels in ``frame_XXXXX.exr`` (uv and position only where the renderer wrote them)."""
LABELS = LABEL_KEYS  # every label array of labels.npz, landmarks_3d_world included
IMAGES = set(PASSES) | {f"exr_{p}" for p in EXR_PASSES}
"""Item keys whose last two axes are (H, W)."""


@dataclass(frozen=True)
class _Item:
    sequence: str
    camera: str
    start: int


class FaceDataset(Dataset):
    """Frames (``window=1``) or windows of ``window`` consecutive frames of every sequence and camera.

    passes: PNG passes (``PASSES``); exr: EXR passes (``EXR_PASSES`` keys), read from the float EXR
    files of a dataset written with ``images: [exr]``; vertices: add the rig-space vertices and
    ``rig_to_world``; transform: called on every item (a dict) and its result returned instead.
    """

    def __init__(self, root: Path | str, passes: Sequence[str] = ("rgb", "seg"), window: int = 1,
                 stride: int | None = None, vertices: bool = False, cameras: Sequence[str] | None = None,
                 exr: Sequence[str] = (), transform: Callable[[dict[str, Any]], Any] | None = None) -> None:
        self.root = Path(root)
        for what, given, known in (("passes", passes, PASSES), ("exr passes", exr, EXR_PASSES)):
            bad = [p for p in given if p not in known]
            if bad:
                raise InputError(f"{what} {bad} unknown; available: {list(known)}")
        if window < 1:
            raise InputError(f"window must be >= 1, got {window}")
        if transform is not None and not callable(transform):
            raise InputError(f"transform must be callable, got {type(transform).__name__}")
        self.passes, self.exr, self.window, self.vertices = tuple(passes), tuple(exr), window, vertices
        self.transform = transform
        rows = DatasetLayout(self.root).read_manifest()
        self.items = _index(rows, window, stride or window, cameras, self.root)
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
                    if "rig_to_world" in z.files:
                        data["rig_to_world"] = z["rig_to_world"]
            self._labels[seq] = data
        return self._labels[seq]

    def _frame(self, item: _Item, f: int) -> dict[str, torch.Tensor]:
        d = self.root / item.sequence / item.camera
        out: dict[str, torch.Tensor] = {}
        for p in self.passes:
            img, _ = read_image(d / f"{p}_{f:05d}.png")
            out[p] = _png_pass(p, img)
        if self.exr:
            out.update(_exr_passes(d / f"frame_{f:05d}.exr", self.exr))
        if out:
            h, w = next(iter(out.values())).shape[-2:]
            out["image_size"] = torch.tensor([w, h])
        labels = self._seq_labels(item.sequence)
        for k in LABELS:
            key = f"{item.camera}.{k}"
            if key in labels:
                out[k] = torch.from_numpy(np.asarray(labels[key][f]))
        for k in ("vertices", "rig_to_world"):
            if self.vertices and k in labels:
                out[k] = torch.from_numpy(labels[k][f])
        out["time_s"] = torch.tensor(float(labels["times"][f]))
        return out

    def __getitem__(self, index: int) -> Any:
        item = self.items[index]
        frames = [self._frame(item, item.start + k) for k in range(self.window)]
        if self.window == 1:
            sample: dict[str, Any] = frames[0]
        else:
            sample = {k: torch.stack([fr[k] for fr in frames]) for k in frames[0]}
        sample["sequence"], sample["camera"], sample["start"] = item.sequence, item.camera, item.start
        return sample if self.transform is None else self.transform(sample)


def _index(rows: list[dict[str, Any]], window: int, stride: int, cameras: Sequence[str] | None, root: Path
           ) -> list[_Item]:
    """Every (sequence, camera, first frame) of the dataset; an empty result is an error, not a silent 0."""
    if stride < 1:
        raise InputError(f"stride must be >= 1, got {stride}")
    known = {cam for row in rows for cam in row["cameras"]}
    if cameras is not None and not set(cameras) & known:
        raise InputError(f"cameras {list(cameras)} are not in {str(root)!r}; it has {sorted(known)}")
    longest = max((row["n_frames"] for row in rows), default=0)
    if rows and window > longest:
        raise InputError(f"window {window} is longer than every sequence of {str(root)!r} "
                         f"(the longest has {longest} frames)")
    items = []
    for row in rows:
        seq = f"seq_{int(row['id']):06d}"
        for cam in row["cameras"]:
            if cameras is None or cam in cameras:
                items.extend(_Item(seq, cam, start) for start in range(0, row["n_frames"] - window + 1, stride))
    return items


def _png_pass(name: str, img: np.ndarray) -> torch.Tensor:
    """A stored PNG pass (H, W, C) → its tensor in the units of the module docstring."""
    if name == "rgb":
        return torch.from_numpy(img.astype(np.float32) / 255.0).permute(2, 0, 1)
    if name == "depth":
        return torch.from_numpy(img[..., 0].astype(np.float32) * DEPTH_PNG_UNIT_M)
    if name == "normal":
        return torch.from_numpy(img.astype(np.float32) / 127.5 - 1.0).permute(2, 0, 1)
    return torch.from_numpy(img[..., 0].astype(np.int64))


def _exr_passes(path: Path, names: Sequence[str]) -> dict[str, torch.Tensor]:
    """The chosen EXR passes of one frame file, by channel name (the file's channel order is its own)."""
    if not path.is_file():
        raise InputError(f"{str(path)!r} is missing (exr passes need a dataset written with images: [exr])")
    img, channels = read_image(path)
    col = {c: i for i, c in enumerate(channels)}
    out = {}
    for name in names:
        missing = [c for c in EXR_PASSES[name] if c not in col]
        if missing:
            raise InputError(f"{str(path)!r} has no {name!r} channels {missing}; it has {list(channels)}")
        a = np.stack([img[..., col[c]] for c in EXR_PASSES[name]]).astype(np.float32)
        t = torch.from_numpy(a[0] if a.shape[0] == 1 else a)
        out[f"exr_{name}"] = t.round().long() if name == "seg" else t
    return out


def collate(batch: list[dict[str, Any]]) -> dict[str, Any]:
    """``default_collate`` for items whose images differ in size: every image key (``IMAGES``) is
    padded at the bottom and right to the batch's largest H and W with zeros (background in seg
    and depth), so pixel coordinates of the labels stay valid; ``image_size`` (B, 2) = (W, H) gives
    each item's own region. Items of one size are batched exactly as ``default_collate`` does."""
    sizes = {tuple(v.shape[-2:]) for item in batch for k, v in item.items() if k in IMAGES}
    if len(sizes) <= 1:
        return default_collate(batch)
    h = max(s[0] for s in sizes)
    w = max(s[1] for s in sizes)
    padded = []
    for item in batch:
        padded.append({k: torch.nn.functional.pad(v, (0, w - v.shape[-1], 0, h - v.shape[-2]))
                       if k in IMAGES else v for k, v in item.items()})
    return default_collate(padded)
