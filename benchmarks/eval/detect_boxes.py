"""Face boxes of MediaPipe face detection for ``augment eval sim2real --box detector``.

Runs in the benchmark's own venv (mediapipe==0.10.14, "numpy<2", opencv-python-headless; no augment
import); started with another Python it re-runs itself with ``--venv``'s. One boxes file per model
(short-range and full-range), outside the repository's committed files: the photographs are licensed
for research only, and so is anything derived from them.

    python benchmarks/eval/detect_boxes.py --real ../shared/real-faces/helen_test \
        --real ../shared/real-faces/afw --real ../shared/real-faces/helen_train --out runs/boxes \
        [--models short,full] [--min-score 0.5] [--venv ~/.cache/augment-bench/realism-venv]

writes ``runs/boxes/boxes_short.json`` and ``boxes_full.json``:
``{"format": "augment-face-boxes", "version": 1, "detector": ..., "sets": {FOLDER: {IMAGE: [x0, y0,
x1, y1] | null}}, "scores": {FOLDER: {IMAGE: score | null}}}``, FOLDER the ``--real`` folder's name,
IMAGE the image's path relative to it, boxes in pixels (pixel centres at integer + 0.5), null where
the model found no face. Where it finds several, the one whose centre is nearest the image centre
is kept (the photographs are crops centred on their annotated face), the larger on a tie.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")
MODELS = {"short": 0, "full": 1}
"""MediaPipe ``model_selection`` of each model: 0 short-range (faces within ~2 m), 1 full-range (~5 m)."""


def _venv_python(venv: str) -> None:
    """Re-run this script with the venv's Python when mediapipe is not importable here."""
    try:
        import mediapipe  # noqa: F401
    except ImportError:
        py = Path(venv).expanduser() / "bin" / "python"
        if not py.is_file() or Path(sys.prefix).resolve() == py.parent.parent.resolve():
            raise SystemExit(f"mediapipe is not importable and {py} is not a venv with it (see the docstring)") from None
        os.execv(str(py), [str(py), __file__, *sys.argv[1:]])


def pick(detections, w: int, h: int) -> tuple[list[float], float] | None:
    """The box ``[x0, y0, x1, y1]`` (pixels) and score of the detection nearest the image centre."""
    best, key = None, None
    for det in detections or []:
        b = det.location_data.relative_bounding_box
        x0, y0, bw, bh = b.xmin * w, b.ymin * h, b.width * w, b.height * h
        dist = ((x0 + bw / 2 - w / 2) ** 2 + (y0 + bh / 2 - h / 2) ** 2) ** 0.5
        k = (round(dist, 3), -bw * bh)
        if key is None or k < key:
            best, key = ([x0, y0, x0 + bw, y0 + bh], float(det.score[0])), k
    return best


def detect(folders: list[Path], model: str, min_score: float) -> dict:
    import cv2
    import mediapipe as mp

    sets, scores = {}, {}
    with mp.solutions.face_detection.FaceDetection(model_selection=MODELS[model],
                                                   min_detection_confidence=min_score) as fd:
        for folder in folders:
            boxes, conf = {}, {}
            for img_path in sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES):
                img = cv2.imread(str(img_path))
                if img is None:
                    raise SystemExit(f"{img_path}: cannot read as an image")
                h, w = img.shape[:2]
                hit = pick(fd.process(cv2.cvtColor(img, cv2.COLOR_BGR2RGB)).detections, w, h)
                key = img_path.relative_to(folder).as_posix()
                boxes[key], conf[key] = (hit[0], hit[1]) if hit else (None, None)
            sets[folder.name], scores[folder.name] = boxes, conf
    detector = (f"MediaPipe {mp.__version__} face detection, {model}-range model (model_selection="
                f"{MODELS[model]}), min score {min_score}; nearest the image centre")
    return {"format": "augment-face-boxes", "version": 1, "detector": detector, "sets": sets, "scores": scores}


def write(path: Path, obj: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(obj, f)
    os.replace(tmp, path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--real", action="append", required=True, help="folder of photographs (repeatable)")
    ap.add_argument("--out", required=True, help="folder for boxes_<model>.json (keep it out of the repository)")
    ap.add_argument("--models", default="short,full", help="comma-separated: short, full")
    ap.add_argument("--min-score", type=float, default=0.5, help="MediaPipe min_detection_confidence")
    ap.add_argument("--venv", default="~/.cache/augment-bench/realism-venv", help="venv with mediapipe==0.10.14")
    args = ap.parse_args()
    _venv_python(args.venv)
    folders = [Path(f) for f in args.real]
    for f in folders:
        if not f.is_dir():
            raise SystemExit(f"--real {f}: not a folder")
    for model in args.models.split(","):
        if model not in MODELS:
            raise SystemExit(f"--models: {model!r} is not one of {sorted(MODELS)}")
        result = detect(folders, model, args.min_score)
        out = Path(args.out) / f"boxes_{model}.json"
        write(out, result)
        for name, boxes in result["sets"].items():
            missed = sum(v is None for v in boxes.values())
            print(f"{model:<5} {name:<12} {len(boxes)} images, {missed} without a face "
                  f"({100 * missed / max(len(boxes), 1):.1f} %)")
        print(f"-> {out}")


if __name__ == "__main__":
    main()
