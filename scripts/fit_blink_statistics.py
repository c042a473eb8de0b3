"""Make ``augment/assets/blink_statistics.json`` from the shared Live Link takes (MIT-licensed).

    python scripts/fit_blink_statistics.py [--performances ../shared/performances] [--out FILE]

Every take under ``--performances`` is imported onto the built-in head's ARKit names at 30 fps; its
eyelid curve is the mean of eyeBlink_L and eyeBlink_R (clipped to [0, 1]) and
``sampling.blinks.blink_events`` finds its blinks. Written: each blink's (closing 10-90 %, time above
90 %, opening 90-10 %, peak), rounded to 1 ms / 0.001, and the intervals between successive peaks
inside a take, and ``rate_scale``: the interval divisor at which a long draw of the process, counted
the same way, blinks at the takes' rate. Nothing else of the takes is kept.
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
from augment.sampling.blinks import (BLINK_FORMAT, STATISTICS_FILE, BlinkStatistics, blink_events,  # noqa: E402
                                     sample_blinks)

FPS = 30.0


def eyelid_curve(weights: np.ndarray, names: list[str]) -> np.ndarray:
    """(T,) mean of eyeBlink_L and eyeBlink_R, clipped to [0, 1]."""
    w = np.clip(weights, 0.0, 1.0)
    return 0.5 * (w[:, names.index("eyeBlink_L")] + w[:, names.index("eyeBlink_R")])


def calibrate_rate(data: dict, real_per_min: float, rounds: int = 4) -> float:
    """``rate_scale`` at which ``blink_events`` counts ``real_per_min`` in a 2-hour draw (seed 0)."""
    times = np.arange(int(2 * 3600 * FPS)) / FPS
    scale = 1.0
    for _ in range(rounds):
        stats = BlinkStatistics(np.asarray(data["intervals_s"]), np.asarray(data["shapes"]), data["minutes"],
                                tuple(data["sources"]), scale)
        track = sample_blinks(stats, np.random.default_rng(0), times)
        counted = len(blink_events(0.05 + track.closure * (track.peak - 0.05), FPS)) / (times[-1] / 60.0)
        scale *= real_per_min / counted
    return scale


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--performances", default=str(REPO.parent / "shared" / "performances"))
    ap.add_argument("--out", default=str(STATISTICS_FILE))
    args = ap.parse_args()
    rig = resolve_rig("builtin")
    names = list(rig.expression_names)
    shapes, intervals, minutes, sources = [], [], 0.0, []
    for take in load_shared_takes(Path(args.performances), rig, FPS):
        ev = blink_events(eyelid_curve(take.weights, names), FPS)
        shapes.extend(ev[:, 1:5].tolist())
        intervals.extend(np.diff(ev[:, 0]).tolist())
        minutes += take.n_frames / FPS / 60.0
        sources.append(take.source)
        print(f"  {take.source}: {len(ev)} blinks in {take.n_frames / FPS:.1f} s", flush=True)
    data = {"format": BLINK_FORMAT, "made_by": "scripts/fit_blink_statistics.py", "fps": FPS,
            "sources": sources, "minutes": round(minutes, 4),
            "intervals_s": [round(float(x), 3) for x in intervals],
            "shapes": [[round(float(x), 3) for x in s] for s in shapes]}
    data["rate_scale"] = round(calibrate_rate(data, len(shapes) / minutes), 4)
    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(json.dumps(data, indent=None, separators=(",", ":")) + "\n")
    print(f"{len(shapes)} blinks in {minutes:.2f} min ({len(shapes) / minutes:.1f} per minute), "
          f"{len(intervals)} intervals -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
