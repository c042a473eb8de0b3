"""One configuration of ``frame_cost.py``, in its own process (its peak RSS is this process's): the
studio template randomised from seed 4 at 256^2 / 64 spp, what the configuration adds, then the
scene build and three timed frames after a warm-up, printed as one JSON line.

    python3 benchmarks/render/frame_cost_child.py RIG ICT_SOURCE CONFIG YAW_DEG

Run with ``PYTHONPATH`` set to the source tree under test; the ``bare`` configuration uses only what
every tree has (templates, ``randomize_scene``, ``build_renderer``), so it also times older trees.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import time

import numpy as np

CONFIGS = ("bare", "body", "glasses", "everything")
"""bare: the randomised scene as the renderer gets it without the pipeline's extras; body: with the
neck, shoulders and garment; glasses: clear rectangular glasses; everything: sunglasses, a cap, a
face mask and a phone in front of the face."""


def _accessories(config: str):
    from augment.scene.assets.accessories import AccessoryRanges

    if config == "glasses":
        return AccessoryRanges(glasses=1.0, sunglasses=0.0, headwear=0.0, face_mask=0.0, occluder=0.0)
    return AccessoryRanges(glasses=1.0, sunglasses=1.0, headwear=1.0, face_mask=1.0, occluder=1.0,
                           headwear_kinds=("cap",), occluder_kinds=("phone",))


def with_config(scene, rig, config: str):
    """The scene with what ``config`` adds, drawn from fixed seeds (the same draw in every run)."""
    if config == "body":
        from augment.scene.assets.body import dress_scene
        from augment.scene.assets.garments import BodyRanges

        return dress_scene(scene, rig, rig.canonical, BodyRanges(), np.random.default_rng(7))[0]
    if config in ("glasses", "everything"):
        from augment.scene.assets.accessories import sample_accessories

        atts, _ = sample_accessories(rig, rig.canonical, np.array(scene.cameras[0].position), scene.material.skin_tone,
                                     _accessories(config), np.random.default_rng(4))
        return dataclasses.replace(scene, attachments=atts)
    return scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rig", choices=["builtin", "ict"])
    ap.add_argument("ict", help="ICT-FaceKit source (used for the ict rig)")
    ap.add_argument("config", choices=CONFIGS)
    ap.add_argument("yaw", type=float, help="head yaw in degrees (a posed head moves skinned vertices)")
    args = ap.parse_args()
    from augment.run.scene_build import scene_renderer
    from augment.render.labels import euler_to_matrix, rigid_transform
    from augment.rig.builtin import builtin_rig
    from augment.rig.ict import ict_rig
    from augment.scene.randomize import randomize_scene
    from augment.scene.templates import load_scene

    rig = builtin_rig() if args.rig == "builtin" else ict_rig(args.ict)
    sc = randomize_scene(load_scene("studio"), np.random.default_rng(4))
    sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=256, height=256),), spp=64)
    t0 = time.perf_counter()
    sc = with_config(sc, rig, args.config)
    r = scene_renderer(rig, sc, rng=np.random.default_rng(4))
    build = time.perf_counter() - t0
    pose = rigid_transform(euler_to_matrix(args.yaw, 0.0, 0.0), None) if args.yaw else None
    r.render_frame(rig.canonical, pose, frame_index=0)
    times = []
    for f in range(1, 4):
        t0 = time.perf_counter()
        r.render_frame(rig.canonical, pose, frame_index=f)
        times.append(time.perf_counter() - t0)
    print(json.dumps({"build_s": build, "frame_s": float(np.median(times)),
                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))


if __name__ == "__main__":
    main()
