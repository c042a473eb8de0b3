"""Make ``augment/assets/motion_dynamics.json`` from the shared Live Link takes (MIT-licensed).

    python scripts/fit_motion_dynamics.py [--performances ../shared/performances] [--out FILE]

Every take under ``--performances`` is imported onto the built-in head's ARKit names at 30 fps and
clipped to [0, 1]. Per channel: the root-mean-square of each band of ``sampling.dynamics.split_bands``
(the mean over all 4 s windows, every 2 s, of each band's mean square within the window, then the
root: what the filter matches a generated sequence to), and the root-mean-square velocity and
acceleration over all frames (informative); rounded to 1e-5. Nothing else of the takes is kept.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from augment.io.paths import atomic_path  # noqa: E402
from augment.perf.livelink import load_shared_takes  # noqa: E402
from augment.rig.resolve import resolve_rig  # noqa: E402
from augment.sampling.dynamics import BANDS_S, DYNAMICS_FORMAT, STATISTICS_FILE, split_bands  # noqa: E402

FPS = 30.0
WINDOW, STRIDE = 120, 60
"""Frames of a statistics window (4 s) and between window starts."""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--performances", default=str(REPO.parent / "shared" / "performances"))
    ap.add_argument("--out", default=str(STATISTICS_FILE))
    args = ap.parse_args()
    rig = resolve_rig("builtin")
    vel, acc, power, sources = [], [], [], []
    for take in load_shared_takes(Path(args.performances), rig, FPS):
        w = np.clip(take.weights.astype(np.float64), 0.0, 1.0)
        vel.append(np.diff(w, axis=0) * FPS)
        acc.append(np.diff(w, 2, axis=0) * FPS ** 2)
        for s in range(0, len(w) - WINDOW + 1, STRIDE):
            power.append([np.mean(b * b, axis=0) for b in split_bands(w[s:s + WINDOW], FPS)[0]])
        sources.append(take.source)
    b_rms = np.sqrt(np.mean(np.asarray(power), axis=0))  # (B, E)
    v_rms = np.sqrt(np.mean(np.concatenate(vel) ** 2, axis=0))
    a_rms = np.sqrt(np.mean(np.concatenate(acc) ** 2, axis=0))
    names = rig.expression_names
    data = {"format": DYNAMICS_FORMAT, "made_by": "scripts/fit_motion_dynamics.py", "fps": FPS, "sources": sources,
            "frames": int(sum(len(v) + 1 for v in vel)), "windows": len(power), "window_frames": WINDOW,
            "bands_s": list(BANDS_S),
            "band_rms": {n: [round(float(x), 5) for x in b_rms[:, i]] for i, n in enumerate(names)},
            "velocity_rms": {n: round(float(x), 5) for n, x in zip(names, v_rms)},
            "acceleration_rms": {n: round(float(x), 5) for n, x in zip(names, a_rms)}}
    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(json.dumps(data, indent=1) + "\n")
    print(f"{len(sources)} takes, {data['frames']} frames, {len(power)} windows -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
