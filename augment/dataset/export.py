"""COCO keypoint annotations of a generated dataset, for ``augment export coco`` (WebDataset shards
are written by :mod:`.shards`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .layout import DatasetLayout

# iBUG 68 skeleton (0-based index pairs): jaw, brows, nose, eyes, outer and inner lips.
_CHAINS = [range(0, 17), range(17, 22), range(22, 27), range(27, 31), range(31, 36)]
_LOOPS = [range(36, 42), range(42, 48), range(48, 60), range(60, 68)]
SKELETON = [[a, a + 1] for c in _CHAINS for a in list(c)[:-1]] + [
    [list(loop)[k], list(loop)[(k + 1) % len(loop)]] for loop in _LOOPS for k in range(len(loop))]


def _frames(root: Path) -> Iterator[tuple[dict[str, Any], str, int, dict[str, Any]]]:
    """(manifest row, camera, frame index, that frame's labels + image size) over the whole dataset."""
    for row in DatasetLayout(root).read_manifest():
        seq = root / f"seq_{int(row['id']):06d}"
        labels = json.loads((seq / "labels.json").read_text())
        for cam in row["cameras"]:
            for f in range(row["n_frames"]):
                yield row, cam, f, {**labels["frames"][f], "image_size": labels["image_size"][cam]}


def coco_keypoints(root: Path) -> dict[str, Any]:
    """COCO keypoint annotations of every frame and camera (one face per image).

    Keypoints are the 2D annotation convention (``landmarks_2d``: contour points on the face's outline,
    docs/labels.md), as in 300-W. Visibility flags follow COCO: 2 visible, 1 in frame but occluded, 0
    outside the image.
    """
    images, annotations = [], []
    for row, cam, f, lab in _frames(root):
        seq = f"seq_{int(row['id']):06d}"
        c = lab["cameras"][cam]
        image_id = len(images) + 1
        images.append({"id": image_id, "file_name": f"{seq}/{cam}/rgb_{f:05d}.png",
                       "width": int(lab["image_size"][0]), "height": int(lab["image_size"][1]),
                       "sequence": seq, "camera": cam, "frame": f})
        uv = np.asarray(c["landmarks_2d"], float)
        flag = np.where(np.asarray(c["landmarks_visible"]), 2, np.where(np.asarray(c["landmarks_in_frame"]), 1, 0))
        kps = np.concatenate([uv, flag[:, None]], 1)
        kps[flag == 0, :2] = 0.0
        x0, y0, x1, y1 = c.get("face_box_landmarks", c["face_bbox"])  # the box of these keypoints
        annotations.append({"id": image_id, "image_id": image_id, "category_id": 1, "iscrowd": 0,
                            "keypoints": [round(float(v), 3) for v in kps.ravel()],
                            "num_keypoints": int((flag > 0).sum()),
                            "bbox": [float(x0), float(y0), float(x1 - x0), float(y1 - y0)],
                            "area": float(max(0.0, x1 - x0) * max(0.0, y1 - y0))})
    category = {"id": 1, "name": "face", "supercategory": "person",
                "keypoints": [f"ibug_{i}" for i in range(68)], "skeleton": [[a + 1, b + 1] for a, b in SKELETON]}
    return {"info": {"description": f"augment dataset {root.name}"}, "images": images, "annotations": annotations,
            "categories": [category]}
