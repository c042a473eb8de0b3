"""How fast decoded motion moves, against real motion and real motion low-passed (issue 4).

    python benchmarks/motion/motion_smoothness.py [--rig builtin] [--checkpoint builtin ...] [--json OUT]

Windows of 120 frames, 8 spread over each held-out take (``facial``, ``MySlate_3_Jason_Millers_iPhone``),
each on its own prior identity. Speed is the mean frame-to-frame distance of the face vertices in
mm/frame (as in ``motion_applications.py``). Rows: the real windows; the real weights smoothed over
time with a Gaussian of σ = 1, 2, 3 frames; per checkpoint, its reconstructions of the windows
(encode, decode) and 16 samples of its z_perf Gaussian (temperature 1) on the first identity.

Two diagnostics of where the slowness comes from:
- linear codes: each window's weights projected onto the first K principal components of every
  120-frame training window (stride 5), K = 64 … 512; K = 128 is z_perf's size. What a code of that
  many numbers keeps of the motion when it is spent linearly;
- shorter windows: each 120-frame window cut into 60- and 30-frame pieces, each encoded and decoded
  alone; real speed measured on the same pieces. If the code's size were the limit, these would move faster.
Writes JSON (default benchmarks/motion/motion_smoothness.json).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks" / "motion"))

import motion_applications as apps  # noqa: E402
from motion_reconstruction import window_pca  # noqa: E402
from augment.motion.apps import edit  # noqa: E402
from augment.motion.training.checkpoint import load_checkpoint, resolve_checkpoint  # noqa: E402
from augment.io.paths import atomic_path  # noqa: E402
from augment.perf.livelink import load_shared_takes  # noqa: E402
from augment.perf.performance import split_by_take  # noqa: E402
from augment.rig.resolve import resolve_rig  # noqa: E402

FRAMES = 120
PIECES = (60, 30)  # shorter windows of the diagnostic, frames
CODE_SIZES = (64, 128, 256, 512)  # linear codes of the diagnostic, numbers per 120-frame window


def reconstruction_speed(ck, rig, wins, idents) -> float:
    """Mean face speed (mm/frame) of ``ck``'s reconstructions of ``wins``, one identity each."""
    z_ids = edit.encode_identities(ck.model, idents)
    return float(np.mean([apps.speed_mm(rig, edit.retarget(ck.model, w.weights, edit.frame_times(w.n_frames, 30.0),
                                                           z_id[None])[0]) for w, z_id in zip(wins, z_ids)]))


def pieces_of(wins, idents, frames: int):
    """Each window cut into consecutive ``frames``-frame pieces, each with its window's identity."""
    cut = [(w.window(s, frames), i) for w, i in zip(wins, idents) for s in range(0, w.n_frames - frames + 1, frames)]
    return [c[0] for c in cut], np.stack([c[1] for c in cut])


def checkpoint_row(name, rig, wins, idents, times) -> dict:
    ck = load_checkpoint(resolve_checkpoint(name), rig)
    z_id = edit.encode_identities(ck.model, idents[:1])[0]
    codes = ck.latents["z_perf"].sample(np.random.default_rng(1), 16, 1.0)
    sampled = [apps.speed_mm(rig, edit.decode(ck.model, z_id, z, times)) for z in codes]
    pieces = {str(f): reconstruction_speed(ck, rig, *pieces_of(wins, idents, f)) for f in PIECES}
    return {"checkpoint": str(ck.folder), "step": ck.step,
            "reconstruction_speed_mm": reconstruction_speed(ck, rig, wins, idents),
            "sampled_speed_mm": float(np.mean(sampled)), "piece_reconstruction_speed_mm": pieces}


def linear_code_speeds(rig, train, wins, idents) -> dict[str, float]:
    """Face speed of each window after projection onto K principal components of the training windows."""
    mean, modes = window_pca(train, FRAMES)
    out = {}
    for k in CODE_SIZES:
        rec = [((w.weights.reshape(-1) - mean) @ modes[:k].T @ modes[:k] + mean).reshape(w.weights.shape) for w in wins]
        out[str(k)] = float(np.mean([apps.speed_mm(rig, rig.evaluate(i, r.astype(np.float32)))
                                     for r, i in zip(rec, idents)]))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default="builtin")
    ap.add_argument("--checkpoint", nargs="+", default=["builtin"])
    ap.add_argument("--performances", default=str(REPO.parent / "shared" / "performances"))
    ap.add_argument("--json", default=str(REPO / "benchmarks" / "motion" / "motion_smoothness.json"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    rig = resolve_rig(args.rig)
    train, held = split_by_take(load_shared_takes(Path(args.performances), rig, 30.0), apps.HELD_OUT)
    wins = [w.window(0, FRAMES) for w in apps.windows_of(held, 8)]
    idents = np.random.default_rng(0).standard_normal((len(wins), rig.n_identity)).astype(np.float32)
    times = edit.frame_times(FRAMES, 30.0)
    real = {}
    for sigma in (0, 1, 2, 3):
        smooth = [w.weights if sigma == 0 else gaussian_filter1d(w.weights, sigma, axis=0, mode="nearest") for w in wins]
        real[str(sigma)] = float(np.mean([apps.speed_mm(rig, rig.evaluate(i, s)) for s, i in zip(smooth, idents)]))
    real_pieces = {str(f): float(np.mean([apps.speed_mm(rig, rig.evaluate(i, p.weights))
                                          for p, i in zip(*pieces_of(wins, idents, f))])) for f in PIECES}
    linear = linear_code_speeds(rig, train, wins, idents)
    rows = [checkpoint_row(c, rig, wins, idents, times) for c in args.checkpoint]
    print(f"real motion {real['0']:.3f} mm/frame; smoothed over sigma = 1 / 2 / 3 frames: "
          f"{real['1']:.3f} / {real['2']:.3f} / {real['3']:.3f}")
    print("linear codes of K numbers per window: " + ", ".join(f"K={k} {v:.3f} (x{v / real['0']:.2f})"
                                                                for k, v in linear.items()))
    for r in rows:
        pieces = ", ".join(f"{f} frames x{v / real_pieces[f]:.2f}" for f, v in r["piece_reconstruction_speed_mm"].items())
        print(f"{r['checkpoint']} (step {r['step']}): reconstructions {r['reconstruction_speed_mm']:.3f} "
              f"(x{r['reconstruction_speed_mm'] / real['0']:.2f}), samples {r['sampled_speed_mm']:.3f} "
              f"(x{r['sampled_speed_mm'] / real['0']:.2f}) mm/frame; shorter windows: {pieces}")
    with atomic_path(Path(args.json)) as tmp:
        tmp.write_text(json.dumps({"rig": rig.name, "windows": len(wins), "frames": FRAMES,
                                   "real_speed_mm_by_sigma_frames": real, "real_piece_speed_mm": real_pieces,
                                   "linear_code_speed_mm": linear, "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
