"""Motion applications measured on real held-out takes (issue 4): in-betweening, gaps, denoising,
extrapolation, sampling. Prints a table and writes JSON.

    python benchmarks/motion/motion_applications.py [--checkpoint builtin] [--rig builtin] [--windows 2] [--steps 150]
    # key-frames and gaps alone, on windows of the training takes (where the model reconstructs well)
    python benchmarks/motion/motion_applications.py --checkpoint ict --rig ict --training-takes --windows 1 --steps 100 \
        --out benchmarks/motion/motion_inbetween_training_ict.json

Protocol. Windows of 121 frames (4 s at 30 fps) evenly spread over the held-out takes ``facial`` and
``MySlate_3_Jason_Millers_iPhone`` (never trained on), each on its own prior identity; ground truth
is the rig's mesh of the real weights. Errors are mean per-vertex Euclidean distances in mm over the
face region (``rig.face_region()``) on the frames that were not observed.

- key-frames: every 10th frame observed (and the last); linear = per-vertex linear interpolation
  of the key-frames; ours = projection (``edit_project.project``) of the key-frames, and ours+keys
  = the same plus the key-frame residuals interpolated linearly (exact at the keys).
- gap: 20 missing frames (50..69) in each window; same three.
- denoising: Gaussian noise on vertices (1 mm per axis) or on weights (σ 0.1, clipped to [0, 1]);
  error of the input vs of the projection, every frame.
- extrapolation: each window's z_perf decoded for 4× its length (16 s); fraction of vertex
  coordinates whose offset from the model's own neutral face (for that z_id, ``edit.rest_face``)
  leaves the range of the training takes' expression offsets by more than 1 mm, the largest excess,
  the same per 4 s quarter and for the window decoded at its own length; the share of blend weights
  recovered from the decoded meshes that leave the training takes' per-shape range by more than
  0.05; and the mean frame-to-frame speed vs the real windows' (goal within 2×), per 4 s quarter.
- sampling: z_perf from the fitted Gaussian (temperature 1), 10 s each, one prior identity, made
  as datasets make them (segments of the training window with codes of their own, cross-faded:
  ``motion.chain``) and, for comparison, from one code decoded past the window;
  diversity = mean pairwise distance between sequences (vs the same for real windows);
  plausibility = blink rate (per minute) and jawOpen 5-95 % range of weights recovered from the
  decoded meshes with ``perf.fit.fit_weights`` vs the real takes; range excess as for extrapolation.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.motion.apps import edit  # noqa: E402
from augment.motion.apps.chain import decode_segments  # noqa: E402
from augment.motion.training.checkpoint import load_checkpoint, resolve_checkpoint  # noqa: E402
from augment.motion.apps.edit_project import (ProjectionConfig, fit_expression_weights, gap_mask,  # noqa: E402
                                         keyframe_mask, linear_fill, project)
from augment.io.paths import atomic_path  # noqa: E402
from augment.perf.livelink import load_shared_takes  # noqa: E402
from augment.perf.performance import split_by_take  # noqa: E402
from augment.rig.resolve import resolve_rig  # noqa: E402
from augment.sampling.segments import segment_starts  # noqa: E402

HELD_OUT = ["facial", "MySlate_3_Jason_Millers_iPhone"]
FRAMES = 121
FPS = 30.0


def face_mm(rig, a, b, frames=None):
    face = rig.face_region()
    sel = slice(None) if frames is None else frames
    return float(np.linalg.norm(a[sel][:, face] - b[sel][:, face], axis=-1).mean() * 1e3)


def speed_mm(rig, verts):
    face = rig.face_region()
    return float(np.linalg.norm(np.diff(verts[:, face], axis=0), axis=-1).mean() * 1e3)


def masked_case(ck, rig, truth, times, mask, cfg):
    """(linear, ours, ours+keys) errors on the unobserved frames."""
    target = truth.copy()
    target[~mask] = np.nan
    res = project(ck.model, rig, target, times, frame_mask=mask, latents=ck.latents, config=cfg)
    keys = res.vertices + linear_fill(np.nan_to_num(target - res.vertices), times, mask)
    lin = linear_fill(truth, times, mask)
    return face_mm(rig, lin, truth, ~mask), face_mm(rig, res.vertices, truth, ~mask), face_mm(rig, keys, truth, ~mask)


def blink_rate(weights, names, fps):
    """Blinks per minute: rising crossings of 0.5 by the mean of eyeBlink_L and eyeBlink_R."""
    blink = 0.5 * (weights[:, names.index("eyeBlink_L")] + weights[:, names.index("eyeBlink_R")])
    closed = blink >= 0.5
    return float(np.count_nonzero(closed[1:] & ~closed[:-1]) / (len(blink) / fps / 60.0))


def jaw_range(weights, names):
    jaw = weights[:, names.index("jawOpen")]
    return float(np.percentile(jaw, 95) - np.percentile(jaw, 5))


def recover_weights(rig, verts, ident):
    """Weights from decoded meshes: ``perf.fit.fit_weights``; the ridge fit where the rig's shapes are
    linearly dependent and the exact solver refuses (the built-in head)."""
    from augment.perf.fit import fit_weights

    try:
        return fit_weights(rig, verts, identity=ident)[0], "perf.fit.fit_weights"
    except np.linalg.LinAlgError:
        return fit_expression_weights(rig, verts, ident, np.arange(rig.n_vertices)), "edit_project.fit_expression_weights"


def windows_of(takes, per_take):
    out = []
    for take in takes:
        for i in range(per_take):
            start = int(round((take.n_frames - FRAMES) * (i + 0.5) / per_take))
            out.append(take.window(start, FRAMES))
    return out


def load_setup(args):
    """(rig, checkpoint, training takes, held-out takes) named by ``args``."""
    torch.set_num_threads(args.threads)
    rig = resolve_rig(args.rig)
    ck = load_checkpoint(resolve_checkpoint(args.checkpoint), rig)
    train, held = split_by_take(load_shared_takes(Path(args.performances), rig, FPS), HELD_OUT)
    return rig, ck, train, held


def run(args) -> dict:
    rig, ck, train, held = load_setup(args)
    wins = windows_of(held, args.windows)
    rng = np.random.default_rng(args.seed)
    idents = rng.standard_normal((len(wins), rig.n_identity)).astype(np.float32)
    cfg = ProjectionConfig(steps=args.steps)
    times = edit.frame_times(FRAMES, FPS)
    rows: dict[str, list] = {k: [] for k in ("recon", "key", "gap", "noise_v", "noise_w", "extrap", "speed_real")}
    if not ck.latents:
        raise SystemExit(f"checkpoint {ck.folder} has no fitted latents: sampling cannot be measured")
    lo, hi = edit.expression_offset_range(rig, train)
    weight_range = weight_ranges(train)
    sampling = sampling_rows(ck, rig, rng, held, wins, args.samples, lo, hi, weight_range)
    for w, ident in zip(wins, idents):
        truth, z_id, z_perf = inbetween_rows(ck, rig, w, ident, times, cfg, rows)
        rows["speed_real"].append(speed_mm(rig, truth))
        noisy = truth + 1e-3 * rng.standard_normal(truth.shape).astype(np.float32)
        res = project(ck.model, rig, noisy, times, latents=ck.latents, config=cfg)
        rows["noise_v"].append((face_mm(rig, noisy, truth), face_mm(rig, res.vertices, truth)))
        noisy = rig.evaluate(ident, np.clip(w.weights + 0.1 * rng.standard_normal(w.weights.shape), 0, 1))
        res = project(ck.model, rig, noisy, times, latents=ck.latents, config=cfg)
        rows["noise_w"].append((face_mm(rig, noisy, truth), face_mm(rig, res.vertices, truth)))
        rows["extrap"].append(extrapolation_row(ck, rig, z_id, z_perf, ident, lo, hi, weight_range))
        print(f"  window {len(rows['recon'])}/{len(wins)} done", flush=True)
    return summarise(rows, sampling, ck, rig, args, len(wins))


def inbetween_rows(ck, rig, window, ident, times, cfg, rows):
    """Append this window's reconstruction, key-frame and gap rows; return (truth, z_id, z_perf)."""
    truth = rig.evaluate(ident, window.weights)
    z_id = edit.encode_identities(ck.model, ident[None])[0]
    z_perf = edit.encode_performance(ck.model, window.weights, times)
    rows["recon"].append(face_mm(rig, edit.decode(ck.model, z_id, z_perf, times), truth))
    rows["key"].append(masked_case(ck, rig, truth, times, keyframe_mask(FRAMES, 10), cfg))
    rows["gap"].append(masked_case(ck, rig, truth, times, gap_mask(FRAMES, 50, 20), cfg))
    return truth, z_id, z_perf


