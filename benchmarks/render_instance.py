"""The head as one Mitsuba instance vs flat part meshes: per-frame upload, RGB and label time.

    python benchmarks/render_instance.py SIZE SPP [TEMPLATE]   (RIG=builtin for the built-in head)

Mitsuba 3.9 rebuilds its whole Embree scene at the high build quality on every mesh change; a
shapegroup's own BVH is rebuilt at the medium one. The two renderers alternate frame by frame
(10 real Live Link frames); medians in ms.
"""

import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from augment.render.variant import choose_variant  # noqa: E402

choose_variant()
from augment.perf.livelink import import_take  # noqa: E402
from augment.render import mitsuba as R  # noqa: E402
from augment.scene.templates import load_scene  # noqa: E402

if os.environ.get("RIG") == "builtin":
    from augment.rig.builtin import builtin_rig
    rig = builtin_rig()
else:
    from augment.rig.ict import ict_rig
    rig = ict_rig(None)
take = import_take(Path(__file__).resolve().parents[2] / "shared/performances/livelinkface-alexdjulin/apfel.csv", rig, 30.0)
size, spp = int(sys.argv[1]), int(sys.argv[2])
template = sys.argv[3] if len(sys.argv) > 3 else "studio"
sc = load_scene(template)
sc = dataclasses.replace(sc, spp=spp, denoise=False, cameras=tuple(dataclasses.replace(c, width=size, height=size) for c in sc.cameras))
renderers = {False: R.build_renderer(rig, sc, instanced=False), True: R.build_renderer(rig, sc, instanced=True)}
for r in renderers.values():
    r.render_frame(rig.evaluate(None, take.weights[100]), frame_index=0)
times = {k: {s: [] for s in ("total", "upload", "rgb", "labels")} for k in renderers}
for f in range(10):
    w = rig.evaluate(None, take.weights[110 + 2 * f])
    for k in ((False, True) if f % 2 else (True, False)):
        t0 = time.perf_counter()
        renderers[k].render_frame(w, frame_index=f + 1)
        times[k]["total"].append(time.perf_counter() - t0)
        for s in ("upload", "rgb", "labels"):
            times[k][s].append(renderers[k].timings[s])
for k in renderers:
    print(template, size, spp, "instanced" if k else "flat     ",
          " ".join(f"{s} {np.median(v) * 1e3:6.1f}" for s, v in times[k].items()))
