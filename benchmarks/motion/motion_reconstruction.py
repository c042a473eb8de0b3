"""Reconstruction table (the paper's Table 1 protocol) and the styled-vs-Simple ablation.

    # evaluate trained checkpoints on held-out takes × held-out identities
    python benchmarks/motion/motion_reconstruction.py eval RUN_DIR [RUN_DIR ...] [--windows 16 --identities 8]
    # train variants at equal size and steps, then plot their validation curves
    python benchmarks/motion/motion_reconstruction.py ablation --rig builtin --steps 300 --batch-size 8 \
        --variants styled:basis,simple:basis[,styled:direct] --out /tmp/ablation
    # decoder layouts on expressions alone (every window on the mean face)
    python benchmarks/motion/motion_reconstruction.py ablation --zero-identity --steps 900 --val-every 150 \
        --variants styled:basis,styled:basis:time_shift_max_s=12,simple:basis --out /tmp/layout

Metric: mean per-vertex Euclidean distance in mm between the decoded mesh and the rig's own mesh
(real take weights on a prior identity), over every frame of ``windows`` 120-frame windows from the
held-out takes (``facial`` and ``MySlate_3_Jason_Millers_iPhone`` by default) × ``identities``
held-out prior identities; face region (``rig.face_region()``) and whole mesh. The windows are
spread evenly over the takes, so each held-out take weighs the same however long it is; ``eval``
also scores every frame of each held-out take once (per take, and over all held-out frames), and the
balanced windows of each take alone with the still face and linear code beside the model. Writes JSON beside
the output (``eval``: benchmarks/motion/motion_reconstruction.json; ``ablation``: OUT/ablation.json and
OUT/ablation.png). ``eval`` also decodes 16 prior identities at zero expression weights: the
identity path alone ("neutral id", whole mesh), beside the size of those identities' offsets.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np
import torch
import yaml

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.motion.training.checkpoint import load_checkpoint, read_config  # noqa: E402
from augment.motion.training.data import identity_batches, load_takes, split_takes, validation_set  # noqa: E402
from augment.motion.training.loop import plot_curves, train_run  # noqa: E402
from augment.motion.training.train import (TrainConfig, evaluate_mm, mean_errors_mm, prepare_data,  # noqa: E402
                                  resolve_training_rig, still_face)
from augment.io.paths import atomic_path  # noqa: E402
from augment.rig.torch_rig import RigLayer  # noqa: E402


def errors_and_motion_mm(rig_layer: RigLayer, batches, face: np.ndarray, predict) -> tuple[dict[str, float], float]:
    """(face / whole errors, within-window face error) of ``predict`` (see ``mean_errors_mm``)."""
    cpu = torch.device("cpu")
    return (mean_errors_mm(rig_layer, batches, face, cpu, predict),
            mean_errors_mm(rig_layer, batches, face, cpu, predict, within_window=True)["face_mm"])


def static_baseline_mm(rig_layer: RigLayer, batches, face: np.ndarray) -> dict[str, float]:
    """Error of the best *static* answer per window (``still_face``): a model that only captured each
    window's average expression would score this; its within-window error is the size of the motion."""
    res, motion = errors_and_motion_mm(rig_layer, batches, face, still_face(rig_layer))
    return {"static_face_mm": res["face_mm"], "static_all_mm": res["all_mm"], "motion_size_face_mm": motion}


