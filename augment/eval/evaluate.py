"""Evaluation of a landmark network on folders of real photographs, through the crop protocol."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .crops import apply_affine, crop_face
from .metrics import summary
from .network import LandmarkNet
from .realfaces import list_faces, load_rgb
from .train import predict


@dataclass
class Evaluation:
    """Predictions on one folder of photographs."""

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

    def metrics(self) -> dict[str, object]:
        return summary(self.pred, self.gt)


def evaluate(model: LandmarkNet, folder: Path | str, device: str = "cpu") -> Evaluation:
    """Crop every face of ``folder`` by the protocol box, predict, map back to photograph pixels."""
    folder = Path(folder)
    size = model.config.size
    faces = list_faces(folder)
    crops, affines = [], []
    for face in faces:
        crop, _, affine = crop_face(load_rgb(face.image), face.landmarks, size)
        crops.append(crop), affines.append(affine)
    crops_a, affines_a = np.stack(crops), np.stack(affines)
    pred_crop = predict(model, crops_a, device)
    pred = np.stack([apply_affine(np.linalg.inv(np.vstack([a, [0, 0, 1]]))[:2], p)
                     for a, p in zip(affines_a, pred_crop)])
    return Evaluation(folder.name, [f.name for f in faces], crops_a, pred,
                      np.stack([f.landmarks for f in faces]), affines_a)