def run_inbetween_on_training_takes(args) -> dict:
    """The key-frame and gap cases alone, on windows of the *training* takes: what in-betweening gives
    where the model reconstructs well, against the same linear baseline."""
    rig, ck, train, _ = load_setup(args)
    wins = windows_of(train, args.windows)
    idents = np.random.default_rng(args.seed).standard_normal((len(wins), rig.n_identity)).astype(np.float32)
    rows: dict[str, list] = {"recon": [], "key": [], "gap": []}
    for w, ident in zip(wins, idents):
        inbetween_rows(ck, rig, w, ident, edit.frame_times(FRAMES, FPS), ProjectionConfig(steps=args.steps), rows)
        print(f"  {w.source}: reconstruction {rows['recon'][-1]:.3f} mm, key-frames linear / ours / ours+keys "
              f"{' / '.join(f'{x:.3f}' for x in rows['key'][-1])}, gap {' / '.join(f'{x:.3f}' for x in rows['gap'][-1])}",
              flush=True)
    return {"checkpoint": str(ck.folder), "step": ck.step, "rig": rig.name, "takes": "training",
            "windows": len(wins), "frames": FRAMES, "steps": args.steps, "seed": args.seed,
            "reconstruction_mm": float(np.mean(rows["recon"])), **masked_summary(rows)}


