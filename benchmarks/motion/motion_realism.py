"""Does generated motion pass for real? A real-vs-generated classifier on 4 s windows of blend weights
(issue 25), with blink statistics, per-channel dynamics and range excess. Prints and writes JSON.

    python benchmarks/motion/motion_realism.py [--rig ict] [--checkpoint ict] [--n 16] [--blinks on|off]
        [--bounded on|off] [--dynamics on|off]
        [--modes sample,interpolate,keyframes,retimed,extrapolated] [--venv ~/.cache/augment-bench/sklearn-venv]

Real windows: every shared Live Link take at 30 fps, 120 frames every 60, weights clipped to [0, 1]
(what ``perf.fit.fit_weights`` returns for the rig's own meshes of them; checked on two windows).
Generated windows, each sequence on its own prior identity, meshes fitted back to weights with
``perf.fit.fit_weights`` (bounded, for the features) and without bounds (for the range excess):
- sample / interpolate / keyframes: planned and decoded by the dataset pipeline itself
  (``run.plan.plan_sequence``, ``run.decode.decode_plan``: portable inference, ``performance.blinks``
  as ``--blinks``), 4 s at 30 fps, key-frames every 10th frame with 150 projection steps;
- chained: 8 s sampled sequences (two codes cross-faded), cut into two windows;
- retimed: a sampled code decoded at speed 0.5-1 (``edit.retime``), the first 4 s;
- extrapolated: a sampled code decoded for 4x its window (``edit.extrapolate``), seconds 4-16 as three
  windows. Both get the same blink and weight layers as the pipeline (``--blinks``, ``--bounded``,
  ``--dynamics``: ``run.weight_layer``); each mode reports the layer's mean mesh change in mm.
Features (``realism_features``), classifier in the benchmark venv (``realism_classify``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(HERE))

import realism_features as rf  # noqa: E402

from augment.io.paths import atomic_path  # noqa: E402
from augment.motion.apps import edit  # noqa: E402
from augment.motion.training.checkpoint import load_checkpoint, resolve_checkpoint  # noqa: E402
from augment.perf.fit import fit_weights  # noqa: E402
from augment.perf.livelink import load_shared_takes  # noqa: E402
from augment.recipe.schema import Recipe  # noqa: E402
from augment.rig.resolve import resolve_rig  # noqa: E402
from augment.run.blink_layer import apply_blinks  # noqa: E402
from augment.run.decode import decode_plan  # noqa: E402
from augment.run.weight_layer import apply_weight_layer, dynamics_filter  # noqa: E402
from augment.run.plan import plan_sequence  # noqa: E402
from augment.sampling.blinks import load_blink_statistics, sample_blinks  # noqa: E402

FRAMES, STRIDE, FPS = 120, 60, rf.FPS
HELD_OUT = ("facial", "MySlate_3_Jason_Millers_iPhone")
PIPELINE_MODES = {"sample": ("sample", 4.0), "interpolate": ("interpolate", 4.0), "keyframes": ("keyframes", 4.0),
                  "chained": ("sample", 8.0)}
DEFAULT_VENV = Path.home() / ".cache" / "augment-bench" / "sklearn-venv"


def fitted(rig, verts, ident) -> tuple[np.ndarray, np.ndarray]:
    """(bounded, unbounded) weights (T, E) fitted to (T, V, 3) meshes of identity ``ident``."""
    return (fit_weights(rig, verts, identity=ident)[0],
            fit_weights(rig, verts, identity=ident, bounds=(-10.0, 10.0))[0])


def real_windows(rig, takes):
    """(windows, take index per window, held-out flag per window)."""
    wins, group, held = [], [], []
    for k, t in enumerate(takes):
        for s in range(0, t.n_frames - FRAMES + 1, STRIDE):
            wins.append(np.clip(t.weights[s:s + FRAMES], 0.0, 1.0))
            group.append(k)
            held.append(any(t.source.endswith(h) for h in HELD_OUT))
    ident = np.zeros(rig.n_identity, np.float32)
    check = max(float(np.abs(fitted(rig, rig.evaluate(ident, w), ident)[0] - w).max()) for w in wins[:2])
    return wins, np.asarray(group), np.asarray(held), check


def pipeline_mode(mode, rig, ck, takes, n, layers, seed):
    """Windows of ``n`` sequences planned and decoded as a dataset run makes them, and the weight
    layer's mean mesh change (mm) per sequence."""
    source, duration = PIPELINE_MODES[mode]
    recipe = Recipe.model_validate({
        "name": "realism", "seed": seed, "rig": rig.name, "identity": {"source": "prior"},
        "performance": {"source": source, "takes": ["shared"], **layers},
        "timing": {"duration_s": duration, "fps": FPS}})
    out, change = [], []
    for i in range(n):
        plan = plan_sequence(recipe, i, rig, takes, ck.latents, ck.window_s)
        seq = decode_plan(plan, rig, ck)
        change.append(seq.weight_layer["change_mm_mean"] if seq.weight_layer else 0.0)
        for s in range(0, plan.n_frames - FRAMES + 1, FRAMES):
            out.append((i, *fitted(rig, seq.vertices[s:s + FRAMES], plan.identity_weights)))
    return out, change


