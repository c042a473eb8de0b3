"""Evaluation of a landmark network on folders of real photographs, through the crop protocol."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from .boxes import BoxProtocol
from .crops import apply_affine, box_affine, crop_face, warp
from .metrics import failure_rate, summary
from .network import LandmarkNet
from .realfaces import list_faces, load_rgb
from .train import predict


@dataclass
class Evaluation:
    """Predictions on one folder of photographs (its faces with a crop box)."""

    name: str
    """The folder's name (``helen_test``)."""
    faces: list[str]
    """Photograph names, in order."""
    crops: np.ndarray
    """(N, S, S, 3) float32 network inputs."""
    pred: np.ndarray
    """(N, 68, 2) predicted landmarks in photograph pixels."""
    gt: np.ndarray
    """(N, 68, 2) annotated landmarks in photograph pixels."""
    affines: np.ndarray
    """(N, 2, 3) photograph -> crop affines."""
    missed: list[str] = field(default_factory=list)
    """Photographs without a detector box (none under the landmark protocol), left out of the arrays."""

    def metrics(self) -> dict[str, object]:
        """``metrics.summary`` of the faces with a box, and the misses: ``n_images``, ``n_missed``,
        ``miss_rate``, ``missed`` and ``failure_rate_10_with_misses`` (a miss counted as a failure)."""
        out = summary(self.pred, self.gt)
        n = len(self.faces) + len(self.missed)
        fails = failure_rate(out["per_face"]) * len(self.faces)
        return out | {"n_images": n, "n_missed": len(self.missed), "miss_rate": len(self.missed) / n,
                      "missed": list(self.missed), "failure_rate_10_with_misses": (fails + len(self.missed)) / n}


def evaluate(model: LandmarkNet, folder: Path | str, device: str = "cpu", boxes: BoxProtocol | None = None
             ) -> Evaluation:
    """Crop every face of ``folder`` by the protocol box (``boxes``; default the landmarks' box),
    predict, map back to photograph pixels."""
    folder = Path(folder)
    size = model.config.size
    faces = list_faces(folder)
    per_face = boxes.crop_boxes(folder, faces) if boxes is not None else None
    kept, missed, crops, affines = [], [], [], []
    for i, face in enumerate(faces):
        if per_face is None:
            crop, _, affine = crop_face(load_rgb(face.image), face.landmarks, size)
        elif per_face[i] is None:
            missed.append(face.name)
            continue
        else:
            affine = box_affine(per_face[i], size)
            crop = warp(load_rgb(face.image), affine, size)
        kept.append(face), crops.append(crop), affines.append(affine)
    if not kept:
        raise InputError(f"--real {folder}: no photograph has a box in --detector-boxes {boxes.file}")
    crops_a, affines_a = np.stack(crops), np.stack(affines)
    pred_crop = predict(model, crops_a, device)
    pred = np.stack([apply_affine(np.linalg.inv(np.vstack([a, [0, 0, 1]]))[:2], p)
                     for a, p in zip(affines_a, pred_crop)])
    return Evaluation(folder.name, [f.name for f in kept], crops_a, pred,
                      np.stack([f.landmarks for f in kept]), affines_a, missed)
