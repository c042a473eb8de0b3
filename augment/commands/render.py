"""``augment render``: quick looks at a rig driven by a performance or a Live Link take.

Writes per camera and frame ``<out>/<camera>/<frame>.png`` (8-bit sRGB), ``<frame>.exr`` (linear RGB,
alpha, metric depth, camera-space normals, world position, uv), ``<frame>_seg.png`` (class ids, see
render.labels) and ``<frame>.json`` (landmarks with visibility, K, extrinsics, head pose, face bbox),
plus ``<out>/scene.json`` with the resolved scene. Every file is written atomically.
"""

from __future__ import annotations

import dataclasses
import json as jsonlib
import logging
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from .options import RenderOptions

log = logging.getLogger(__name__)
LABEL_KEYS = ("landmarks_2d", "landmarks_visible", "landmarks_in_frame", "landmarks_occluded_by", "landmarks_2d_fixed",
              "landmarks_visible_fixed", "landmarks_in_frame_fixed", "landmarks_occluded_by_fixed",
              "landmarks_3d_world", "landmarks_3d_camera",
              "K", "R", "t", "extrinsics", "head_pose", "face_bbox")


def parse_frames(spec: str, n_frames: int) -> range:
    """``a:b`` (b exclusive), ``a:`` or ``a`` → a range within [0, n_frames)."""
    try:
        if ":" in spec:
            a_s, b_s = spec.split(":", 1)
            a = int(a_s) if a_s else 0
            b = int(b_s) if b_s else n_frames
        else:
            a = int(spec)
            b = a + 1
    except ValueError:
        raise InputError(f"--frames {spec!r}: expected a:b with integers") from None
    if not (0 <= a < b <= n_frames):
        raise InputError(f"--frames {spec!r}: the performance has frames 0..{n_frames - 1}")
    return range(a, b)


def load_weights(path: str, rig, fps: float):
    """A Performance mapped onto ``rig``: a Live Link CSV, or the first take of a performance .npz."""
    from ..perf.livelink import import_take, map_to_rig
    from ..perf.performance import load_performances

    p = Path(path)
    if p.suffix.lower() == ".csv":
        return import_take(p, rig, fps)
    takes = load_performances(p)
    if not takes:
        raise InputError(f"performance file {path!r} holds no takes")
    take = takes[0]
    return take if take.rig_fingerprint == rig.fingerprint() else map_to_rig(take.resample(fps), rig)


def head_poses(perf) -> np.ndarray:
    """(T, 4, 4) head poses from the take's head rotation (yaw, pitch, roll radians), identity if absent."""
    from ..render.labels import euler_to_matrix

    T = len(perf.times)
    poses = np.tile(np.eye(4), (T, 1, 1))
    if perf.head_rotation is not None:
        for i, (y, p, r) in enumerate(np.degrees(perf.head_rotation)):
            poses[i, :3, :3] = euler_to_matrix(y, p, r)
    return poses


def write_frame(out: Path, camera: str, frame: int, arrays: dict[str, np.ndarray], meta: dict) -> None:
    """Write one camera's outputs for one frame (PNG, EXR, seg PNG, JSON)."""
    from ..io.files import write_exr, write_json, write_png

    folder = out / camera
    stem = f"{frame:05d}"
    write_png(folder / f"{stem}.png", arrays["rgb8"])
    write_exr(folder / f"{stem}.exr", {"rgb": arrays["rgb"], "A": arrays["alpha"], "depth": arrays["depth"],
                                         "normal": arrays["normal"], "position": arrays["position"], "uv": arrays["uv"]})
    write_png(folder / f"{stem}_seg.png", arrays["seg"])
    write_json(folder / f"{stem}.json", {**meta, **{k: arrays[k] for k in LABEL_KEYS}})


def _scene(opts: RenderOptions):
    """The scene template of ``--scene``, randomised (``--randomize``) and with ``--spp``/``--size`` applied."""
    from ..scene.templates import load_scene

    sc = load_scene(opts.scene)
    if opts.randomize is not None:
        from ..scene.randomize import randomize_scene

        sc = randomize_scene(sc, np.random.default_rng(opts.randomize))
    if opts.spp is not None:
        sc = dataclasses.replace(sc, spp=opts.spp)
    if opts.size is not None:
        size = opts.size
        sc = dataclasses.replace(sc, cameras=tuple(dataclasses.replace(c, width=size, height=size) for c in sc.cameras))
    return sc


def render(opts: RenderOptions) -> int:
    """Render frames of ``opts.weights`` on ``opts.rig`` under a scene template; returns 0."""
    from ..rig.resolve import resolve_rig
    from ..render.labels import CLASS_NAMES
    from ..run.scene_build import scene_renderer

    if not opts.out:
        raise InputError("--out is required")
    face = resolve_rig(opts.rig)
    perf = load_weights(opts.weights, face, opts.fps)
    sc = _scene(opts)
    rng = range(0) if perf is None else parse_frames(opts.frames, len(perf.times))
    out_dir = Path(opts.out)
    from ..io.files import write_json

    write_json(out_dir / "scene.json", {"scene": dataclasses.asdict(sc), "rig": face.name, "weights": opts.weights,
                                        "classes": {str(k): v for k, v in CLASS_NAMES.items()}})
    renderer = scene_renderer(face, sc)
    poses = head_poses(perf)
    prev = None
    timings = []
    for f in rng:
        verts = face.evaluate(None, perf.weights[f])
        t0 = time.perf_counter()
        views = renderer.render_frame(verts, poses[f], frame_index=f, prev_vertices=prev,
                                      prev_pose=poses[f - 1] if f > 0 else None)
        timings.append(time.perf_counter() - t0)
        meta = {"frame": f, "time_s": float(perf.times[f]), "rig": face.name, "scene": sc.name,
                "frame_convention": "world = rig frame centred on the landmark centroid; camera = OpenCV"}
        for cam, arrays in views.items():
            write_frame(out_dir, cam, f, arrays, meta)
        prev = verts
    summary = {"frames": len(timings), "cameras": [c.name for c in sc.cameras], "out": str(out_dir),
               "seconds_per_frame": float(np.mean(timings)) if timings else 0.0}
    print(jsonlib.dumps(summary) if opts.json else
          f"rendered {summary['frames']} frame(s) x {len(sc.cameras)} camera(s) to {out_dir} "
          f"({summary['seconds_per_frame']:.2f} s/frame)")
    return 0