WEIGHT_TOLERANCE = 0.05
"""Recovered weights may leave the training takes' per-shape range by this much before they count as
outside it (the fit of the rig's meshes is not exact where shapes overlap)."""


def weight_ranges(takes) -> tuple[np.ndarray, np.ndarray]:
    """Per-shape (min, max) of the blend weights over every frame of ``takes``: (E,) each."""
    w = np.concatenate([t.weights for t in takes])
    return w.min(0), w.max(0)


def weight_excess(weights, weight_range) -> tuple[float, float]:
    """(share of (T, E) ``weights`` outside the per-shape range by more than WEIGHT_TOLERANCE, largest excess)."""
    lo, hi = weight_range
    excess = np.maximum(weights - (hi + WEIGHT_TOLERANCE), 0) + np.maximum((lo - WEIGHT_TOLERANCE) - weights, 0)
    return float((excess > 0).mean()), float(excess.max())


def extrapolation_row(ck, rig, z_id, z_perf, ident, lo, hi, weight_range):
    """4x decode of one window's code: range excess of the vertices overall and per 4 s quarter, and
    of the blend weights recovered from them, beside the same window decoded at its own length (the
    model's error inside its window, for reference)."""
    times = edit.frame_times(FRAMES, FPS)
    _, v4 = edit.extrapolate(ck.model, z_id, z_perf, (FRAMES - 1) / FPS, 4.0, FPS)
    v1 = edit.decode(ck.model, z_id, z_perf, times)
    rest = edit.rest_face(ck.model, z_id, ck.window_s)
    outside, worst = edit.range_excess(rest, v4, lo, hi)
    parts = [v4[q * (FRAMES - 1):(q + 1) * (FRAMES - 1) + 1] for q in range(4)]
    w_out, w_worst = weight_excess(recover_weights(rig, v4, ident)[0], weight_range)
    off = v4 - rest
    return {"outside_fraction": outside, "max_excess_mm": worst,
            "in_window_outside_fraction": edit.range_excess(rest, v1, lo, hi)[0],
            "outside_quarters": [edit.range_excess(rest, q, lo, hi)[0] for q in parts],
            "weights_outside_fraction": w_out, "weights_max_excess": w_worst,
            "in_window_weights_outside_fraction": weight_excess(recover_weights(rig, v1, ident)[0], weight_range)[0],
            "speed_quarters_mm": [speed_mm(rig, q) for q in parts],
            "max_offset_mm": float(np.linalg.norm(off, axis=-1).max() * 1e3)}


