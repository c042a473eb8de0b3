"""Skin speckle at 64 px with and without prefiltered skin maps, against 16x-spp references.

    PYTHONPATH=. python3 benchmarks/render/skin_filtering.py

Both rigs, the studio template at 64 px / 36 spp (the golden-image setup, no denoiser). Level 0 keeps
the 1024-texel maps; level L box-filters them 2**L times smaller (``skin.downsample``; a 64 px pixel
covers about 9 texels of 0.45 mm). Per variant, on the skin pixels (class 1) of linear RGB: the high-frequency
energy (mean squared difference from a 3x3 box blur) of the 36-spp render and of its own 576-spp
reference, the RMS noise against that reference, and the RMS error against the level-0 reference
(the converged look of the full maps).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _hf(img: np.ndarray, mask: np.ndarray) -> float:
    pad = np.pad(img, ((1, 1), (1, 1), (0, 0)), mode="edge")
    blur = sum(pad[dy:dy + img.shape[0], dx:dx + img.shape[1]] for dy in range(3) for dx in range(3)) / 9.0
    return float(((img - blur)[mask] ** 2).mean())


def _render(rig, sc, look, spp: int) -> dict:
    from augment.render import mitsuba as R

    s = dataclasses.replace(sc, spp=spp)
    return R.build_renderer(rig, s, appearance=look).render_frame(rig.canonical)["cam0"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ict", default=str(HERE.parents[2] / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"))
    ap.add_argument("--out", default=str(HERE / "skin_filtering.json"))
    args = ap.parse_args()
    from augment.io.paths import atomic_path
    from augment.rig.builtin import builtin_rig
    from augment.rig.ict import ict_rig
    from augment.scene.assets.appearance import head_appearance
    from augment.scene.assets.skin import downsample
    from augment.scene.templates import load_scene

    sc = load_scene("studio")
    sc = dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=64, height=64),), seed=11,
                             denoise=False)
    rows = []
    for rig in (builtin_rig(), ict_rig(args.ict)):
        full = head_appearance(rig, rig.canonical, sc.material, np.random.default_rng(0))
        truth = None
        for level in (0, 1, 2, 3):
            look = dataclasses.replace(full, skin=downsample(full.skin, level))
            img, ref = _render(rig, sc, look, 36), _render(rig, sc, look, 576)
            skin = ref["seg"] == 1
            a, b = img["rgb"][..., :3], ref["rgb"][..., :3]
            truth = b if truth is None else truth
            rows.append({"rig": rig.name, "level": level, "texels": int(look.skin.albedo.shape[1]),
                         "hf_36spp": _hf(a, skin), "hf_576spp": _hf(b, skin),
                         "rms_noise": float(np.sqrt(((a - b)[skin] ** 2).mean())),
                         "rms_vs_full_reference": float(np.sqrt(((a - truth)[skin] ** 2).mean())),
                         "skin_mean": float(b[skin].mean())})
            r = rows[-1]
            print(f"{r['rig']:<8} level {level} texels {r['texels']:>5}  HF 36 spp {r['hf_36spp']:.2e}  HF 576 spp "
                  f"{r['hf_576spp']:.2e}  RMS noise {r['rms_noise']:.4f}  RMS vs level-0 ref "
                  f"{r['rms_vs_full_reference']:.4f}  skin mean {r['skin_mean']:.3f}", flush=True)
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps({"size": 64, "spp": 36, "reference_spp": 576, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
