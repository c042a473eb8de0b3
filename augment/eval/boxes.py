"""The face-box protocols of ``augment eval sim2real``: the box from the ground-truth landmarks
(``landmarks``, the 300-W protocol of ``crops``) or a face detector's box (``detector``).

**Boxes file** (JSON): ``{"sets": {FOLDER: {IMAGE: [x0, y0, x1, y1] | null}}}`` with optional
``format`` (``augment-face-boxes``), ``version`` (1), ``detector`` (free text) and ``scores``.
FOLDER is a ``--real`` (or ``--real-train``) folder's name, IMAGE an image's path relative to that
folder, the box in pixels (pixel centres at integer + 0.5). An image that is absent or null has no
detection: a *miss*, counted in the report's miss rate and left out of its NME and AUC.

**Map.** A network trained on landmark-box crops needs a detector's box moved onto that
convention. The standard fix is a fixed linear map, here four numbers: with a detector box of
centre (dx, dy), width w and height h, the landmarks' bounding box is estimated as centre
(dx + offset_x·w, dy + offset_y·h), size (scale_x·w, scale_y·h); the crop box then follows
``crops.landmark_box`` (square, ``BOX_SCALE`` × the larger side). Each number is the median over
the fitting faces of its per-face ratio (robust to the odd wrong detection), fitted on the
training side's photographs (``--box-fit``, by default ``--real-train``), never on an evaluation set.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .crops import BOX_SCALE
from .realfaces import RealFace, list_faces

BOXES_FORMAT = "augment-face-boxes"
TOP_KEYS = {"format", "version", "detector", "sets", "scores"}


@dataclass(frozen=True)
class BoxMap:
    """Detector box -> landmarks' bounding box (see the module docstring)."""

    scale_x: float
    """Landmark-box width over detector-box width."""
    scale_y: float
    """Landmark-box height over detector-box height."""
    offset_x: float
    """Landmark-box centre minus detector-box centre, x, over the detector-box width."""
    offset_y: float
    """The same in y, over the detector-box height."""

    def crop_boxes(self, det: np.ndarray) -> np.ndarray:
        """(N, 3) crop boxes ``[cx, cy, side]`` of (N, 4) detector boxes ``[x0, y0, x1, y1]``."""
        det = np.asarray(det, dtype=np.float64).reshape(-1, 4)
        w, h = det[:, 2] - det[:, 0], det[:, 3] - det[:, 1]
        cx = 0.5 * (det[:, 0] + det[:, 2]) + self.offset_x * w
        cy = 0.5 * (det[:, 1] + det[:, 3]) + self.offset_y * h
        return np.stack([cx, cy, BOX_SCALE * np.maximum(self.scale_x * w, self.scale_y * h)], axis=1)


def fit_box_map(det: np.ndarray, landmarks: np.ndarray) -> BoxMap:
    """The map of (N, 4) detector boxes onto the bounding boxes of their (N, 68, 2) landmarks."""
    det, pts = np.asarray(det, dtype=np.float64), np.asarray(landmarks, dtype=np.float64)
    if len(det) == 0:
        raise ValueError("fit_box_map: no faces")
    lo, hi = pts.min(axis=1), pts.max(axis=1)
    size = det[:, 2:] - det[:, :2]
    centre_off = 0.5 * (lo + hi) - 0.5 * (det[:, :2] + det[:, 2:])
    sx, sy = np.median((hi - lo) / size, axis=0)
    ox, oy = np.median(centre_off / size, axis=0)
    return BoxMap(float(sx), float(sy), float(ox), float(oy))


def _entry(path: Path, where: str, value: Any) -> np.ndarray | None:
    if value is None:
        return None
    ok = isinstance(value, list) and len(value) == 4 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    if ok and value[2] > value[0] and value[3] > value[1]:
        return np.array(value, dtype=np.float64)
    raise InputError(f"{path}: {where}: expected null or [x0, y0, x1, y1] (4 finite numbers, x1 > x0, "
                     f"y1 > y0), got {json.dumps(value)[:80]}")


def read_boxes(path: Path | str) -> dict[str, dict[str, np.ndarray | None]]:
    """Every set of a boxes file: ``{folder name: {image path: (4,) box or None}}``."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"--detector-boxes {path}: cannot read as JSON ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("sets"), dict):
        raise InputError(f"{path}: expected an object with 'sets': {{folder: {{image: [x0, y0, x1, y1]}}}}")
    if set(data) - TOP_KEYS:
        raise InputError(f"{path}: unknown key(s) {sorted(set(data) - TOP_KEYS)}; expected {sorted(TOP_KEYS)}")
    if data.get("format", BOXES_FORMAT) != BOXES_FORMAT or data.get("version", 1) != 1:
        raise InputError(f"{path}: expected format {BOXES_FORMAT!r} version 1, got "
                         f"{data.get('format')!r} version {data.get('version')!r}")
    out = {}
    for name, boxes in data["sets"].items():
        if not isinstance(boxes, dict):
            raise InputError(f"{path}: sets.{name}: expected an object {{image: [x0, y0, x1, y1] | null}}")
        out[name] = {key: _entry(path, f"sets.{name}.{key}", v) for key, v in boxes.items()}
    return out


class BoxProtocol:
    """Where each face's crop box comes from; ``None`` from ``crop_boxes`` means the landmarks' box."""

    def __init__(self, kind: str, boxes_file: str | None = None, fit_folder: str | None = None):
        self.kind, self.file, self.fit_folder = kind, boxes_file, fit_folder
        self.boxes, self.map, self.fit_counts, self.detector = None, None, None, None
        if kind == "landmarks":
            return
        self.boxes = read_boxes(boxes_file)
        raw = json.loads(Path(boxes_file).read_text())
        self.detector = raw.get("detector")
        faces = list_faces(fit_folder)
        det = self._detections(Path(fit_folder), faces)
        hits = [(d, f.landmarks) for d, f in zip(det, faces) if d is not None]
        if not hits:
            raise InputError(f"--box-fit {fit_folder}: no face of it has a box in {boxes_file}")
        self.map = fit_box_map(np.stack([d for d, _ in hits]), np.stack([p for _, p in hits]))
        self.fit_counts = {"faces": len(hits), "missed": len(faces) - len(hits)}

    def _detections(self, folder: Path, faces: list[RealFace]) -> list[np.ndarray | None]:
        if folder.name not in self.boxes:
            raise InputError(f"{self.file}: no set {folder.name!r} (the folder's name) in 'sets'; it has "
                             f"{sorted(self.boxes)}")
        boxes = self.boxes[folder.name]
        return [boxes.get(f.image.relative_to(folder).as_posix()) for f in faces]

    def crop_boxes(self, folder: Path | str, faces: list[RealFace]) -> list[np.ndarray | None] | None:
        """(3,) crop box ``[cx, cy, side]`` per face of ``folder`` (None: a miss), or None for the
        landmark protocol."""
        if self.kind == "landmarks":
            return None
        return [None if d is None else self.map.crop_boxes(d)[0] for d in self._detections(Path(folder), faces)]

    def to_json(self, description: str) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind, "description": description}
        if self.kind == "detector":
            out |= {"detector_boxes": str(self.file), "detector": self.detector,
                    "map": {**asdict(self.map), "fitted_on": str(self.fit_folder), **self.fit_counts},
                    "misses": "a photograph without a detector box is a miss: counted in miss_rate and in "
                              "failure_rate_10_with_misses, left out of every NME, FR@10 and AUC",
                    "training_crops": "landmark boxes (with the augmentations' scale and shift jitter)"}
        return out
