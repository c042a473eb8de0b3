"""Landmark-error metrics of the 300-W literature, pure numpy. Every array is (N, 68, 2) pixels.

- NME: the mean point-to-point distance of a face over a normaliser: the inter-ocular distance
  (outer eye corners, points 36 and 45, 0-based), the inter-pupil distance (centres of the two
  eyes' six points, 36-41 and 42-47) or the diagonal of the ground-truth landmarks' bounding box;
- per region (jaw, brows, nose, eyes, mouth), inter-ocular;
- failure rate: the fraction of faces with inter-ocular NME above 10 %;
- AUC at a threshold t: the cumulative error distribution (fraction of faces with NME <= e)
  integrated over e in [0, t], divided by t (1 = every face perfect, 0 = every face at or above t).
"""

from __future__ import annotations

import numpy as np

REGIONS = {"jaw": range(0, 17), "brows": range(17, 27), "nose": range(27, 36), "eyes": range(36, 48),
           "mouth": range(48, 68)}
"""iBUG-68 point ranges (0-based) of each face region."""
FAILURE_THRESHOLD = 0.10
AUC_THRESHOLDS = (0.08, 0.10)


def inter_ocular(gt: np.ndarray) -> np.ndarray:
    """(N,) distance between the outer eye corners (36, 45)."""
    return np.linalg.norm(gt[:, 36] - gt[:, 45], axis=-1)


def inter_pupil(gt: np.ndarray) -> np.ndarray:
    """(N,) distance between the centres of the eyes' points (36-41, 42-47)."""
    return np.linalg.norm(gt[:, 36:42].mean(axis=1) - gt[:, 42:48].mean(axis=1), axis=-1)


def box_diagonal(gt: np.ndarray) -> np.ndarray:
    """(N,) diagonal of each face's landmark bounding box."""
    return np.linalg.norm(gt.max(axis=1) - gt.min(axis=1), axis=-1)


NORMALISERS = {"inter_ocular": inter_ocular, "inter_pupil": inter_pupil, "box_diagonal": box_diagonal}


def point_errors(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """(N, 68) Euclidean distance of each predicted point to its ground truth."""
    pred, gt = np.asarray(pred, dtype=np.float64), np.asarray(gt, dtype=np.float64)
    if pred.shape != gt.shape or pred.ndim != 3 or pred.shape[1:] != (68, 2):
        raise ValueError(f"expected two (N, 68, 2) arrays, got {pred.shape} and {gt.shape}")
    return np.linalg.norm(pred - gt, axis=-1)


def nme(pred: np.ndarray, gt: np.ndarray, norm: str = "inter_ocular", points: range | None = None) -> np.ndarray:
    """(N,) per-face NME (a fraction, not %) over ``points`` (default all 68) by ``norm``."""
    err = point_errors(pred, gt)
    idx = list(points) if points is not None else slice(None)
    gt = np.asarray(gt, dtype=np.float64)
    return err[:, idx].mean(axis=1) / NORMALISERS[norm](gt)


def failure_rate(errors: np.ndarray, threshold: float = FAILURE_THRESHOLD) -> float:
    """Fraction of faces whose error exceeds ``threshold``."""
    return float(np.mean(np.asarray(errors) > threshold))


def auc(errors: np.ndarray, threshold: float) -> float:
    """Area under the CED over [0, threshold], normalised to [0, 1]. Exact: each face adds
    ``max(0, threshold - error)`` to the integral."""
    e = np.asarray(errors, dtype=np.float64)
    return float(np.mean(np.clip(threshold - e, 0.0, None)) / threshold)


def ced(errors: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Fraction of faces with error <= each threshold."""
    e = np.sort(np.asarray(errors, dtype=np.float64))
    return np.searchsorted(e, thresholds, side="right") / max(len(e), 1)


def summary(pred: np.ndarray, gt: np.ndarray) -> dict[str, object]:
    """Every metric of one evaluation set; NMEs and rates as fractions. ``per_face`` holds the (N,)
    inter-ocular NMEs."""
    io = nme(pred, gt, "inter_ocular")
    out: dict[str, object] = {"n_faces": int(len(io))}
    for norm in NORMALISERS:
        out[f"nme_{norm}"] = float(np.mean(io if norm == "inter_ocular" else nme(pred, gt, norm)))
    out["nme_regions"] = {name: float(np.mean(nme(pred, gt, "inter_ocular", idx))) for name, idx in REGIONS.items()}
    out["failure_rate_10"] = failure_rate(io)
    for t in AUC_THRESHOLDS:
        out[f"auc_{round(t * 100)}"] = auc(io, t)
    out["per_face"] = [float(v) for v in io]
    return out