def sampling_rows(ck, rig, rng, held, wins, n, lo, hi, weight_range, seconds=10.0, overlap=1.0):
    """Sampled performances of ``seconds`` on one prior identity, made the way datasets make them
    (segments of the training window, each with its own code, cross-faded: ``motion.chain``), and,
    for comparison, from one code decoded past the window (extrapolation)."""
    ident = rng.standard_normal(rig.n_identity).astype(np.float32)
    z_id = edit.encode_identities(ck.model, ident[None])[0]
    rest = edit.rest_face(ck.model, z_id, ck.window_s)
    times = edit.frame_times(int(seconds * FPS) + 1, FPS)
    starts = segment_starts(float(times[-1]), ck.window_s, overlap, FPS)
    z_perf = edit.sample_performance_codes(ck.latents, rng, n * len(starts), 1.0).reshape(n, len(starts), -1)
    real = np.stack([rig.evaluate(ident, w.weights) for w in wins])
    real_w = np.concatenate([t.weights for t in held])
    def pair(x):
        return float(np.mean([face_mm(rig, x[i], x[j]) for i in range(len(x)) for j in range(i + 1, len(x))]))
    names = list(rig.expression_names)
    out = {"samples": n, "seconds": seconds, "n_segments": len(starts), "overlap_s": overlap,
           "real_diversity_mm": pair(real), "real_blinks_per_min": blink_rate(real_w, names, FPS),
           "real_jaw_open_range": jaw_range(real_w, names),
           "real_weights_outside_fraction": weight_excess(real_w, weight_range)[0]}
    made = {"segments": np.stack([decode_segments(ck.model, z_id, z, times, starts, ck.window_s, overlap)
                                  for z in z_perf]),
            "one_code": edit.decode_many(ck.model, z_id[None], z_perf[:, 0], times)}  # (n, T, V, 3) each
    for name, verts in made.items():
        recovered, how = zip(*[recover_weights(rig, v, ident) for v in verts])
        all_w = np.concatenate(recovered)
        outside, worst = edit.range_excess(rest, verts, lo, hi)
        out[name] = {"diversity_mm": pair(verts[:, :FRAMES]), "speed_mm": float(np.mean([speed_mm(rig, v) for v in verts])),
                     "blinks_per_min": blink_rate(all_w, names, FPS), "jaw_open_range": jaw_range(all_w, names),
                     "outside_fraction": outside, "max_excess_mm": worst, "weights_recovered_with": how[0],
                     "weights_outside_fraction": weight_excess(all_w, weight_range)[0]}
    return out


def masked_summary(rows) -> dict:
    """Key-frame and gap figures (mean linear / ours / ours+keys errors and their ratios)."""
    out = {}
    for name, key in (("keyframes_every_10", "key"), ("gap_20_frames", "gap")):
        r = np.array(rows[key])
        out[name] = {"linear_mm": float(r[:, 0].mean()), "ours_mm": float(r[:, 1].mean()),
                     "ours_exact_keys_mm": float(r[:, 2].mean()), "ratio": float(r[:, 1].mean() / r[:, 0].mean()),
                     "ratio_exact_keys": float(r[:, 2].mean() / r[:, 0].mean()), "goal_ratio": 0.7}
    return out


def summarise(rows, sampling, ck, rig, args, n_windows) -> dict:
    nv, nw = np.array(rows["noise_v"]), np.array(rows["noise_w"])
    ex = rows["extrap"]
    real_speed = float(np.mean(rows["speed_real"]))
    ex_speed = float(np.mean([np.mean(r["speed_quarters_mm"]) for r in ex]))
    return {
        "checkpoint": str(ck.folder), "step": ck.step, "rig": rig.name, "rig_fingerprint": rig.fingerprint(),
        "windows": n_windows, "frames": FRAMES, "steps": args.steps, "seed": args.seed,
        "reconstruction_mm": float(np.mean(rows["recon"])), **masked_summary(rows),
        "denoise_vertices_1mm": {"before_mm": float(nv[:, 0].mean()), "after_mm": float(nv[:, 1].mean()),
                                 "ratio": float(nv[:, 1].mean() / nv[:, 0].mean())},
        "denoise_weights_0.1": {"before_mm": float(nw[:, 0].mean()), "after_mm": float(nw[:, 1].mean()),
                                "ratio": float(nw[:, 1].mean() / nw[:, 0].mean())},
        "extrapolate_4x": {"outside_fraction": float(np.mean([r["outside_fraction"] for r in ex])),
                           "max_excess_mm": float(max(r["max_excess_mm"] for r in ex)),
                           "max_offset_mm": float(max(r["max_offset_mm"] for r in ex)),
                           "in_window_outside_fraction": float(np.mean([r["in_window_outside_fraction"] for r in ex])),
                           "outside_quarters": np.mean([r["outside_quarters"] for r in ex], 0).tolist(),
                           **{k: float(np.mean([r[k] for r in ex])) for k in
                              ("weights_outside_fraction", "in_window_weights_outside_fraction")},
                           "weights_max_excess": float(max(r["weights_max_excess"] for r in ex)),
                           "weight_tolerance": WEIGHT_TOLERANCE,
                           "speed_mm": ex_speed, "real_speed_mm": real_speed, "speed_ratio": ex_speed / real_speed,
                           "speed_quarters_mm": np.mean([r["speed_quarters_mm"] for r in ex], 0).tolist()},
        "sampling": sampling,
    }


