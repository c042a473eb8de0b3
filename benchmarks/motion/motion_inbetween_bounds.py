"""How far below linear interpolation can key-frame in-betweening and gap filling go on the real takes?
Baselines that use the same observations as ``motion_applications.py`` (issue 4's goal: ours ≤ 0.7 × linear).
Prints a table and writes JSON.

    python benchmarks/motion/motion_inbetween_bounds.py [--rig builtin] [--out benchmarks/motion/motion_inbetween_bounds.json]

Same windows, identities and error as ``motion_applications.py`` (121-frame windows of the held-out takes,
face region, unobserved frames, mm), and the same windows of the training takes for comparison:
- linear: per-vertex linear interpolation of the observed frames (the goal's reference);
- natural cubic spline, PCHIP and Akima interpolation of the same frames, per vertex coordinate;
- learned: the best linear predictor of the unobserved weights from four observed frames around them
  (key-frames: the keys at a-10, a, a+10, a+20 for frames a+1..a+9; the gap: frames 48, 49, 70, 71),
  fitted by ridge regression on every such stretch of the training takes and applied to the held-out
  ones (the smallest of three ridge weights' errors is reported, which favours this baseline);
- diagnostics: linear interpolation with the true eyeBlink_L/R weights put back (how much of linear's
  error is blinks that no key shows), and the true weights low-passed with a Gaussian of σ = 1 frame (an
  oracle that sees every frame: how much of the in-between motion is capture jitter rather than motion).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.interpolate import Akima1DInterpolator, CubicSpline, PchipInterpolator
from scipy.ndimage import gaussian_filter1d

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks" / "motion"))

from motion_applications import FPS, FRAMES, HELD_OUT, face_mm, windows_of  # noqa: E402

from augment.motion.apps import edit  # noqa: E402
from augment.motion.apps.edit_project import gap_mask, keyframe_mask, linear_fill  # noqa: E402
from augment.io.paths import atomic_path  # noqa: E402
from augment.perf.livelink import load_shared_takes  # noqa: E402
from augment.perf.performance import split_by_take  # noqa: E402
from augment.rig.resolve import resolve_rig  # noqa: E402

RIDGE = (1e-6, 1e-4, 1e-2)  # ridge weight per training sample
SPLINES = {"natural_cubic": lambda t, y: CubicSpline(t, y, axis=0, bc_type="natural"),
           "pchip": lambda t, y: PchipInterpolator(t, y, axis=0),
           "akima": lambda t, y: Akima1DInterpolator(t, y, axis=0)}


def stretch(case: str) -> tuple[np.ndarray, np.ndarray]:
    """(context frame offsets (4,), predicted offsets (P,)) relative to a stretch start. Key-frames: the
    nine frames between two keys are predicted together by one predictor."""
    if case == "keyframes_every_10":
        return np.array([-10, 0, 10, 20]), np.arange(1, 10)
    return np.array([-2, -1, 20, 21]), np.arange(0, 20)


def stretch_starts(case: str, n_frames: int) -> list[int]:
    """Starts of the stretches inside one 121-frame window that have all four context frames."""
    if case == "keyframes_every_10":
        return list(range(10, n_frames - 20, 10))
    return [50]


def fit_predictor(takes, case: str, ridge: float) -> np.ndarray:
    """((4·E + 1), P·E) ridge regression from the context frames' weights to the predicted frames'."""
    ctx, pred = stretch(case)
    xs, ys = [], []
    for take in takes:
        w = take.weights
        for s in range(-ctx.min(), len(w) - max(ctx.max(), pred.max()), 2):
            xs.append(np.append(w[s + ctx].ravel(), 1.0))
            ys.append(w[s + pred].ravel())
    x, y = np.asarray(xs, np.float64), np.asarray(ys, np.float64)
    return np.linalg.solve(x.T @ x + ridge * len(x) * np.eye(x.shape[1]), x.T @ y)


def learned_fill(weights: np.ndarray, lin_w: np.ndarray, case: str, coef: np.ndarray) -> np.ndarray:
    """(T, E) linear-interpolated weights with every full stretch replaced by the predictor's output."""
    ctx, pred = stretch(case)
    out = lin_w.copy()
    for a in stretch_starts(case, len(weights)):
        y = np.append(weights[a + ctx].ravel(), 1.0) @ coef
        out[a + pred] = np.clip(y.reshape(len(pred), -1), 0.0, 1.0)
    return out


