"""``augment export webdataset``: tar shards in the layout the ``webdataset`` package reads.

One sample is one frame of one camera (or, with ``window=N``, N consecutive frames of one camera).
WebDataset groups tar members by the part of the file name before its first dot, so every member
of a sample is ``<key>.<field>`` with a dot-free key::

    seq_000000_cam0_00000.rgb.png      8-bit sRGB
    seq_000000_cam0_00000.depth.png    uint16 camera z, 0.1 mm units (0 = background)
    seq_000000_cam0_00000.normal.png   8-bit camera-space normals, (n + 1) / 2
    seq_000000_cam0_00000.seg.png      uint8 class id
    seq_000000_cam0_00000.json         that frame's labels (lists) and where the sample came from
    seq_000000_cam0_00000.<label>.npy  each label array of labels.npz, e.g. landmarks_2d.npy (68, 2);
                                       K is ``intrinsics.npy`` (WebDataset lower-cases field names)

A window sample (key = its first frame) has ``rgb_000.png`` … per frame, one ``json`` with a list
of frames, and ``.npy`` arrays with a leading time axis (T, ...). WebDataset's image decoders turn
every PNG into 8 bits; decode the 16-bit depth first with :func:`decode_depth_png`::

    webdataset.WebDataset(urls).decode(webdataset.handle_extension("depth.png", decode_depth_png), "rgb8")
 ``export.json`` beside the
shards records what was written. An export replaces the folder's previous export in one rename;
a folder holding anything else is refused rather than overwritten.
"""

from __future__ import annotations

import io
import json
import tarfile
from itertools import islice
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..errors import InputError
from ..io.paths import atomic_dir
from .layout import DatasetLayout
from .sequence import DEPTH_PNG_UNIT_M

IMAGE_PASSES = ("rgb", "depth", "normal", "seg")
MARKER = "export.json"
FORMAT = "augment-webdataset-1"
_FIELD = {"K": "intrinsics"}
"""labels.npz names that are not lower case, as sample fields (readers lower-case field names)."""


def sample_key(sequence: str, camera: str, frame: int) -> str:
    """``seq_000000_cam0_00000``: no dots (WebDataset splits the key off at the first dot)."""
    return f"{sequence}_{camera.replace('.', '-')}_{frame:05d}"


def _windows(root: Path, window: int, stride: int) -> Iterator[tuple[dict[str, Any], str, int]]:
    """(manifest row, camera, first frame) of every sample, in dataset order."""
    for row in DatasetLayout(root).read_manifest():
        for cam in row["cameras"]:
            for start in range(0, row["n_frames"] - window + 1, stride):
                yield row, cam, start


class _SequenceLabels:
    """labels.json / labels.npz of the sequence being exported (samples come in sequence order)."""

    def __init__(self, root: Path) -> None:
        self.root, self.name = root, ""
        self.json: dict[str, Any] = {}
        self.arrays: dict[str, np.ndarray] = {}

    def load(self, seq: str) -> "_SequenceLabels":
        if seq != self.name:
            self.json = json.loads((self.root / seq / "labels.json").read_text())
            with np.load(self.root / seq / "labels.npz", allow_pickle=False) as z:
                self.arrays = {k: z[k] for k in z.files}
            self.name = seq
        return self

    def frame(self, seq: str, cam: str, f: int) -> dict[str, Any]:
        lab = self.json["frames"][f]
        return {"sequence": seq, "camera": cam, "frame": f, "time_s": lab["time_s"],
                "image_size": self.json["image_size"][cam], **lab["cameras"][cam], "head_pose": lab.get("head_pose")}

    def camera_arrays(self, cam: str, frames: slice) -> dict[str, np.ndarray]:
        prefix = f"{cam}."
        return {_FIELD.get(k[len(prefix):], k[len(prefix):]): self.arrays[k][frames] for k in sorted(self.arrays)
                if k.startswith(prefix)}


def _add(tar: tarfile.TarFile, name: str, data: bytes) -> None:
    info = tarfile.TarInfo(name)
    info.size, info.mode, info.mtime = len(data), 0o644, 0  # fixed metadata: the same dataset gives the same bytes
    tar.addfile(info, io.BytesIO(data))


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(a), allow_pickle=False)
    return buf.getvalue()