def model_mode(mode, rig, ck, n, layers, seed):
    """Windows of ``n`` retimed or extrapolated sampled codes (torch model), blinks as the pipeline's."""
    rng = np.random.default_rng([seed, 1 if mode == "retimed" else 2])
    stats = load_blink_statistics()
    dyn = dynamics_filter(rig) if layers["dynamics"] else None
    out, change = [], []
    for i in range(n):
        ident = rng.standard_normal(rig.n_identity).astype(np.float32)
        z_id = edit.encode_identities(ck.model, ident[None])[0]
        z_perf = edit.sample_performance_codes(ck.latents, rng, 1, 1.0)[0]
        if mode == "retimed":
            speed = float(rng.uniform(0.5, 1.0))
            times, _, verts = edit.retime(ck.model, z_id, z_perf, ck.window_s * speed, FPS, speed=speed)
            cuts = [0]
        else:
            times, verts = edit.extrapolate(ck.model, z_id, z_perf, ck.window_s, 4.0, FPS)
            cuts = [int(ck.window_s * FPS) + k * FRAMES for k in range(3)]
        rest = rig.evaluate(ident, None)
        if layers["blinks"]:
            verts = apply_blinks(rig, verts, rest, times, sample_blinks(stats, rng, times))
        if layers["bounded"] or dyn is not None:
            result = apply_weight_layer(rig, verts, rest, layers["bounded"], dyn, FPS)
            verts = result.vertices
            change.append(float(result.change_mm.mean()))
        for s in cuts:
            out.append((i, *fitted(rig, verts[s:s + FRAMES], ident)))
    return out, change


