"""One sequence folder: frames streamed to disk as they are rendered, labels and geometry at the end.

```
seq_000000/
  meta.json                      id, seed, length, sources, scene parameters (the manifest row)
  labels.json                    per frame and camera: landmarks 2D in both conventions (+ visibility), 3D,
                                 bbox, K, extrinsics,
                                 head pose; plus the class table and units
  labels.npz                     the same labels as arrays: "<camera>.<name>" (T, ...)
  geometry.npz                   vertices (T, V, 3) m in rig space, times (T,), head_pose (T, 4, 4), codes,
                                 weights, rest_landmark_centre (3,), rig_to_world (T, 4, 4), with dense
                                 landmarks their triangles (N,) and barycentric weights (N, 3)
  meshes/frame_00000.ply         optional, one mesh per frame (rig space)
  <camera>/rgb_00000.png         8-bit sRGB
  <camera>/depth_00000.png       uint16 camera z in units of 0.1 mm (0 = background)
  <camera>/normal_00000.png      8-bit camera-space normals, (n + 1) / 2
  <camera>/seg_00000.png         uint8 class id (see labels.json "classes")
  <camera>/frame_00000.exr       optional: R, G, B (linear), A, depth (m), normal.xyz, seg, uv, position
```
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..render.visibility import OCCLUDED_BY_NAMES
from .. import portable
from ..io.files import write_exr, write_json, write_npz, write_png
from ..io.mesh import write_ply

DEPTH_PNG_UNIT_M = 1e-4
"""Metres per unit of the 16-bit depth PNGs (0.1 mm; the range ends at 6.55 m)."""

# Arrays of the renderer's per-camera output kept as labels (everything that is not an image).
LANDMARK_KEYS = ("landmarks_2d", "landmarks_visible", "landmarks_in_frame", "landmarks_occluded_by",
                 "landmarks_2d_fixed", "landmarks_visible_fixed", "landmarks_in_frame_fixed",
                 "landmarks_occluded_by_fixed", "landmarks_3d_world", "landmarks_3d_camera")
EYE_FACE_KEYS = ("iris_center_2d", "iris_radius_2d", "iris_center_3d_camera", "iris_radius_3d", "pupil_center_2d",
                 "pupil_radius_2d", "pupil_center_3d_camera", "pupil_radius_3d", "gaze_camera", "eye_openness",
                 "eye_openness_iod", "mouth_openness", "mouth_openness_iod", "iod", "iris_center_visible",
                 "iris_center_occluded_by", "pupil_center_visible", "pupil_center_occluded_by")
BOX_KEYS = ("face_bbox", "face_box_landmarks", "face_box_wider")
DENSE_KEYS = ("dense_landmarks_2d", "dense_landmarks_visible", "dense_landmarks_in_frame",
              "dense_landmarks_occluded_by", "dense_landmarks_3d_world", "dense_landmarks_3d_camera")
"""Written only when the renderer labels dense landmarks, and to labels.npz only (too many for labels.json)."""
LABEL_KEYS = LANDMARK_KEYS + EYE_FACE_KEYS + ("K", "extrinsics") + BOX_KEYS + ("head_pose",) + DENSE_KEYS


def rig_to_world(head_pose: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(T, 4, 4) transforms of rig-space points into the labels' world: ``head_pose[t] · (v − centre)``.

    head_pose: (T, 4, 4); centre: (3,) the rest face's landmark centre (the world origin at rest).
    """
    shift = np.eye(4)
    shift[:3, 3] = -np.asarray(centre, np.float64)
    return portable.matmul(np.asarray(head_pose, np.float64), shift)