def window_pca(takes, frames: int, stride: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """(mean (frames*E,), principal directions (N, frames*E)) of the weights of every ``frames``-frame
    window of ``takes`` (start every ``stride`` frames), flattened: the linear code of a window."""
    flat = np.stack([p.weights[s:s + frames].reshape(-1) for p in takes
                     for s in range(0, p.n_frames - frames + 1, stride)]).astype(np.float64)
    mean = flat.mean(0)
    return mean, np.linalg.svd(flat - mean, full_matrices=False)[2]


def linear_code_mm(rig_layer: RigLayer, train_takes, batches, face: np.ndarray, dims: int, frames: int = 120,
                   pca: tuple[np.ndarray, np.ndarray] | None = None) -> dict[str, float]:
    """Error of the best *linear* code of ``dims`` numbers per window: PCA of the weights of every
    ``frames``-frame training window (stride 5), applied to the held-out windows (identity exact).
    A reference for what a 128-D z_perf can carry, not a model the package offers. ``pca``: the
    ``window_pca`` of ``train_takes``, when already computed."""
    mean, modes = pca if pca is not None else window_pca(train_takes, frames)
    modes, mean_t = torch.from_numpy(modes[:dims]), torch.from_numpy(mean)

    def linear(ident: torch.Tensor, w: torch.Tensor, times: torch.Tensor) -> torch.Tensor:
        if w.shape[1] != frames:
            raise ValueError(f"linear code baseline needs {frames}-frame windows, got {w.shape[1]}")
        x = w.reshape(-1).double() - mean_t
        rec = (x @ modes.T @ modes + mean_t).float().reshape(w.shape)
        return rig_layer(ident[:, None], rec)[0]

    res, motion = errors_and_motion_mm(rig_layer, batches, face, linear)
    return {"linear_face_mm": res["face_mm"], "linear_all_mm": res["all_mm"], "linear_motion_face_mm": motion}


def neutral_identity_mm(model, rig, n_identities: int, seed: int, frames: int = 60) -> dict[str, float]:
    """Identity alone: prior identities at zero expression weights for ``frames`` frames, decoded
    from their codes; whole-mesh error in mm, beside the size of the identity offsets themselves."""
    rng = np.random.default_rng(seed)
    times = torch.arange(frames, dtype=torch.float32)[None] / 30.0
    errors, sizes = [], []
    with torch.no_grad():
        z_perf = model.encode_performance(torch.zeros(1, frames, rig.n_expressions), times)
        for _ in range(n_identities):
            neutral = rig.evaluate(rng.standard_normal(rig.n_identity), np.zeros(rig.n_expressions))
            offsets = torch.from_numpy((neutral - rig.canonical).astype(np.float32))[None]
            verts = model.decode(model.encode_identity(model.space.encode(offsets)), z_perf, times)[0].numpy()
            errors.append(float(np.linalg.norm(verts - neutral[None], axis=-1).mean()))
            sizes.append(float(np.linalg.norm(neutral - rig.canonical, axis=-1).mean()))
    return {"neutral_identity_all_mm": 1000 * float(np.mean(errors)), "identity_size_all_mm": 1000 * float(np.mean(sizes))}


def tiling_windows(take, frames: int) -> list:
    """Every frame of ``take`` once: ceil(T / frames) consecutive windows of near-equal length."""
    edges = np.linspace(0, take.n_frames, -(-take.n_frames // frames) + 1).round().astype(int)
    return [take.window(int(a), int(b - a)) for a, b in zip(edges[:-1], edges[1:])]


def all_frames_mm(model, layer: RigLayer, rig, takes, face: np.ndarray, identities: int, seed: int,
                  frames: int = 120) -> dict:
    """Face / whole errors over *every* frame of each held-out take (tiled into windows of at most
    ``frames``) × ``identities`` prior identities: per take, and over all held-out frames together
    (each frame counts once, so a long take weighs more than a short one)."""
    idents = np.random.default_rng(seed).standard_normal((identities, rig.n_identity))
    per_take, sums, total = {}, {"face_mm": 0.0, "all_mm": 0.0}, 0
    for take in takes:
        wins = tiling_windows(take, frames)
        res = evaluate_mm(model, layer, identity_batches(wins, idents), face, torch.device("cpu"))
        per_take[take.source.split("/")[-1]] = {**res, "frames": take.n_frames, "windows": len(wins)}
        for k in sums:
            sums[k] += res[k] * take.n_frames
        total += take.n_frames
    return {"per_take": per_take, **{f"every_frame_{k}": v / total for k, v in sums.items()}}


def balanced_per_take(model, layer: RigLayer, rig, train_takes, val_takes, face: np.ndarray, seed: int, windows: int,
                      identities: int, dims: int) -> dict[str, dict[str, float]]:
    """The balanced windows of each held-out take alone (the same windows and identities as the
    balanced set, which draws identities from ``[seed, 1]`` and alternates takes window by window):
    model, still face and linear code side by side, face / whole mm and the model's motion error."""
    pca = window_pca(train_takes, 120)
    per_take = {}
    for take in val_takes:
        rng = np.random.default_rng([seed, 1])
        mine = len(range(val_takes.index(take), windows, len(val_takes)))
        batches = validation_set([take], rng, mine, identities, 120, rig.n_identity)
        res = evaluate_mm(model, layer, batches, face, torch.device("cpu"))
        res["motion_face_mm"] = evaluate_mm(model, layer, batches, face, torch.device("cpu"),
                                            within_window=True)["face_mm"]
        res.update(static_baseline_mm(layer, batches, face))
        res.update(linear_code_mm(layer, train_takes, batches, face, dims, pca=pca))
        per_take[take.source.split("/")[-1]] = {"windows": mine, **res}
    return per_take


def evaluate_run(folder: Path, windows: int, identities: int) -> dict:
    meta = read_config(folder)
    train_cfg = TrainConfig.model_validate(meta["train"])
    rig = resolve_training_rig(train_cfg.rig)
    ckpt = load_checkpoint(folder, rig)
    # another seed than training's: a fresh draw of held-out identities (the seed only feeds that draw here)
    eval_cfg = train_cfg.model_copy(update={"val_windows": windows, "val_identities": identities, "val_frames": 120,
                                            "seed": train_cfg.seed + 1000})
    takes = load_takes(eval_cfg.performances, rig, eval_cfg.fps)
    data = prepare_data(eval_cfg, rig=rig, takes=takes)
    layer, face = RigLayer(rig), rig.face_region()
    res = evaluate_mm(ckpt.model, layer, data.validation, face, torch.device("cpu"))
    res["motion_face_mm"] = evaluate_mm(ckpt.model, layer, data.validation, face, torch.device("cpu"),
                                        within_window=True)["face_mm"]
    res.update(static_baseline_mm(layer, data.validation, face))
    res.update(linear_code_mm(layer, data.train, data.validation, face, ckpt.config.dim))
    res.update(neutral_identity_mm(ckpt.model, rig, 16, train_cfg.seed + 2000))
    # the same protocol on the training takes: how much of the held-out error is a generalisation gap
    train_batches = validation_set(data.train, np.random.default_rng(train_cfg.seed + 4000), 16, 4, 120,
                                   rig.n_identity)
    res["training_takes_face_mm"] = evaluate_mm(ckpt.model, layer, train_batches, face, torch.device("cpu"))["face_mm"]
    _, val_takes = split_takes(takes, train_cfg.validation_takes, train_cfg.min_frames)
    res.update(all_frames_mm(ckpt.model, layer, rig, val_takes, face, identities, train_cfg.seed + 3000))
    res["balanced_per_take"] = balanced_per_take(ckpt.model, layer, rig, data.train, val_takes, face, eval_cfg.seed,
                                                 windows, identities, ckpt.config.dim)
    return {"run": str(folder), "rig": rig.name, "kind": ckpt.config.kind, "output": ckpt.config.output,
            "step": ckpt.step, "parameters": meta["parameters"], "windows": windows, "identities": identities,
            "validation_takes": train_cfg.validation_takes, **res}


def cmd_eval(args: argparse.Namespace) -> int:
    if args.threads:
        torch.set_num_threads(args.threads)
    rows = [evaluate_run(Path(f), args.windows, args.identities) for f in args.runs]
    print("face / whole mm over every frame; 'motion' scores only the motion inside each window (each window's "
          "mean mesh removed). still face: every frame gets its window's mean weights; linear code: PCA of "
          "training windows with as many numbers as z_perf.")
    print(f"{'run':28} {'kind':7} {'steps':>6} {'face':>6} {'whole':>6} {'motion':>7} | {'still face':>16} "
          f"{'motion':>7} | {'linear code':>16} {'motion':>7} | {'neutral id':>10} {'id size':>7}")
    for r in rows:
        print(f"{Path(r['run']).name:28} {r['kind']:7} {r['step']:>6} {r['face_mm']:>6.3f} {r['all_mm']:>6.3f} "
              f"{r['motion_face_mm']:>7.3f} | {r['static_face_mm']:>7.3f} / {r['static_all_mm']:>6.3f} "
              f"{r['motion_size_face_mm']:>7.3f} | {r['linear_face_mm']:>7.3f} / {r['linear_all_mm']:>6.3f} "
              f"{r['linear_motion_face_mm']:>7.3f} | {r['neutral_identity_all_mm']:>10.3f} "
              f"{r['identity_size_all_mm']:>7.3f}")
    print("every held-out frame once (takes tiled into windows of at most 120 frames), per take and all together:")
    for r in rows:
        takes = "  ".join(f"{name} ({t['frames']} frames) {t['face_mm']:.3f} / {t['all_mm']:.3f}"
                          for name, t in r["per_take"].items())
        print(f"{Path(r['run']).name:28} all frames {r['every_frame_face_mm']:.3f} / {r['every_frame_all_mm']:.3f}  "
              f"| {takes} | training takes (16 windows x 4 identities) {r['training_takes_face_mm']:.3f}")
    print("balanced windows of each held-out take alone, face mm: model (motion) | still face | linear code")
    for r in rows:
        takes = "  ".join(f"{name} ({t['windows']} windows) {t['face_mm']:.3f} ({t['motion_face_mm']:.3f}) | "
                          f"{t['static_face_mm']:.3f} | {t['linear_face_mm']:.3f}"
                          for name, t in r["balanced_per_take"].items())
        print(f"{Path(r['run']).name:28} {takes}")
    with atomic_path(args.json) as tmp:
        tmp.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


def split_variants(text: str) -> list[str]:
    """Comma-separated variants; commas inside [...] belong to a list value (``speed_range=[1,1]``)."""
    return [v for v in re.split(r",(?![^\[]*\])", text) if v]


def parse_variant(variant: str, base: TrainConfig) -> tuple[str, TrainConfig]:
    """``kind:output[:key=value ...]`` → (folder name, config); keys are MotionConfig fields, else
    TrainConfig fields (e.g. ``styled:basis:identity_whiten=true:time_shift_max_s=12``)."""
    kind, output, *pairs = variant.split(":")
    model, train = {"kind": kind, "output": output}, {}
    for pair in pairs:
        key, value = pair.split("=")
        target = model if key in type(base.model).model_fields else train
        target[key] = yaml.safe_load(value)  # numbers, true/false, [lists]
    cfg = TrainConfig.model_validate({**base.model_dump(), **train, "model": {**base.model.model_dump(), **model}})
    return variant.replace(":", "_").replace("=", "-"), cfg


def cmd_ablation(args: argparse.Namespace) -> int:
    torch.set_num_threads(args.threads)
    out = Path(args.out)
    curves, rows = {}, []
    base = TrainConfig(rig=args.rig, steps=args.steps, batch_size=args.batch_size, val_every=args.val_every,
                       seed=args.seed, threads=args.threads, latent_windows=64, latent_identities=64,
                       identity_scale=0.0 if args.zero_identity else 1.0)
    data = prepare_data(base)  # the same takes, split and validation set for every variant
    layer, face = RigLayer(data.rig), data.rig.face_region()
    motion_size = static_baseline_mm(layer, data.validation, face)["motion_size_face_mm"]
    for variant in split_variants(args.variants):
        name, cfg = parse_variant(variant, base)
        summary = train_run(cfg, out / name, progress=False, data=data)
        curve = json.loads((out / name / "val_curve.json").read_text())
        curves[variant] = curve
        model = load_checkpoint(out / name, data.rig).model
        motion = evaluate_mm(model, layer, data.validation, face, torch.device("cpu"), within_window=True)
        rows.append({"variant": variant, "parameters": summary["parameters"], "seconds": summary["seconds"],
                     **{k: curve[-1][k] for k in ("step", "face_mm", "all_mm")}, "motion_face_mm": motion["face_mm"],
                     "motion_size_face_mm": motion_size,
                     **(neutral_identity_mm(model, data.rig, 16, args.seed + 2000) if not args.zero_identity else {})})
        print(json.dumps(rows[-1]), flush=True)
    plot_curves(curves, out / "ablation.png")
    plot_curves(curves, out / "ablation_whole.png", key="all_mm")
    ref = rows[0]
    print(f"\nmotion: within-window face error (each window's mean mesh removed); a still face scores {motion_size:.3f}")
    print(f"{'variant':56} {'params':>10} {'steps':>6} {'face mm':>8} {'whole mm':>9} {'motion':>7} "
          f"{'face ratio':>10} {'id alone':>8} {'s':>6}")
    for r in rows:
        print(f"{r['variant']:56} {r['parameters']:>10,} {r['step']:>6} {r['face_mm']:>8.3f} {r['all_mm']:>9.3f} "
              f"{r['motion_face_mm']:>7.3f} {r['face_mm'] / ref['face_mm']:>10.2f} "
              f"{r.get('neutral_identity_all_mm', float('nan')):>8.3f} {r['seconds']:>6.0f}")
    with atomic_path(out / "ablation.json") as tmp:
        tmp.write_text(json.dumps({"config": base.model_dump(mode="json"), "rows": rows, "curves": curves}, indent=2))
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    ev = sub.add_parser("eval")
    ev.add_argument("runs", nargs="+")
    ev.add_argument("--windows", type=int, default=16)
    ev.add_argument("--identities", type=int, default=8)
    ev.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    ev.add_argument("--json", default=str(REPO / "benchmarks" / "motion" / "motion_reconstruction.json"))
    ab = sub.add_parser("ablation")
    ab.add_argument("--rig", default="builtin")
    ab.add_argument("--steps", type=int, default=300)
    ab.add_argument("--batch-size", type=int, default=8)
    ab.add_argument("--val-every", type=int, default=50)
    ab.add_argument("--seed", type=int, default=0)
    ab.add_argument("--threads", type=int, default=1)
    ab.add_argument("--variants", default="styled:basis,simple:basis",
                    help="comma-separated kind:output[:key=value ...] (MotionConfig or TrainConfig fields)")
    ab.add_argument("--zero-identity", action="store_true",
                    help="every window on the mean face (TrainConfig.identity_scale 0): expressions only")
    ab.add_argument("--out", required=True)
    args = ap.parse_args()
    np.set_printoptions(precision=3)
    return cmd_ablation(args) if args.cmd == "ablation" else cmd_eval(args)


if __name__ == "__main__":
    sys.exit(main())