def classify(features: dict, venv: Path) -> dict:
    """Run ``realism_classify.py`` in ``venv`` (or this interpreter when it has scikit-learn)."""
    try:
        import sklearn  # noqa: F401
        python = sys.executable
    except ImportError:
        python = str(venv / "bin" / "python")
        if not Path(python).exists():
            raise SystemExit(f"no scikit-learn here and no venv at {venv}: python3 -m venv --system-site-packages "
                             f"{venv} && {venv}/bin/pip install scikit-learn") from None
    with tempfile.TemporaryDirectory() as tmp:
        np.savez(Path(tmp) / "f.npz", **features)
        subprocess.run([python, str(HERE / "realism_classify.py"), str(Path(tmp) / "f.npz"), str(Path(tmp) / "o.json")],
                       check=True, env={**os.environ, "OMP_NUM_THREADS": "2"})
        return json.loads((Path(tmp) / "o.json").read_text())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default="ict")
    ap.add_argument("--checkpoint", default=None, help="default: the rig's shipped model")
    ap.add_argument("--performances", default=str(REPO.parent / "shared" / "performances"))
    ap.add_argument("--n", type=int, default=16, help="sequences per mode (key-frames and chained: half)")
    ap.add_argument("--modes", default="sample,interpolate,keyframes,chained,retimed,extrapolated")
    ap.add_argument("--blinks", choices=["on", "off"], default="on")
    ap.add_argument("--bounded", choices=["on", "off"], default="on")
    ap.add_argument("--dynamics", choices=["on", "off"], default="on")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--venv", default=str(DEFAULT_VENV))
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.time()
    rig = resolve_rig(args.rig)
    ck = load_checkpoint(resolve_checkpoint(args.checkpoint or rig.name), rig)
    names = list(rig.expression_names)
    takes = load_shared_takes(Path(args.performances), rig, FPS)
    real, group, held, check = real_windows(rig, takes)
    layers = {k: getattr(args, k) == "on" for k in ("blinks", "bounded", "dynamics")}
    gen: dict[str, list] = {}
    change: dict[str, list] = {}
    for mode in args.modes.split(","):
        n = max(2, args.n // 2) if mode in ("keyframes", "chained") else args.n
        gen[mode], change[mode] = (pipeline_mode(mode, rig, ck, takes, n, layers, args.seed) if mode in PIPELINE_MODES
                                   else model_mode(mode, rig, ck, n, layers, args.seed))
        print(f"  {mode}: {len(gen[mode])} windows ({time.time() - t0:.0f} s)", flush=True)
    rows = [(rf.window_features(w, names), "real", int(g), bool(h)) for w, g, h in zip(real, group, held)]
    for k, (mode, items) in enumerate(gen.items()):
        rows += [(rf.window_features(b, names), mode, 1000 * (k + 1) + i, False) for i, b, _ in items]
    features = {"X": np.stack([r[0] for r in rows]), "task": np.array([r[1] for r in rows]),
                "group": np.array([r[2] for r in rows]), "calibration": np.array([r[3] for r in rows]),
                "names": np.array(rf.feature_names(names))}
    result = {"rig": rig.name, "checkpoint": str(ck.folder), "blinks": args.blinks, "bounded": args.bounded,
              "dynamics": args.dynamics, "seed": args.seed,
              "real_windows": len(real), "real_fit_check_max_abs": check,
              "classifier": classify(features, Path(args.venv)),
              "blinks_real": rf.blink_summary(real, names), "modes": {}}
    for mode, items in gen.items():
        result["modes"][mode] = {"windows": len(items), "blinks": rf.blink_summary([b for _, b, _ in items], names),
                                 "dynamics": rf.dynamics_ratios([b for _, b, _ in items], real, names),
                                 "range": rf.range_summary([u for _, _, u in items]),
                                 "layer_change_mm_mean": float(np.mean(change[mode])) if change[mode] else 0.0}
    result["seconds"] = time.time() - t0
    report(result)
    out = Path(args.json or HERE / f"motion_realism_{rig.name}_blinks_{args.blinks}_bounded_{args.bounded}"
                                   f"_dynamics_{args.dynamics}.json")
    with atomic_path(out) as tmp:
        tmp.write_text(json.dumps(result, indent=1) + "\n")
    return 0


def report(r: dict) -> None:
    br = r["blinks_real"]
    print(f"{r['checkpoint']} on {r['rig']}, blinks {r['blinks']}, bounded {r['bounded']}, dynamics {r['dynamics']}: "
          f"{r['real_windows']} real windows, "
          f"{r['seconds']:.0f} s")
    print(f"  real: {br['blinks_per_min']:.1f} blinks/min, peak {br['peak_quartiles']}, closing {br['closing_s_quartiles']}"
          f" s, opening {br['opening_s_quartiles']} s")
    for mode, m in r["modes"].items():
        b, d, g = m["blinks"], m["dynamics"], m["range"]
        print(f"  {mode:<12} {b['blinks_per_min']:5.1f} blinks/min, peak {b['peak_quartiles']}, closing "
              f"{b['closing_s_quartiles']}, opening {b['opening_s_quartiles']}; channels outside 1.5x: vel "
              f"{d['vel_std']['outside_1_5x']}, acc {d['acc_std']['outside_1_5x']}, high {d['high_share']['outside_1_5x']}"
              f"; in [-0.02, 1.02] {100 * g['inside_m0_02_1_02']:.2f} % (min {g['min']:.2f}, max {g['max']:.2f})"
              f"; layer moved {m['layer_change_mm_mean']:.3f} mm")


if __name__ == "__main__":
    sys.exit(main())
