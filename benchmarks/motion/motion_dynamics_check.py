"""The weight layer's dynamics on many sampled sequences, quickly (issue 25): ``motion_realism.py`` at
``--n 6`` classifies 6 generated windows (one window moves the balanced accuracy by ~8 points); this
decodes ``--n`` 4 s sampled sequences per seed once, runs ``run.weight_layer`` (dynamics filter and
box QP) on their least-squares weights, and compares the layer's weights with the real windows:
channels outside 1.5x (velocity std, acceleration std, high-band share), logistic regression on all
276 features and on the pose features alone (5-fold grouped CV, balanced accuracy).

    python benchmarks/motion/motion_dynamics_check.py [--n 30] [--seeds 0,1] [--layer on|off]

Needs scikit-learn: run it with the benchmark venv's python (see ``motion_realism.py``). The weights
are read off the layer directly (no mesh fit: the layer's meshes fit back to them), so the figures sit
slightly apart from ``motion_realism.py``'s; compare rows of this script with each other (e.g. a
checkout of the commit before against this one, same ``--n``/``--seeds``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(HERE))

import realism_classify as rc  # noqa: E402
import realism_features as rf  # noqa: E402

from augment.motion.training.checkpoint import load_checkpoint, resolve_checkpoint  # noqa: E402
from augment.perf.livelink import load_shared_takes  # noqa: E402
from augment.recipe.schema import Recipe  # noqa: E402
from augment.rig.resolve import resolve_rig  # noqa: E402
from augment.run import weight_layer as wl  # noqa: E402
from augment.run.decode import decode_plan  # noqa: E402
from augment.run.plan import plan_sequence  # noqa: E402


def layer_weights(rig, ck, takes, n: int, seed: int, layer: bool) -> list[np.ndarray]:
    """(120, E) weights of ``n`` sampled sequences (blinks on) after the weight layer (or as decoded)."""
    recipe = Recipe.model_validate({
        "name": "check", "seed": seed, "rig": rig.name, "identity": {"source": "prior"},
        "performance": {"source": "sample", "takes": ["shared"], "bounded": False, "dynamics": False},
        "timing": {"duration_s": 4.0, "fps": rf.FPS}})
    dyn, out = wl.dynamics_filter(rig), []
    for i in range(n):
        plan = plan_sequence(recipe, i, rig, takes, ck.latents, ck.window_s)
        verts, rest = decode_plan(plan, rig, ck).vertices, rig.evaluate(plan.identity_weights, None)
        if layer:
            out.append(wl.apply_weight_layer(rig, verts, rest, True, dyn, plan.fps).weights)
        else:
            out.append(wl.solve_normal(wl.normal_matrix(rig), wl.projections(rig, verts, rest)))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default="ict")
    ap.add_argument("--performances", default=str(REPO.parent / "shared" / "performances"))
    ap.add_argument("--n", type=int, default=30)
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--layer", choices=["on", "off"], default="on")
    args = ap.parse_args()
    torch.set_num_threads(1)
    rig = resolve_rig(args.rig)
    ck = load_checkpoint(resolve_checkpoint(rig.name), rig)
    names = list(rig.expression_names)
    takes = load_shared_takes(Path(args.performances), rig, rf.FPS)
    real, group = [], []
    for k, t in enumerate(takes):
        for s in range(0, t.n_frames - 120 + 1, 60):
            real.append(np.clip(t.weights[s:s + 120], 0.0, 1.0).astype(np.float64))
            group.append(k)
    xr = np.stack([rf.window_features(w, names) for w in real])
    pose = np.array([n.startswith(("mean:", "std:")) for n in rf.feature_names(names)])
    for seed in (int(s) for s in args.seeds.split(",")):
        gen = layer_weights(rig, ck, takes, args.n, seed, args.layer == "on")
        x = np.concatenate([xr, np.stack([rf.window_features(w, names) for w in gen])])
        y = np.r_[np.zeros(len(xr), int), np.ones(len(gen), int)]
        g = np.r_[group, 1000 + np.arange(len(gen))]
        logistic = rc.cross_validated(x, y, g, rc.models()["logistic"])
        pose_only = rc.cross_validated(x[:, pose], y, g, rc.models()["logistic"])
        d = rf.dynamics_ratios(gen, real, names)
        print(f"seed {seed}, {len(gen)} sequences, layer {args.layer}: outside 1.5x vel {d['vel_std']['outside_1_5x']}"
              f" acc {d['acc_std']['outside_1_5x']} high {d['high_share']['outside_1_5x']}; logistic {logistic:.3f}"
              f", pose-only {pose_only:.3f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
