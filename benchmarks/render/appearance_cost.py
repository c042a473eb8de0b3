"""Cost of the scene layer's appearance draw, side by side in one run: seconds for ``head_appearance``
(vertex colours, skin maps with painted hair, iris map) and the body with its fabric, per rig and skin
texel count, on this tree and, with ``--before TREE``, on another source tree (e.g. ``git worktree add
/tmp/before <commit>``). Rounds alternate between the trees, each draw in a fresh child process, so
both see the same machine load; the ratio is of the medians.

    PYTHONPATH=. python3 benchmarks/render/appearance_cost.py [--before /tmp/before] [--rigs builtin ict] \
        [--texels 512 1024] [--rounds 3]

Needs ``AUGMENT_ICT_PATH`` for the ICT rig. Writes benchmarks/render/appearance_cost.json.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
CHILD = """
import sys, time, numpy as np
from augment.rig.resolve import resolve_rig
from augment.scene.assets.appearance import head_appearance
from augment.scene.assets.body import body_attachments
from augment.scene.assets.garments import BodyRanges
from augment.scene.model import Material
from augment.scene.randomize import SceneRanges, sample_hair_style, sample_material
rig = resolve_rig(sys.argv[1])
texels = int(sys.argv[2])
mat = sample_material(Material(), np.random.default_rng(9))
hair = next(h for h in (sample_hair_style(np.random.default_rng([s, 7]), SceneRanges().hair) for s in range(99)) if h)
t0 = time.perf_counter()
head_appearance(rig, rig.canonical, mat, np.random.default_rng(3), skin_texels=texels, hair=hair)
t1 = time.perf_counter()
body_attachments(rig, rig.canonical, mat, BodyRanges(), np.random.default_rng(4))
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def draw(tree: Path, rig: str, texels: int) -> tuple[float, float]:
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", CHILD, rig, str(texels)], env=env, cwd=tree, check=True,
                         capture_output=True, text=True)
    head, body = (float(v) for v in out.stdout.split()[-2:])
    return head, body


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", type=Path, help="another source tree, measured in alternation with this one")
    ap.add_argument("--rigs", nargs="+", default=["builtin", "ict"])
    ap.add_argument("--texels", nargs="+", type=int, default=[512, 1024])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=HERE / "appearance_cost.json")
    args = ap.parse_args()
    trees = {"this": REPO} | ({"before": args.before.resolve()} if args.before else {})
    rows = []
    for rig in args.rigs:
        for texels in args.texels:
            times: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
            for _ in range(args.rounds):
                for name, tree in trees.items():
                    times[name].append(draw(tree, rig, texels))
            row = {"rig": rig, "texels": texels}
            for name, ts in times.items():
                row[f"{name}_head_s"] = statistics.median(t[0] for t in ts)
                row[f"{name}_body_s"] = statistics.median(t[1] for t in ts)
            if "before" in trees:
                row["head_ratio"] = row["this_head_s"] / row["before_head_s"]
                row["body_ratio"] = row["this_body_s"] / row["before_body_s"]
            rows.append(row)
            print(json.dumps(row))
    args.out.write_text(json.dumps({"rounds": args.rounds, "before": str(args.before) if args.before else None,
                                    "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