def print_masked(res: dict) -> None:
    print(f"  reconstruction (encode true weights, decode)      {res['reconstruction_mm']:.3f} mm")
    for name in ("keyframes_every_10", "gap_20_frames"):
        r = res[name]
        print(f"  {name:<22} linear {r['linear_mm']:.3f}  ours {r['ours_mm']:.3f} (x{r['ratio']:.2f})  "
              f"ours+keys {r['ours_exact_keys_mm']:.3f} (x{r['ratio_exact_keys']:.2f}) mm")


def print_table(res: dict) -> None:
    print(f"checkpoint {res['checkpoint']} (step {res['step']}, rig {res['rig']} {res['rig_fingerprint']}), "
          f"{res['windows']} held-out windows x {res['frames']} frames, {res['steps']} projection steps")
    print_masked(res)
    for name in ("denoise_vertices_1mm", "denoise_weights_0.1"):
        r = res[name]
        print(f"  {name:<22} before {r['before_mm']:.3f}  after {r['after_mm']:.3f} mm (x{r['ratio']:.2f})")
    e = res["extrapolate_4x"]
    print(f"  extrapolate 4x          outside range {100 * e['outside_fraction']:.3f} % (max excess "
          f"{e['max_excess_mm']:.2f} mm), speed {e['speed_mm']:.3f} vs real {e['real_speed_mm']:.3f} mm/frame "
          f"(x{e['speed_ratio']:.2f}), quarters {[round(q, 3) for q in e['speed_quarters_mm']]}")
    print(f"                          outside range per 4 s quarter "
          f"{' / '.join(f'{100 * q:.3f}' for q in e['outside_quarters'])} %, the window at its own length "
          f"{100 * e['in_window_outside_fraction']:.3f} %")
    print(f"                          recovered weights outside the training range by > {e['weight_tolerance']} "
          f"{100 * e['weights_outside_fraction']:.3f} % (max {e['weights_max_excess']:.3f}), the window at its own "
          f"length {100 * e['in_window_weights_outside_fraction']:.3f} %")
    s = res["sampling"]
    print(f"  sampling ({s['samples']} x {s['seconds']:.0f} s; real: diversity {s['real_diversity_mm']:.3f} mm, "
          f"blinks {s['real_blinks_per_min']:.1f}/min, jawOpen range {s['real_jaw_open_range']:.3f}, weights outside "
          f"the training range {100 * s['real_weights_outside_fraction']:.2f} %)")
    for name, label in (("segments", f"{s['n_segments']} cross-faded segments"), ("one_code", "one code, extrapolated")):
        r = s[name]
        print(f"    {label:<28} diversity {r['diversity_mm']:.3f} mm, blinks {r['blinks_per_min']:.1f}/min, "
              f"jawOpen range {r['jaw_open_range']:.3f}, speed {r['speed_mm']:.3f} mm/frame, outside range "
              f"{100 * r['outside_fraction']:.2f} % (max {r['max_excess_mm']:.1f} mm), weights outside "
              f"{100 * r['weights_outside_fraction']:.2f} %")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--checkpoint", default="builtin", help="'builtin' (shipped) or a run folder")
    p.add_argument("--rig", default="builtin", help="the checkpoint's rig")
    p.add_argument("--performances", default=str(REPO.parent / "shared" / "performances"))
    p.add_argument("--windows", type=int, default=2, help="windows per held-out take")
    p.add_argument("--steps", type=int, default=150, help="projection steps")
    p.add_argument("--samples", type=int, default=8, help="sampled sequences")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", default=str(REPO / "benchmarks" / "motion" / "motion_applications.json"))
    p.add_argument("--training-takes", action="store_true",
                   help="only reconstruction, key-frames and gaps, on windows of the training takes (--windows per take)")
    args = p.parse_args()
    started = time.perf_counter()
    res = run_inbetween_on_training_takes(args) if args.training_takes else run(args)
    res["seconds"] = time.perf_counter() - started
    (print_masked if args.training_takes else print_table)(res)
    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {args.out} ({res['seconds']:.0f} s)")


if __name__ == "__main__":
    main()
