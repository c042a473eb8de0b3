"""MediaPipe face detection over the frames listed in a realism.py ``frames.json`` (runs in the
benchmark's own venv: mediapipe==0.10.14, numpy<2, opencv-python-headless; no augment import).

Adds ``detected: {short, full}`` and ``scores`` to every record, in place. A detection counts when
its score is >= 0.5 and its box centre lies inside the record's rendered face box.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import mediapipe as mp


def _hit(result, box, w: int, h: int) -> tuple[bool, float]:
    best = 0.0
    for det in result.detections or []:
        b = det.location_data.relative_bounding_box
        cx, cy = (b.xmin + b.width / 2) * w, (b.ymin + b.height / 2) * h
        if box[0] <= cx <= box[2] and box[1] <= cy <= box[3]:
            best = max(best, float(det.score[0]))
    return best >= 0.5, best


def main(path: str) -> None:
    listing = Path(path)
    records = json.loads(listing.read_text())
    fd = mp.solutions.face_detection
    with fd.FaceDetection(model_selection=0, min_detection_confidence=0.3) as short, \
            fd.FaceDetection(model_selection=1, min_detection_confidence=0.3) as full:
        for r in records:
            img = cv2.cvtColor(cv2.imread(str(listing.parent / r["file"])), cv2.COLOR_BGR2RGB)
            h, w = img.shape[:2]
            (s_ok, s_score), (f_ok, f_score) = (_hit(m.process(img), r["face_box"], w, h) for m in (short, full))
            r["detected"] = {"short": s_ok, "full": f_ok}
            r["scores"] = {"short": s_score, "full": f_score}
    listing.write_text(json.dumps(records))


if __name__ == "__main__":
    main(sys.argv[1])
