"""Seconds per frame of the full render pipeline vs a bare ``mi.render`` of the same scene, on ICT.

Full pipeline per frame = rig evaluation of a real Live Link frame + vertex/normal upload (BVH
rebuild) + path-traced RGB + the exact label pass (pixel-centre ray casts, landmarks with
visibility) + compositing/sRGB. Bare = ``mi.render`` of the same scene state at the same spp.
"Bare + update" adds the vertex upload any animated render needs (Mitsuba rebuilds its
acceleration structure on every mesh change): the second ratio. Also reports kernels
launched/compiled per frame after the first, the label-pass time, the upload time and the
post-processing time (compositing, sRGB, and OIDN when ``denoise``), with and without OIDN.

    python benchmarks/render/render_pipeline.py [--frames 3] [--out benchmarks/render/render_pipeline.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from pathlib import Path

import numpy as np

CONFIGS = ((256, 16), (512, 64))


def bench(rig, take, size: int, spp: int, frames: int, denoise: bool) -> dict:
    from augment.render import mitsuba as R
    from augment.run.scene_build import scene_renderer
    from augment.scene.templates import load_scene

    sc = load_scene("studio")
    cams = tuple(dataclasses.replace(c, width=size, height=size) for c in sc.cameras)
    sc = dataclasses.replace(sc, spp=spp, denoise=denoise, cameras=cams)
    renderer = scene_renderer(rig, sc)
    start = int(np.argmax(take.weights[:, take.names.index("jawOpen")])) - frames
    idx = list(range(max(0, start), max(0, start) + frames + 1))
    renderer.render_frame(rig.evaluate(None, take.weights[idx[0]]), frame_index=idx[0])  # compile
    renderer.bare_render(0, seed=1)
    R.enable_kernel_history(True)
    R.take_kernel_history()
    full, bare, bare_upd, labels, upload, post, kernels = [], [], [], [], [], [], []
    for f in idx[1:]:
        t0 = time.perf_counter()
        verts = rig.evaluate(None, take.weights[f])
        renderer.render_frame(verts, frame_index=f)
        full.append(time.perf_counter() - t0)
        kernels.append(R.kernel_counts(R.take_kernel_history()))
        labels.append(renderer.timings["labels"])
        upload.append(renderer.timings["upload"])
        post.append(renderer.timings["post"])
        t0 = time.perf_counter()
        renderer.bare_render(0, seed=f)
        bare.append(time.perf_counter() - t0)
        # the least any animation pays: new vertices into Mitsuba (its acceleration rebuild), then render
        t0 = time.perf_counter()
        renderer._upload(renderer.world_vertices(rig.evaluate(None, take.weights[f - 1]), None))
        renderer.bare_render(0, seed=f)
        bare_upd.append(time.perf_counter() - t0)
        R.take_kernel_history()
    R.enable_kernel_history(False)
    med = lambda x: float(np.median(x))  # noqa: E731
    return {"size": size, "spp": spp, "denoise": denoise, "frames": len(full), "post_s": med(post), "full_s": med(full),
            "bare_s": med(bare),
            "ratio": med(full) / med(bare), "bare_with_update_s": med(bare_upd),
            "ratio_to_bare_with_update": med(full) / med(bare_upd), "label_pass_s": med(labels), "upload_s": med(upload),
            "kernels_launched_per_frame": kernels[-1]["launched"],
            "kernels_compiled_after_first": int(sum(k["compiled"] for k in kernels))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=3, help="timed frames per configuration (after one warm-up)")
    ap.add_argument("--out", default=str(Path(__file__).with_name("render_pipeline.json")))
    ap.add_argument("--ict", default=None, help="ICT-FaceKit folder or archive (default: the rig resolver's)")
    ap.add_argument("--take", default=str(Path(__file__).resolve().parents[3] / "shared" / "performances"
                                          / "livelinkface-alexdjulin" / "apfel.csv"))
    args = ap.parse_args()
    from augment.io.paths import atomic_path
    from augment.perf.livelink import import_take
    from augment.render.variant import choose_variant
    from augment.rig.ict import ict_rig

    rig = ict_rig(args.ict)
    take = import_take(args.take, rig, 30.0)
    rows = [bench(rig, take, size, spp, args.frames, denoise) for size, spp in CONFIGS for denoise in (False, True)]
    result = {"rig": "ict", "take": Path(args.take).name, "scene": "studio", "variant": choose_variant(),
              "machine": platform.processor() or platform.machine(), "configs": rows}
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps(result, indent=2))
    print(f"variant {result['variant']}, ICT, studio template, median of {args.frames} frames")
    print(f"{'size':>5} {'spp':>4} {'oidn':>5} {'full s/f':>9} {'bare s/f':>9} {'ratio':>6} {'bare+upd':>9} "
          f"{'ratio':>6} {'labels s':>9} {'upload s':>9} {'post s':>7} {'kernels/f':>9} {'recompiled':>10}")
    for r in rows:
        print(f"{r['size']:>5} {r['spp']:>4} {str(r['denoise']):>5} {r['full_s']:>9.3f} {r['bare_s']:>9.3f} "
              f"{r['ratio']:>6.3f} {r['bare_with_update_s']:>9.3f} {r['ratio_to_bare_with_update']:>6.3f} "
              f"{r['label_pass_s']:>9.3f} {r['upload_s']:>9.3f} {r['post_s']:>7.3f} "
              f"{r['kernels_launched_per_frame']:>9} {r['kernels_compiled_after_first']:>10}")


if __name__ == "__main__":
    main()
