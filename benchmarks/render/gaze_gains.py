"""Live Link Face's tracked eye rotation against its eyeLook weights, per shared take: the gains of
``augment.rig.eye_rotation``.

    PYTHONPATH=. python3 benchmarks/render/gaze_gains.py

Per take and eye: the least-squares slope of the recorded eye yaw on (eyeLookOut − eyeLookIn) and of
the eye pitch on (eyeLookUp − eyeLookDown), with their correlation, and the same over all takes
pooled. The slope is that of a line with an intercept (the tracker's rest gaze: about 3.6° outwards
for both eyes), reported with the slope of a line through the origin. Live Link's yaw > 0 looks to
the subject's right and its pitch > 0 looks down, so the rig's outward yaw is −yaw for the left eye
and +yaw for the right, and its upward pitch is −pitch.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _fit(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    slope, intercept = np.polyfit(x, y, 1)
    return {"slope_through_0": round(float(x @ y / (x @ x)), 4), "slope": round(float(slope), 4),
            "intercept": round(float(intercept), 4), "corr": round(float(np.corrcoef(x, y)[0, 1]), 4),
            "frames": int(len(x))}


def _pairs(perf) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per eye and axis: (weight difference, the rig-convention angle in radians)."""
    w = {n: perf.weights[:, i].astype(np.float64) for i, n in enumerate(perf.names)}
    eye = perf.eye_rotation.astype(np.float64)  # (T, 2, 3): left, right × yaw, pitch, roll
    out = {}
    for e, side in enumerate(("Left", "Right")):
        outward = w[f"EyeLookOut{side}"] - w[f"EyeLookIn{side}"]
        out[f"{side.lower()}_yaw"] = (outward, (-1.0 if side == "Left" else 1.0) * eye[:, e, 0])
        out[f"{side.lower()}_pitch"] = (w[f"EyeLookUp{side}"] - w[f"EyeLookDown{side}"], -eye[:, e, 1])
    return out


def main() -> None:
    from augment.perf.livelink import read_live_link_csv

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--takes", default=str(HERE.parents[2] / "shared" / "performances"))
    ap.add_argument("--out", default=str(HERE / "gaze_gains.json"))
    args = ap.parse_args()
    result: dict[str, dict] = {"takes": {}}
    pooled: dict[str, list] = {}
    for path in sorted(Path(args.takes).glob("*/*.csv")):
        perf = read_live_link_csv(path)
        if perf.eye_rotation is None:
            continue
        pairs = _pairs(perf)
        fits = {k: _fit(x, y) for k, (x, y) in pairs.items()}
        result["takes"][path.stem] = fits
        for k, xy in pairs.items():
            pooled.setdefault(k, []).append(xy)
    result["pooled"] = {k: _fit(np.concatenate([x for x, _ in v]), np.concatenate([y for _, y in v]))
                        for k, v in pooled.items()}
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result["pooled"], indent=1))


if __name__ == "__main__":
    main()
