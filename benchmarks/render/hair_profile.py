"""What a hair frame's cost is made of: one style rendered under several configurations in one
process, the configurations timed in turn, frame after frame, so their ratios to the first hold
under load. 256^2 / 64 spp full frames (upload, path tracing, labels, compositing), studio
randomised from seed 4, as in ``hair_cost.py``.

    PYTHONPATH=. nice -n 10 python3 benchmarks/render/hair_profile.py mix0 bare,hair,k16,n3000,k16+n3000 --frames 3

Configurations: ``bare`` (no hair), ``hair`` (as shipped), ``diffuse`` (the strands' ``hair`` BSDF
swapped for a diffuse one), ``depthN`` (path depth N), and ``+``-joined geometry caps: ``kN``
(control points per scalp strand, ``MAX_STRAND_POINTS``), ``nN`` (scalp strands,
``MAX_SCALP_STRANDS``), ``fN`` (facial strands, ``MAX_FACIAL_STRANDS``), ``sN`` (longest scalp
segment in mm, ``MAX_SEGMENT_M``). Styles are ``hair_cost.py``'s (short, long, beard, mixK). A depth
above ``render.mitsuba.HAIR_MAX_DEPTH`` applies to the bare head only.

The ratios come out lower than ``hair_cost.py``'s for the same style (the bare frame here is slower
with all the configurations' scenes alive in one process; the cause was not found): compare
configurations with each other here, and against a bare head with ``hair_cost.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DIFFUSE = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.1, 0.05, 0.03]}}


def build(rig, scene, style: dict, config: str):
    """A renderer of ``style`` under ``config``, after one warm-up frame."""
    from augment.render import mitsuba as R
    from augment.run.scene_build import scene_renderer
    from augment.scene.assets import hair as H
    from augment.scene.model import HairStyle

    caps = {"k": ("MAX_STRAND_POINTS", H.MAX_STRAND_POINTS), "n": ("MAX_SCALP_STRANDS", H.MAX_SCALP_STRANDS),
            "f": ("MAX_FACIAL_STRANDS", H.MAX_FACIAL_STRANDS), "s": ("MAX_SEGMENT_M", H.MAX_SEGMENT_M)}
    ribbons = R._hair_ribbons
    try:
        for part in config.split("+"):
            if part[:1] in caps and part[1:].isdigit():
                setattr(H, caps[part[0]][0], int(part[1:]) * (0.001 if part[0] == "s" else 1))
        if config == "diffuse":
            R._hair_ribbons = lambda key, group, idx, bsdf, *a: ribbons(key, group, idx, DIFFUSE, *a)
        s = dataclasses.replace(scene, hair=None if config == "bare" else HairStyle(**style))
        if config.startswith("depth"):
            s = dataclasses.replace(s, max_depth=int(config[5:]))
        r = scene_renderer(rig, s, rng=np.random.default_rng(4))
    finally:
        R._hair_ribbons = ribbons
        for name, value in caps.values():
            setattr(H, name, value)
    r.render_frame(rig.canonical, frame_index=0)
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("style")
    ap.add_argument("configs", help="comma-separated; the first is the reference (e.g. bare)")
    ap.add_argument("--rig", default="builtin", choices=("builtin", "ict"))
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--frames", type=int, default=3)
    args = ap.parse_args()
    sys.path.insert(0, str(HERE))
    from hair_cost import STYLES, mix_styles

    from augment.rig.builtin import builtin_rig
    from augment.rig.ict import ict_rig
    from augment.scene.randomize import randomize_scene
    from augment.scene.templates import load_scene

    rig = builtin_rig() if args.rig == "builtin" else ict_rig(args.ict)
    sc = randomize_scene(load_scene("studio"), np.random.default_rng(4))
    sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=256, height=256),), spp=64)
    style = STYLES.get(args.style) or mix_styles(16)[args.style]
    configs = args.configs.split(",")
    renderers = {c: build(rig, sc, style, c) for c in configs}
    times: dict[str, list[dict]] = {c: [] for c in configs}
    for f in range(args.frames):
        for c in configs:
            renderers[c].render_frame(rig.canonical, frame_index=f + 1)
            times[c].append(dict(renderers[c].timings))
    ref = times[configs[0]]
    print(f"{args.rig} {args.style}, medians of {args.frames} frames")
    print(f"{'config':<12} {'s/frame':>7} {'ratio':>6} {'upload':>7} {'rgb':>7} {'labels':>7}")
    for c in configs:
        t = times[c]
        ratio = np.median([a["total"] / b["total"] for a, b in zip(t, ref)])
        print(f"{c:<12} {np.median([x['total'] for x in t]):>7.2f} {ratio:>6.2f} "
              + " ".join(f"{np.median([x[k] for x in t]):>7.3f}" for k in ("upload", "rgb", "labels")))


if __name__ == "__main__":
    main()