class SequenceWriter:
    """Writes one sequence into ``folder`` (a hidden temp folder until the layout commits it)."""

    def __init__(self, folder: Path, images: list[str], geometry: list[str], labels: list[str]) -> None:
        self.folder = Path(folder)
        self.images, self.geometry, self.labels = list(images), list(geometry), set(labels)
        self.frames: dict[str, dict[str, list[np.ndarray]]] = {}
        self.times: list[float] = []
        self.sizes: dict[str, list[int]] = {}

    def add_frame(self, index: int, time_s: float, outputs: Mapping[str, Mapping[str, np.ndarray]]) -> None:
        """Write frame ``index``'s images for every camera and keep its labels."""
        self.times.append(float(time_s))
        for cam, arrays in outputs.items():
            d = self.folder / cam
            self.sizes[cam] = [int(arrays["seg"].shape[1]), int(arrays["seg"].shape[0])]
            if "png" in self.images:
                write_png(d / f"rgb_{index:05d}.png", arrays["rgb8"])
                depth = np.round(np.asarray(arrays["depth"], np.float64) / DEPTH_PNG_UNIT_M)
                write_png(d / f"depth_{index:05d}.png", np.clip(depth, 0, 65535).astype(np.uint16))
                normal = np.clip((np.asarray(arrays["normal"]) + 1.0) * 127.5, 0, 255)
                write_png(d / f"normal_{index:05d}.png", np.round(normal).astype(np.uint8))
                write_png(d / f"seg_{index:05d}.png", np.asarray(arrays["seg"], np.uint8))
            if "exr" in self.images:
                channels = {"rgb": arrays["rgb"], "A": arrays["alpha"], "depth": arrays["depth"],
                            "normal": arrays["normal"], "seg": np.asarray(arrays["seg"], np.float32)}
                channels.update({k: arrays[k] for k in ("uv", "position") if k in arrays})
                write_exr(d / f"frame_{index:05d}.exr", channels)
            keys = [k for k in LABEL_KEYS if k not in DENSE_KEYS or k in arrays]
            keep = self.frames.setdefault(cam, {k: [] for k in keys})
            for k in keys:
                keep[k].append(np.asarray(arrays[k]))

    def finish(self, meta: dict[str, Any], geometry: Mapping[str, np.ndarray | None], triangles: np.ndarray,
               classes: Mapping[int, str]) -> None:
        """Write labels, geometry and finally meta.json (whose presence marks the folder complete)."""
        label_arrays = {f"{cam}.{k}": np.stack(v) for cam, keep in self.frames.items() for k, v in keep.items()
                        if self._wanted(k)}
        write_npz(self.folder / "labels.npz", times=np.asarray(self.times), **label_arrays)
        geo = {k: np.asarray(v) for k, v in geometry.items() if v is not None}
        if "rest_landmark_centre" in geo:
            geo["rig_to_world"] = rig_to_world(geo["head_pose"], geo["rest_landmark_centre"])
        write_json(self.folder / "labels.json", self._labels_json(classes, geo.get("rest_landmark_centre")))
        if "npz" in self.geometry:
            if "codes" not in self.labels:
                geo = {k: v for k, v in geo.items() if k not in ("z_id", "z_perf", "segment_start_s")}
            write_npz(self.folder / "geometry.npz", triangles=np.asarray(triangles, np.int32), **geo)
        if "ply" in self.geometry:
            for i, v in enumerate(geo["vertices"]):
                write_ply(self.folder / "meshes" / f"frame_{i:05d}.ply", v, triangles)
        write_json(self.folder / "meta.json", meta)

    def _wanted(self, key: str) -> bool:
        group = {**dict.fromkeys(LANDMARK_KEYS + EYE_FACE_KEYS + DENSE_KEYS, "landmarks"), **dict.fromkeys(BOX_KEYS, "bbox"),
                 "K": "camera", "extrinsics": "camera", "head_pose": "head_pose"}[key]
        return group in self.labels

    def _labels_json(self, classes: Mapping[int, str], centre: np.ndarray | None) -> dict[str, Any]:
        frames = []
        for f, t in enumerate(self.times):
            cams = {}
            for cam, keep in self.frames.items():
                cams[cam] = {k: keep[k][f] for k in keep if self._wanted(k) and k not in DENSE_KEYS + ("head_pose",)}
            entry: dict[str, Any] = {"frame": f, "time_s": t, "cameras": cams}
            if "head_pose" in self.labels and self.frames:
                entry["head_pose"] = next(iter(self.frames.values()))["head_pose"][f]
            frames.append(entry)
        return {"units": {"length": "m", "time": "s", "depth_png": f"{DEPTH_PNG_UNIT_M} m per unit"},
                "camera_convention": "OpenCV: x right, y down, z forward; pixel centres at integer + 0.5; "
                                     "x_pixel ~ K @ (R @ X_world + t), extrinsics = [R | t]",
                "world_frame": "rig frame (+y up, +z out of the face) centred on the mean of the rest face's "
                               "68 landmarks; head_pose maps that frame into the world",
                "geometry_frame": "geometry.npz vertices and meshes/*.ply are in rig space (m); the labels' "
                                  "world point of rig-space v is head_pose[t] @ (v - rest_landmark_centre), "
                                  "i.e. geometry.npz rig_to_world[t] @ [v, 1]",
                "rest_landmark_centre": None if centre is None else [float(x) for x in centre],
                "classes": {str(k): v for k, v in sorted(classes.items())},
                "image_size": self.sizes,
                "landmarks": "iBUG 68 in two sets (docs/labels.md): landmarks_2d* follow the 2D annotation "
                             "convention (jaw contour 0-7, 9-16 on the face's outline as this camera sees it, by "
                             "landmark marching); landmarks_*_fixed and landmarks_3d_* are the rig's fixed vertices; "
                             "visible = in frame and nothing opaque in front (eyelashes never hide a point); "
                             "occluded_by says what is in front (see occluded_by)",
                "occluded_by": {str(k): v for k, v in OCCLUDED_BY_NAMES.items()},
                "eyes": "index 0 = subject's right eye (iBUG 36-41), 1 = left; iris/pupil centres, radii "
                        "(pixels, m) and gaze (unit, camera frame) from the rig's iris ring; openness in m "
                        "and per IOD (outer eye corners 36-45); see docs/labels.md",
                "dense_landmarks": "labels.npz only (dense_landmarks_2d, _3d_world, _3d_camera, _visible, "
                                   "_in_frame, _occluded_by): fixed surface points, point i = barycentric weights "
                                   "geometry.npz dense_landmarks_barycentric[i] of the corners of rig triangle "
                                   "dense_landmarks_triangle[i]; see docs/labels.md",
                "boxes": "[x0, y0, x1, y1] px: face_bbox = fixed landmarks, face_box_landmarks = tight box of "
                         "landmarks_2d, face_box_wider = that box with its top raised by a third of the brow-chin height",
                "frames": frames}
