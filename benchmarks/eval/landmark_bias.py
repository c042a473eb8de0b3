"""Signed landmark bias of a trained sim2real network on real photographs: is a region's error a
convention offset (every face off the same way) or scatter? Per face, the error of each point is put in
the face's own frame (x along the annotated outer eye corners 36 -> 45, y down, perpendicular to it)
and divided by the inter-ocular distance; the jaw (0-16) also gets the error along its outward normal
(from the annotated landmarks' centroid through the point; negative = inside the annotated outline).

    PYTHONPATH=. python3 benchmarks/eval/landmark_bias.py --run runs/NAME [--stage synthetic] \
        --real ../shared/real-faces/helen_test --real ../shared/real-faces/afw

Prints one JSON line per folder and region: the mean signed error (x, y, outward for the jaw) with its
standard error over faces, and the mean unsigned NME of the region for scale. With ``--translate-from
DIR`` (real photographs with annotations, e.g. HELEN train) it also fits a label translation there, the
mean error of each point in the *predicted* face's frame (so no test annotation is used to apply it),
and prints each folder's inter-ocular NME per region before and after subtracting it. Nothing is written.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

REGIONS = {"jaw": range(0, 17), "brows": range(17, 27), "nose": range(27, 36), "eyes": range(36, 48),
           "mouth": range(48, 68)}


def face_frame_errors(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((N, 68, 2) errors in each face's eye-line frame over its IOD, (N, 17) jaw error along the outward normal)."""
    axis = gt[:, 45] - gt[:, 36]
    iod = np.linalg.norm(axis, axis=1)
    ex = axis / iod[:, None]
    ey = np.stack([-ex[:, 1], ex[:, 0]], 1)  # x rotated +90 degrees: down the face in image coordinates
    d = pred - gt
    local = np.stack([np.einsum("nkd,nd->nk", d, ex), np.einsum("nkd,nd->nk", d, ey)], -1) / iod[:, None, None]
    out = gt[:, :17] - gt.mean(axis=1, keepdims=True)
    out /= np.linalg.norm(out, axis=2, keepdims=True)
    outward = np.einsum("nkd,nkd->nk", d[:, :17], out) / iod[:, None]
    return local, outward


def predicted_frames(pred: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """((N, 2) x axis, (N, 2) y axis, (N,) scale) of each face's frame from its predicted eye corners."""
    axis = pred[:, 45] - pred[:, 36]
    scale = np.linalg.norm(axis, axis=1)
    ex = axis / scale[:, None]
    return ex, np.stack([-ex[:, 1], ex[:, 0]], 1), scale


def translation_offsets(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """(68, 2) mean of (gt - pred) per point in the predicted faces' frames, over the predicted IOD."""
    ex, ey, scale = predicted_frames(pred)
    d = gt - pred
    local = np.stack([np.einsum("nkd,nd->nk", d, ex), np.einsum("nkd,nd->nk", d, ey)], -1)
    return (local / scale[:, None, None]).mean(0)


def translate(pred: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(N, 68, 2) predictions moved by ``offsets`` (68, 2) in each predicted face's frame."""
    ex, ey, scale = predicted_frames(pred)
    return pred + scale[:, None, None] * (offsets[None, :, 0:1] * ex[:, None] + offsets[None, :, 1:2] * ey[:, None])


def region_nme(pred: np.ndarray, gt: np.ndarray) -> dict[str, float]:
    """Inter-ocular NME (outer eye corners) of all points and per region."""
    iod = np.linalg.norm(gt[:, 45] - gt[:, 36], axis=1)
    err = np.linalg.norm(pred - gt, axis=2) / iod[:, None]
    return {"all": float(err.mean())} | {name: float(err[:, list(idx)].mean()) for name, idx in REGIONS.items()}


def mean_se(x: np.ndarray) -> tuple[float, float]:
    """Mean over faces of the per-face means, and its standard error."""
    per_face = x.mean(axis=1)
    return float(per_face.mean()), float(per_face.std(ddof=1) / np.sqrt(len(per_face)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", type=Path, required=True, help="an `augment eval sim2real` output folder")
    ap.add_argument("--stage", default="synthetic", help="which stage's checkpoint (synthetic, real, finetune)")
    ap.add_argument("--real", type=Path, action="append", required=True, help="folder of image + .pts")
    ap.add_argument("--translate-from", type=Path, help="folder of image + .pts to fit the label translation on")
    args = ap.parse_args()
    from augment.eval.evaluate import evaluate
    from augment.eval.train import load_model

    model = load_model(args.run / args.stage / "checkpoint")
    offsets = None
    if args.translate_from is not None:
        fit = evaluate(model, args.translate_from)
        offsets = translation_offsets(fit.pred.astype(np.float64), fit.gt.astype(np.float64))
        print(json.dumps({"translation_from": args.translate_from.name, "faces": len(fit.faces),
                          "brows_mean_offset_iod": offsets[17:27].mean(0).tolist(),
                          "jaw_mean_offset_iod": offsets[0:17].mean(0).tolist()}))
    for folder in args.real:
        ev = evaluate(model, folder)
        local, outward = face_frame_errors(ev.pred.astype(np.float64), ev.gt.astype(np.float64))
        nme = np.linalg.norm(local, axis=2)
        for name, idx in REGIONS.items():
            idx = list(idx)
            row = {"set": folder.name, "region": name, "faces": len(ev.faces),
                   "x": mean_se(local[:, idx, 0]), "y": mean_se(local[:, idx, 1]), "nme": float(nme[:, idx].mean())}
            if name == "jaw":
                row["outward"] = mean_se(outward)
            print(json.dumps(row))
        if offsets is not None:
            pred, gt = ev.pred.astype(np.float64), ev.gt.astype(np.float64)
            print(json.dumps({"set": folder.name, "nme_before": region_nme(pred, gt),
                              "nme_translated": region_nme(translate(pred, offsets), gt)}))


if __name__ == "__main__":
    main()