def evaluate(rig, wins, idents, train, case: str, mask: np.ndarray) -> dict:
    times = edit.frame_times(FRAMES, FPS)
    obs = np.flatnonzero(mask)
    names = list(rig.expression_names)
    blink = [names.index("eyeBlink_L"), names.index("eyeBlink_R")]
    coefs = {r: fit_predictor(train, case, r) for r in RIDGE}
    rows: dict[str, list[float]] = {}
    def add(k, v):
        rows.setdefault(k, []).append(v)
    for w, ident in zip(wins, idents):
        truth = rig.evaluate(ident, w.weights)  # (T, V, 3)
        unseen = ~mask
        add("linear", face_mm(rig, linear_fill(truth, times, mask), truth, unseen))
        flat = truth[obs].reshape(len(obs), -1)
        for name, make in SPLINES.items():
            add(name, face_mm(rig, make(times[obs], flat)(times).reshape(truth.shape), truth, unseen))
        lin_w = linear_fill(w.weights, times, mask)
        for r, coef in coefs.items():
            add(f"learned_ridge_{r:g}", face_mm(rig, rig.evaluate(ident, learned_fill(w.weights, lin_w, case, coef)),
                                                truth, unseen))
        oracle = lin_w.copy()
        oracle[:, blink] = w.weights[:, blink]
        add("linear_true_blinks", face_mm(rig, rig.evaluate(ident, oracle), truth, unseen))
        low = gaussian_filter1d(w.weights, 1.0, axis=0, mode="nearest")
        add("truth_lowpass_1_frame", face_mm(rig, rig.evaluate(ident, low), truth, unseen))
    mean = {k: float(np.mean(v)) for k, v in rows.items()}
    learned = min((k for k in mean if k.startswith("learned")), key=mean.get)
    mean["learned_best"] = mean[learned]
    return {"mm": mean, "ratio_to_linear": {k: v / mean["linear"] for k, v in mean.items()},
            "learned_best_is": learned}


def run(args) -> dict:
    rig = resolve_rig(args.rig)
    train, held = split_by_take(load_shared_takes(Path(args.performances), rig, FPS), HELD_OUT)
    out = {"rig": rig.name, "rig_fingerprint": rig.fingerprint(), "frames": FRAMES, "seed": args.seed, "goal_ratio": 0.7}
    cases = {"keyframes_every_10": keyframe_mask(FRAMES, 10), "gap_20_frames": gap_mask(FRAMES, 50, 20)}
    for split, takes in (("held_out", held), ("training", train)):
        wins = windows_of(takes, args.windows)
        # the identities motion_applications.py draws first from the same seed
        idents = np.random.default_rng(args.seed).standard_normal((len(wins), rig.n_identity)).astype(np.float32)
        out[split] = {"windows": len(wins),
                      **{case: evaluate(rig, wins, idents, train, case, mask) for case, mask in cases.items()}}
    return out


def print_table(res: dict) -> None:
    print(f"rig {res['rig']} {res['rig_fingerprint']}: face mm on unobserved frames (ratio to linear)")
    for split in ("held_out", "training"):
        for case in ("keyframes_every_10", "gap_20_frames"):
            r = res[split][case]
            cells = "  ".join(f"{k} {v:.3f} (x{r['ratio_to_linear'][k]:.2f})" for k, v in r["mm"].items()
                              if not k.startswith("learned_ridge"))
            print(f"  {split:<8} {case:<19} {cells}  [{r['learned_best_is']}]")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rig", default="builtin")
    p.add_argument("--performances", default=str(REPO.parent / "shared" / "performances"))
    p.add_argument("--windows", type=int, default=2, help="windows per take, as in motion_applications.py")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(REPO / "benchmarks" / "motion" / "motion_inbetween_bounds.json"))
    args = p.parse_args()
    started = time.perf_counter()
    res = run(args)
    res["seconds"] = time.perf_counter() - started
    print_table(res)
    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {args.out} ({res['seconds']:.0f} s)")


if __name__ == "__main__":
    main()