def _add_sample(tar: tarfile.TarFile, root: Path, labels: _SequenceLabels, row: dict[str, Any], cam: str,
                start: int, window: int) -> None:
    seq = f"seq_{int(row['id']):06d}"
    key = sample_key(seq, cam, start)
    labels.load(seq)
    for k in range(window):
        f = start + k
        for p in IMAGE_PASSES:
            src = root / seq / cam / f"{p}_{f:05d}.png"
            if not src.is_file():
                raise InputError(f"{str(src)!r} is missing (was the dataset written with png images?)")
            _add(tar, f"{key}.{p}.png" if window == 1 else f"{key}.{p}_{k:03d}.png", src.read_bytes())
    frames = [labels.frame(seq, cam, start + k) for k in range(window)]
    meta = frames[0] if window == 1 else {"sequence": seq, "camera": cam, "start": start, "window": window,
                                          "frames": frames}
    _add(tar, f"{key}.json", json.dumps(meta).encode())
    arrays = labels.camera_arrays(cam, slice(start, start + window))
    arrays["time_s"] = labels.arrays["times"][start:start + window]
    for name, a in arrays.items():
        _add(tar, f"{key}.{name}.npy", _npy(a[0] if window == 1 else a))


def _check_owned(out: Path) -> None:
    """Refuse to replace ``out`` unless it is absent, empty, or a previous export (shards + marker)."""
    if not out.exists():
        return
    if not out.is_dir():
        raise InputError(f"--out {str(out)!r} is a file; the WebDataset export needs a folder")
    foreign = [p.name for p in out.iterdir() if not (p.name == MARKER or (p.name.startswith("shard-")
                                                                            and p.name.endswith(".tar")))]
    if foreign:
        raise InputError(f"--out {str(out)!r} holds {foreign[0]!r}, which is not a WebDataset export's; "
                         "choose an empty or new folder")


def export_webdataset(root: Path, out: Path, shard_size: int = 1000, window: int = 1, stride: int | None = None
                      ) -> list[Path]:
    """Write ``out/shard-000000.tar`` … (``shard_size`` samples each) and ``out/export.json``; returns the shards.

    window: frames per sample (1: one frame of one camera); stride: first-frame step between
    windows (default ``window``). A previous export in ``out`` is replaced as a whole.
    """
    if shard_size < 1:
        raise InputError(f"--shard-size must be >= 1, got {shard_size}")
    if window < 1:
        raise InputError(f"--window must be >= 1, got {window}")
    stride = window if stride is None else stride
    if stride < 1:
        raise InputError(f"--stride must be >= 1, got {stride}")
    rows = DatasetLayout(root).read_manifest()
    if rows and window > max(r["n_frames"] for r in rows):
        raise InputError(f"--window {window} is longer than every sequence (the longest has "
                         f"{max(r['n_frames'] for r in rows)} frames)")
    _check_owned(out)
    samples, labels = _windows(root, window, stride), _SequenceLabels(root)
    names: list[str] = []
    n_samples = 0
    with atomic_dir(out, prefix=f".{out.name}.tmp-", replace=True) as tmp:
        while chunk := list(islice(samples, shard_size)):
            name = f"shard-{len(names):06d}.tar"
            with tarfile.open(tmp / name, "w", format=tarfile.PAX_FORMAT) as tar:
                for row, cam, start in chunk:
                    _add_sample(tar, root, labels, row, cam, start, window)
            names.append(name)
            n_samples += len(chunk)
        last = max(len(names) - 1, 0)
        marker = {"format": FORMAT, "dataset": str(root.resolve()), "samples": n_samples, "shards": names,
                  "pattern": f"shard-{{000000..{last:06d}}}.tar", "window": window, "stride": stride,
                  "images": list(IMAGE_PASSES), "depth_png_unit_m": DEPTH_PNG_UNIT_M}
        (tmp / MARKER).write_text(json.dumps(marker, indent=2) + "\n")
    return [out / n for n in names]


def decode_depth_png(data: bytes) -> np.ndarray:
    """Bytes of a ``depth.png`` field → (H, W) float32 camera z in metres (0 = background)."""
    from PIL import Image

    with Image.open(io.BytesIO(data)) as img:
        units = np.asarray(img)
    if units.dtype != np.uint16:
        raise InputError(f"depth.png: expected a 16-bit PNG, got {units.dtype} pixels")
    return units.astype(np.float32) * np.float32(DEPTH_PNG_UNIT_M)
