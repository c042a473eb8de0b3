"""Why the motion model does worse on a performer it never saw: cheap diagnostics on held-out windows.

    export AUGMENT_ICT_PATH=../shared/ict-facekit/ICT-FaceKit-FaceXModel.tar.xz
    python benchmarks/motion/motion_unseen_performer.py augment/assets/ict_motion [RUN ...] \
        [--identities 8 --threads 1 --every-frame --variants 'as is,re-centred']

For each checkpoint, on the balanced windows of each held-out take (the windows and identities of
``motion_reconstruction.py eval``: 8 windows of 120 frames per take × 8 prior identities), face mm:

- ``as is``: the model's reconstruction error, and ``motion`` (each window's mean mesh removed from
  prediction and truth: what is left once any constant offset is forgiven);
- ``re-centred``: the take with its own resting pose replaced by the training performer's (per channel,
  weights − the take's 5th percentile + the training takes' 5th percentile, clipped to [0, 1]), scored
  against the rig's mesh of those weights: the same motion from the training performer's neutral;
- ``other's offset``: the converse, the take moved onto the *other* held-out take's resting pose;
- ``half speed`` / ``double speed``: the take read at 0.5× / 2× (linear interpolation), same protocol;
- still face and linear code (128 numbers) on the same windows, for scale.

``--every-frame``: also each held-out frame once, model and still face (the protocol of eval's
"every frame" figures). Also weight statistics per performer (mean weight, speed per frame at 30 fps, share of values outside
the training takes' per-channel range, the channels whose mean differs most from the training takes').
Writes benchmarks/motion/motion_unseen_performer.json (``--json``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks" / "motion"))

from motion_reconstruction import (linear_code_mm, static_baseline_mm, tiling_windows,  # noqa: E402
                                   window_pca)
from augment.io.paths import atomic_path  # noqa: E402
from augment.motion.training.checkpoint import load_checkpoint, read_config  # noqa: E402
from augment.motion.training.data import identity_batches, load_takes, split_takes, validation_set  # noqa: E402
from augment.motion.training.train import TrainConfig, evaluate_mm, resolve_training_rig  # noqa: E402
from augment.rig.torch_rig import RigLayer  # noqa: E402


def take_name(take) -> str:
    return take.source.split("/")[-1]


def with_weights(take, weights: np.ndarray):
    """``take`` with other weights at the same frame rate (times restarted at 0)."""
    return dataclasses.replace(take, weights=np.ascontiguousarray(weights, np.float32),
                               times=np.arange(len(weights)) / take.fps, head_rotation=None, eye_rotation=None)


def at_speed(take, speed: float):
    """``take`` read at ``speed`` source frames per output frame (linear interpolation)."""
    pos = np.arange(0.0, take.n_frames - 1 + 1e-9, speed)
    lo = np.minimum(np.floor(pos).astype(int), take.n_frames - 2)
    frac = (pos - lo)[:, None]
    return with_weights(take, (1 - frac) * take.weights[lo] + frac * take.weights[lo + 1])


def rest_pose(weights: np.ndarray) -> np.ndarray:
    """(E,) a performer's resting pose: each channel's 5th percentile over the frames."""
    return np.percentile(weights, 5, axis=0)


def weight_stats(train_w: np.ndarray, takes: dict[str, np.ndarray], names: list[str], top: int = 8) -> dict:
    lo, hi = train_w.min(0), train_w.max(0)
    std = train_w.std(0) + 1e-6
    out = {}
    for name, w in {"training takes": train_w, **takes}.items():
        z = (w.mean(0) - train_w.mean(0)) / std
        order = np.argsort(-np.abs(z))[:top]
        out[name] = {"frames": len(w), "mean_weight": float(w.mean()),
                     "speed_per_frame": float(np.abs(np.diff(w, axis=0)).mean()),
                     "outside_training_range": float(((w < lo - 0.02) | (w > hi + 0.02)).mean()),
                     "rest_pose_mean": float(rest_pose(w).mean()),
                     "largest_mean_shifts": {names[i]: [round(float(w[:, i].mean()), 3), round(float(z[i]), 2)]
                                             for i in order}}
    return out


VARIANTS = ("as is", "re-centred", "other's offset", "half speed", "double speed")


def variants(take, other, train_rest: np.ndarray, labels) -> dict:
    rest = rest_pose(take.weights)
    make = {"as is": lambda: take,
            "re-centred": lambda: with_weights(take, np.clip(take.weights - rest + train_rest, 0, 1)),
            "other's offset": lambda: with_weights(take, np.clip(take.weights - rest + rest_pose(other.weights), 0, 1)),
            "half speed": lambda: at_speed(take, 0.5), "double speed": lambda: at_speed(take, 2.0)}
    return {label: make[label]() for label in labels}


def diagnose(model, layer, rig, train_takes, val_takes, face, seed: int, windows: int, identities: int,
             pca, labels=VARIANTS, baselines: bool = True) -> dict:
    """Face / whole / motion mm of the model on each variant of each held-out take's balanced windows;
    ``baselines``: also the still face and linear code on the takes as they are (the same for every
    run that shares the windows and identities, so computed once)."""
    cpu = torch.device("cpu")
    train_rest = rest_pose(np.concatenate([t.weights for t in train_takes]))
    out = {}
    for k, take in enumerate(val_takes):
        other = val_takes[(k + 1) % len(val_takes)]
        rows = {}
        for label, variant in variants(take, other, train_rest, labels).items():
            batches = validation_set([variant], np.random.default_rng([seed, 1]), windows, identities, 120,
                                     rig.n_identity)
            row = evaluate_mm(model, layer, batches, face, cpu)
            row["motion_face_mm"] = evaluate_mm(model, layer, batches, face, cpu, within_window=True)["face_mm"]
            if label == "as is" and baselines:
                row.update(static_baseline_mm(layer, batches, face))
                row.update(linear_code_mm(layer, train_takes, batches, face, 128, pca=pca))
            rows[label] = row
        out[take_name(take)] = rows
    return out


def every_frame(model, layer, rig, val_takes, face, seed: int, identities: int = 8, baselines: bool = True) -> dict:
    """Each held-out frame once (``motion_reconstruction.py eval``'s tiling and identities, seed
    training seed + 3000): the model and (``baselines``) the still face, face / whole mm per take."""
    idents = np.random.default_rng(seed).standard_normal((identities, rig.n_identity))
    out = {}
    for take in val_takes:
        batches = identity_batches(tiling_windows(take, 120), idents)
        row = evaluate_mm(model, layer, batches, face, torch.device("cpu"))
        out[take_name(take)] = {**row, **(static_baseline_mm(layer, batches, face) if baselines else {})}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--windows", type=int, default=8, help="windows per held-out take")
    ap.add_argument("--identities", type=int, default=8)
    ap.add_argument("--variants", default=",".join(VARIANTS),
                    help=f"comma-separated, of {', '.join(VARIANTS)} ('as is' always runs)")
    ap.add_argument("--every-frame", action="store_true",
                    help="also score every frame of each held-out take once (× 8 identities), model and still face")
    ap.add_argument("--no-baselines", action="store_true",
                    help="skip the still face and linear code (they depend only on the windows and identities)")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument("--json", default=str(REPO / "benchmarks" / "motion" / "motion_unseen_performer.json"))
    args = ap.parse_args()
    labels = ["as is"] + [v for v in args.variants.split(",") if v and v != "as is"]
    unknown = sorted(set(labels) - set(VARIANTS))
    if unknown:
        raise SystemExit(f"--variants: unknown {unknown}; known: {list(VARIANTS)}")
    torch.set_num_threads(args.threads)
    first = TrainConfig.model_validate(read_config(Path(args.runs[0]))["train"])
    rig = resolve_training_rig(first.rig)
    takes = load_takes(first.performances, rig, first.fps)
    train_takes, val_takes = split_takes(takes, first.validation_takes, first.min_frames)
    stats = weight_stats(np.concatenate([t.weights for t in train_takes]),
                         {take_name(t): t.weights for t in val_takes}, list(rig.expression_names))
    layer, face, pca = RigLayer(rig), rig.face_region(), window_pca(train_takes, 120)
    result = {"weight_stats": stats, "runs": {}}
    for run in args.runs:
        cfg = TrainConfig.model_validate(read_config(Path(run))["train"])
        if list(cfg.validation_takes) != list(first.validation_takes) or cfg.rig != first.rig or cfg.seed != first.seed:
            raise SystemExit(f"{run}: held out {cfg.validation_takes} on rig {cfg.rig!r} with seed {cfg.seed}, "
                             f"not as {args.runs[0]}")
        baselines = run == args.runs[0] and not args.no_baselines  # the same windows and identities for every run
        model = load_checkpoint(Path(run), rig).model
        # the seed of motion_reconstruction.py eval's balanced set: the same windows and identities
        result["runs"][run] = diagnose(model, layer, rig, train_takes, val_takes, face, cfg.seed + 1000,
                                       args.windows, args.identities, pca, labels, baselines)
        if args.every_frame:
            result["runs"][run]["every frame"] = every_frame(model, layer, rig, val_takes, face, cfg.seed + 3000,
                                                             baselines=baselines)
    print_tables(result)
    with atomic_path(args.json) as tmp:
        tmp.write_text(json.dumps(result, indent=2) + "\n")
    return 0


def print_tables(result: dict) -> None:
    nan = float("nan")
    print("weight statistics: mean weight, change per frame at 30 fps, share outside the training range, rest pose")
    for name, s in result["weight_stats"].items():
        shifts = ", ".join(f"{k} {v[0]:.2f} ({v[1]:+.1f} sd)" for k, v in list(s["largest_mean_shifts"].items())[:6])
        print(f"  {name:32} {s['mean_weight']:.3f} {s['speed_per_frame']:.4f} {s['outside_training_range']:.4f} "
              f"{s['rest_pose_mean']:.3f} | {shifts}")
    print("face mm on each held-out take's balanced windows (motion: window means removed)")
    first = next(iter(result["runs"].values()))
    for run, per_take in result["runs"].items():
        for take, row in per_take.get("every frame", {}).items():
            still = first["every frame"][take]
            print(f"  {Path(run).name:16} {take:32} every frame once (x 8 identities): model {row['face_mm']:.3f} / "
                  f"{row['all_mm']:.3f}, still face {still.get('static_face_mm', nan):.3f} / "
                  f"{still.get('static_all_mm', nan):.3f}")
        for take, rows in per_take.items():
            if take == "every frame":
                continue
            base = first[take]["as is"]
            cells = "  ".join(f"{label} {r['face_mm']:.3f} ({r['motion_face_mm']:.3f})" for label, r in rows.items())
            print(f"  {Path(run).name:16} {take:32} {cells} | still {base.get('static_face_mm', nan):.3f} "
                  f"linear {base.get('linear_face_mm', nan):.3f}")


if __name__ == "__main__":
    sys.exit(main())
