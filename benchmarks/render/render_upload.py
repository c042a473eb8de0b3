"""Where a frame's vertex upload goes, on ICT: the cost that keeps small renders above 1.10 × bare.

    python benchmarks/render/render_upload.py [--repeat 7] [--out benchmarks/render/render_upload.json]

Every animated frame must hand Mitsuba new vertices, and Mitsuba then rebuilds its acceleration
structure. This splits ``FaceRenderer._upload`` into its parts (vertex normals in numpy, the
arrays into the scene parameters, ``params.update()``) and times ``params.update()`` after
changing one small part only. Then the same triangle count in a plain one-mesh Mitsuba scene
twice: the ICT head itself, and a regular grid. Median milliseconds of ``repeat`` updates, each
followed by ``dr.sync_thread()``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from pathlib import Path

import numpy as np


def median_ms(fn, repeat: int) -> float:
    times = []
    for k in range(repeat + 1):
        t0 = time.perf_counter()
        fn(k)
        times.append(time.perf_counter() - t0)
    return float(np.median(times[1:]) * 1000)  # the first call may compile


def renderer_parts(rig, neutral: np.ndarray, repeat: int) -> dict[str, float]:
    """The upload's parts in the project's renderer for ``neutral`` (V, 3), the rig's rest face."""
    from augment.render import mitsuba as R
    from augment.run.scene_build import scene_renderer
    from augment.render.materials import vertex_normals
    from augment.scene.templates import load_scene

    sc = load_scene("studio")
    sc = dataclasses.replace(sc, spp=16, denoise=False,
                             cameras=tuple(dataclasses.replace(c, width=256, height=256) for c in sc.cameras))
    r = scene_renderer(rig, sc)
    world = r.world_vertices(neutral, None)
    r.render_frame(neutral)
    normals = vertex_normals(world.astype(np.float32), rig.triangles)

    def set_arrays(k: int, meshes=r.meshes) -> None:
        for m in meshes:
            r.params[f"{m.key}.vertex_positions"] = R._floats(world[m.source] + 1e-6 * k)
            r.params[f"{m.key}.vertex_normals"] = R._floats(normals[m.source])

    def update(k: int, meshes=r.meshes) -> None:
        set_arrays(k, meshes)
        r.params.update()
        R.dr.sync_thread()

    smallest = [min(r.meshes, key=lambda m: len(m.triangles))]
    return {"normals_ms": median_ms(lambda k: vertex_normals(world.astype(np.float32), rig.triangles), repeat),
            "set_arrays_ms": median_ms(set_arrays, repeat),
            "upload_all_parts_ms": median_ms(update, repeat),
            "upload_smallest_part_ms": median_ms(lambda k: update(k, smallest), repeat),
            "smallest_part": smallest[0].key, "smallest_part_triangles": int(len(smallest[0].triangles)),
            "parts": len(r.meshes), "triangles": int(sum(len(m.triangles) for m in r.meshes))}


def grid_mesh(n_triangles: int) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) float32 vertices and (F, 3) uint32 faces of a regular unit grid with about n_triangles."""
    k = int(round(np.sqrt(n_triangles / 2)))
    xs, ys = np.meshgrid(np.linspace(0, 0.2, k + 1), np.linspace(0, 0.2, k + 1))
    verts = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1).astype(np.float32)
    idx = np.arange((k + 1) ** 2).reshape(k + 1, k + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    return verts, np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)]).astype(np.uint32)


def plain_scene_update_ms(verts: np.ndarray, faces: np.ndarray, repeat: int) -> float:
    """params.update() of a one-mesh Mitsuba scene after moving its vertices."""
    from augment.render import mitsuba as R

    mi, dr = R.mi, R.dr
    mesh = mi.Mesh("m", len(verts), len(faces))
    p = mi.traverse(mesh)
    p["vertex_positions"], p["faces"] = mi.Float(verts.ravel()), mi.UInt32(faces.ravel())
    p.update()
    scene = mi.load_dict({"type": "scene", "m": mesh,
                          "sensor": {"type": "perspective", "film": {"type": "hdrfilm", "width": 32, "height": 32}}})
    params = mi.traverse(scene)

    def update(k: int) -> None:
        params["m.vertex_positions"] = mi.Float((verts + 1e-6 * k).ravel())
        params.update()
        dr.sync_thread()

    return median_ms(update, repeat)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--out", default=str(Path(__file__).with_name("render_upload.json")))
    ap.add_argument("--ict", default=None, help="ICT-FaceKit folder or archive (default: the rig resolver's)")
    args = ap.parse_args()
    from augment.io.paths import atomic_path
    from augment.render import mitsuba as R
    from augment.rig.ict import ict_rig

    rig = ict_rig(args.ict)
    neutral = rig.evaluate(None, np.zeros(rig.n_expressions))
    res = renderer_parts(rig, neutral, args.repeat)
    head = neutral.astype(np.float32)
    faces = rig.triangles.astype(np.uint32)
    res["plain_ict_head_update_ms"] = plain_scene_update_ms(head, faces, args.repeat)
    res["plain_grid_update_ms"] = plain_scene_update_ms(*grid_mesh(len(faces)), args.repeat)
    res["plain_triangles"] = int(len(faces))
    res["render_threads"] = int(R.dr.thread_count())
    for key, value in res.items():
        print(f"{key:28s} {value:.1f}" if isinstance(value, float) else f"{key:28s} {value}")
    report = {**res, "machine": {"processor": platform.processor(), "python": platform.python_version()},
              "date": time.strftime("%Y-%m-%d")}
    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
