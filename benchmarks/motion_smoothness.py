"""How fast decoded motion moves, against real motion and real motion low-passed (issue 4).

    python benchmarks/motion_smoothness.py [--rig builtin] [--checkpoint builtin ...] [--json OUT]

Windows of 120 frames, 8 spread over each held-out take (``facial``, ``MySlate_3_Jason_Millers_iPhone``),
each on its own prior identity. Speed is the mean frame-to-frame distance of the face vertices in
mm/frame (as in ``motion_applications.py``). Rows: the real windows; the real weights smoothed over
time with a Gaussian of σ = 1, 2, 3 frames; per checkpoint, its reconstructions of the windows
(encode, decode) and 16 samples of its z_perf Gaussian (temperature 1) on the first identity.
Writes JSON (default benchmarks/motion_smoothness.json).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

import motion_applications as apps  # noqa: E402
from augment.motion import edit  # noqa: E402
from augment.motion.checkpoint import load_checkpoint, resolve_checkpoint  # noqa: E402
from augment.paths import atomic_path  # noqa: E402
from augment.perf.livelink import load_shared_takes  # noqa: E402
from augment.perf.performance import split_by_take  # noqa: E402
from augment.rig.io import resolve_rig  # noqa: E402

FRAMES = 120


def checkpoint_row(name, rig, wins, idents, times) -> dict:
    ck = load_checkpoint(resolve_checkpoint(name), rig)
    speeds = []
    for w, ident in zip(wins, idents):
        z_id = edit.encode_identities(ck.model, ident[None])[0]
        speeds.append(apps.speed_mm(rig, edit.decode(ck.model, z_id, edit.encode_performance(ck.model, w.weights, times),
                                                     times)))
    z_id = edit.encode_identities(ck.model, idents[:1])[0]
    codes = ck.latents["z_perf"].sample(np.random.default_rng(1), 16, 1.0)
    sampled = [apps.speed_mm(rig, edit.decode(ck.model, z_id, z, times)) for z in codes]
    return {"checkpoint": str(ck.folder), "step": ck.step, "reconstruction_speed_mm": float(np.mean(speeds)),
            "sampled_speed_mm": float(np.mean(sampled))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default="builtin")
    ap.add_argument("--checkpoint", nargs="+", default=["builtin"])
    ap.add_argument("--performances", default=str(REPO.parent / "shared" / "performances"))
    ap.add_argument("--json", default=str(REPO / "benchmarks" / "motion_smoothness.json"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    rig = resolve_rig(args.rig)
    _, held = split_by_take(load_shared_takes(Path(args.performances), rig, 30.0), apps.HELD_OUT)
    wins = [w.window(0, FRAMES) for w in apps.windows_of(held, 8)]
    idents = np.random.default_rng(0).standard_normal((len(wins), rig.n_identity)).astype(np.float32)
    times = edit.frame_times(FRAMES, 30.0)
    real = {}
    for sigma in (0, 1, 2, 3):
        smooth = [w.weights if sigma == 0 else gaussian_filter1d(w.weights, sigma, axis=0, mode="nearest") for w in wins]
        real[str(sigma)] = float(np.mean([apps.speed_mm(rig, rig.evaluate(i, s)) for s, i in zip(smooth, idents)]))
    rows = [checkpoint_row(c, rig, wins, idents, times) for c in args.checkpoint]
    print(f"real motion {real['0']:.3f} mm/frame; smoothed over sigma = 1 / 2 / 3 frames: "
          f"{real['1']:.3f} / {real['2']:.3f} / {real['3']:.3f}")
    for r in rows:
        print(f"{r['checkpoint']} (step {r['step']}): reconstructions {r['reconstruction_speed_mm']:.3f} "
              f"(x{r['reconstruction_speed_mm'] / real['0']:.2f}), samples {r['sampled_speed_mm']:.3f} "
              f"(x{r['sampled_speed_mm'] / real['0']:.2f}) mm/frame")
    with atomic_path(Path(args.json)) as tmp:
        tmp.write_text(json.dumps({"rig": rig.name, "windows": len(wins), "frames": FRAMES,
                                   "real_speed_mm_by_sigma_frames": real, "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
