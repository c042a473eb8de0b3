"""Per-frame face measures and face boxes from the landmarks (pure numpy).

Openness is measured on the fixed 3D landmarks (camera independent), in metres and divided by the
inter-ocular distance (IOD), which here is 300-W's: the distance between the outer eye corners 36
and 45.

- eye openness (right eye, left eye): mean of the lid gaps 37-41 and 38-40 (right), 43-47 and 44-46
  (left);
- mouth openness: the inner-lip gap 62-66 (upper and lower inner lip midpoints).

Face boxes ``[x0, y0, x1, y1]`` in pixels, clipped to the image, from the 2D-convention landmarks in
front of the camera:

- ``face_box_landmarks``: the tight box of the 68 points;
- ``face_box_wider``: a WIDER FACE-style box, which covers the forehead up to about the hairline: the
  tight box with its top raised by ``FOREHEAD_FRACTION`` of the brow-to-chin height, to about the
  hairline (on both rigs about 45 mm above the brow tops, well below the crown).
"""

from __future__ import annotations

import numpy as np

from .. import portable as P

from . import labels as L

EYE_LIDS = (((37, 41), (38, 40)), ((43, 47), (44, 46)))
MOUTH_INNER = (62, 66)
OUTER_EYE_CORNERS = (36, 45)
FOREHEAD_FRACTION = 1.0 / 3.0


def openness(landmarks_3d: np.ndarray) -> dict[str, np.ndarray]:
    """Eye (2,) and mouth () openness in metres and per IOD, and the IOD (), from (68, 3) points."""
    p = np.asarray(landmarks_3d, np.float64)
    iod = float(P.norm(p[OUTER_EYE_CORNERS[0]] - p[OUTER_EYE_CORNERS[1]]))
    eyes = np.array([P.mean_axis(np.array([P.norm(p[a] - p[b]) for a, b in pairs])) for pairs in EYE_LIDS])
    mouth = float(P.norm(p[MOUTH_INNER[0]] - p[MOUTH_INNER[1]]))
    return {"eye_openness": eyes.astype(np.float32), "eye_openness_iod": (eyes / iod).astype(np.float32),
            "mouth_openness": np.float32(mouth), "mouth_openness_iod": np.float32(mouth / iod),
            "iod": np.float32(iod)}


def face_boxes(uv: np.ndarray, z: np.ndarray, width: int, height: int) -> dict[str, np.ndarray]:
    """``face_box_landmarks`` and ``face_box_wider`` (4,) from (68, 2) pixels and (68,) camera z."""
    front = z > 0
    tight = L.bbox(uv[front], width, height)
    wider = tight.copy()
    if front.any():
        brow = uv[17:27][front[17:27], 1].min(initial=np.inf)
        top = min(brow, float(uv[front, 1].min()))
        chin = float(uv[front, 1].max())
        wider[1] = np.clip(top - FOREHEAD_FRACTION * (chin - brow if np.isfinite(brow) else chin - top), 0, height)
    return {"face_box_landmarks": tight, "face_box_wider": wider}
