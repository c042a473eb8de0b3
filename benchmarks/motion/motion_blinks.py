"""Why sampled performances blink less than real ones (issue 4): the same blink count at each stage
between a real take and a sampled one. Prints a table and writes JSON.

    python benchmarks/motion/motion_blinks.py [--rig builtin] [--checkpoint builtin] [--takes held_out|training]
                                       [--every K] [--json OUT]

The held-out takes (``facial``, ``MySlate_3_Jason_Millers_iPhone``; or with ``--takes training`` the
five training takes) are cut into consecutive 120-frame windows (the remainder dropped; ``--every K``
keeps every K-th), each on its own prior identity. A blink is a rising crossing of 0.5
by the mean of eyeBlink_L and eyeBlink_R (``motion_applications.blink_rate``), counted per window.
Rows, each over the same windows:
- real weights, as captured;
- real weights low-passed with a Gaussian of σ = 3 frames (100 ms);
- weights recovered from the rig's meshes of the real weights (what the measurement itself loses:
  ``motion_applications.recover_weights``, as for decoded meshes);
- the model's reconstructions (encode the real weights, decode), weights recovered;
- as many samples of the z_perf Gaussian (temperature 1, one window each), weights recovered.
Besides blinks per minute, the share of frames with the eyes closed (blink ≥ 0.5) and the mean of each
window's highest blink value.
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

from augment.motion.apps import edit  # noqa: E402
from augment.motion.training.checkpoint import load_checkpoint, resolve_checkpoint  # noqa: E402
from augment.io.paths import atomic_path  # noqa: E402
from augment.perf.livelink import load_shared_takes  # noqa: E402
from augment.perf.performance import split_by_take  # noqa: E402
from augment.rig.resolve import resolve_rig  # noqa: E402

FRAMES = 120
FPS = 30.0


def blink_stats(weights: list[np.ndarray], names: list[str]) -> dict[str, float]:
    """Blinks per minute, share of closed frames and mean window peak over (T, E) windows."""
    blink = [0.5 * (w[:, names.index("eyeBlink_L")] + w[:, names.index("eyeBlink_R")]) for w in weights]
    minutes = sum(len(b) for b in blink) / FPS / 60.0
    count = sum(apps.blink_rate(w, names, FPS) * len(w) / FPS / 60.0 for w in weights)
    return {"blinks_per_min": float(count / minutes), "blinks": int(round(count)),
            "closed_share": float(np.mean(np.concatenate(blink) >= 0.5)),
            "mean_window_peak": float(np.mean([b.max() for b in blink]))}


def decoded_weights(ck, rig, wins, idents) -> list[np.ndarray]:
    """Weights recovered from the model's reconstruction of each window."""
    times = edit.frame_times(FRAMES, FPS)
    z_ids = edit.encode_identities(ck.model, idents)
    return [apps.recover_weights(rig, edit.retarget(ck.model, w.weights, times, z_id[None])[0], ident)[0]
            for w, z_id, ident in zip(wins, z_ids, idents)]


def sampled_weights(ck, rig, idents, rng) -> list[np.ndarray]:
    """Weights recovered from one sampled window per identity."""
    times = edit.frame_times(FRAMES, FPS)
    codes = edit.sample_performance_codes(ck.latents, rng, len(idents), 1.0)
    verts = edit.decode_many(ck.model, edit.encode_identities(ck.model, idents), codes, times)  # (N, T, V, 3)
    return [apps.recover_weights(rig, v, ident)[0] for v, ident in zip(verts, idents)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default="builtin")
    ap.add_argument("--checkpoint", default="builtin")
    ap.add_argument("--performances", default=str(REPO.parent / "shared" / "performances"))
    ap.add_argument("--takes", choices=["held_out", "training"], default="held_out")
    ap.add_argument("--every", type=int, default=1, help="keep every K-th window")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=str(REPO / "benchmarks" / "motion" / "motion_blinks.json"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    rig = resolve_rig(args.rig)
    ck = load_checkpoint(resolve_checkpoint(args.checkpoint), rig)
    train, held = split_by_take(load_shared_takes(Path(args.performances), rig, FPS), apps.HELD_OUT)
    takes = held if args.takes == "held_out" else train
    wins = [t.window(s, FRAMES) for t in takes for s in range(0, t.n_frames - FRAMES + 1, FRAMES * args.every)]
    rng = np.random.default_rng(args.seed)
    idents = rng.standard_normal((len(wins), rig.n_identity)).astype(np.float32)
    names = list(rig.expression_names)
    stages = {
        "real": [w.weights for w in wins],
        "real_lowpass_3_frames": [gaussian_filter1d(w.weights, 3.0, axis=0, mode="nearest") for w in wins],
        "real_recovered": [apps.recover_weights(rig, rig.evaluate(i, w.weights), i)[0] for w, i in zip(wins, idents)],
        "reconstructed_recovered": decoded_weights(ck, rig, wins, idents),
        "sampled_recovered": sampled_weights(ck, rig, idents, rng),
    }
    rows = {k: blink_stats(v, names) for k, v in stages.items()}
    print(f"{ck.folder} (step {ck.step}), rig {rig.name}, {args.takes} takes: {len(wins)} windows of {FRAMES} frames "
          f"({len(wins) * FRAMES / FPS:.0f} s)")
    for k, r in rows.items():
        print(f"  {k:<26} {r['blinks_per_min']:5.1f} blinks/min ({r['blinks']:3d}), closed {100 * r['closed_share']:5.1f} %"
              f" of frames, mean window peak {r['mean_window_peak']:.2f}")
    with atomic_path(Path(args.json)) as tmp:
        tmp.write_text(json.dumps({"checkpoint": str(ck.folder), "step": ck.step, "rig": rig.name, "takes": args.takes,
                                   "windows": len(wins), "frames": FRAMES, "seed": args.seed, "rows": rows},
                                  indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
