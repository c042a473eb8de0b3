"""Expression statistics of 68-point labels: how much faces smile, open their mouths and their eyes,
in rendered datasets against the real photographs (aggregates only).

    PYTHONPATH=. python3 benchmarks/eval/expression_stats.py --dataset datasets_out/sim2real[=LABEL] ... \
        [--real ../shared/real-faces] [--labels landmarks_2d] [--out benchmarks/eval/expression_stats.json]

Per face, in units of the inter-ocular distance (outer eye corners 36-45):
- ``corner_lift``: height of the mouth corners (48, 54) above the midpoint of the lips' centres (51, 57),
  along the face's up axis (chin 8 to nose bridge 27): a smile lifts it;
- ``width``: mouth corner to corner;
- ``open``: inner lips 62-66;
- ``eye_open``: mean upper-to-lower lid distance (37-41, 44-46).
Reported as 10th / 50th / 90th percentiles per dataset and per real folder.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.io.paths import atomic_path  # noqa: E402


def measures(points: np.ndarray) -> dict[str, np.ndarray]:
    """(N, 68, 2) landmarks -> per-face measures (N,) in inter-ocular distances."""
    p = np.asarray(points, np.float64)
    iod = np.linalg.norm(p[:, 36] - p[:, 45], axis=1)
    up = p[:, 27] - p[:, 8]
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    corner = (p[:, 48] + p[:, 54]) / 2 - (p[:, 51] + p[:, 57]) / 2
    eye = (np.linalg.norm(p[:, 37] - p[:, 41], axis=1) + np.linalg.norm(p[:, 44] - p[:, 46], axis=1)) / 2
    return {"corner_lift": np.sum(corner * up, axis=1) / iod, "width": np.linalg.norm(p[:, 48] - p[:, 54], axis=1) / iod,
            "open": np.linalg.norm(p[:, 62] - p[:, 66], axis=1) / iod, "eye_open": eye / iod}


def summary(points: np.ndarray) -> dict:
    out = {"faces": int(len(points))}
    for k, v in measures(points).items():
        out[k] = [round(float(x), 4) for x in np.percentile(v, [10, 50, 90])]
    return out


def dataset_points(root: Path, labels: str) -> np.ndarray:
    pts = []
    for f in sorted(root.glob("seq_*/labels.npz")):
        with np.load(f) as z:
            pts += [a for k in z.files if k.endswith("." + labels) for a in z[k]]
    return np.asarray(pts)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dataset", action="append", default=[], help="dataset folder, optionally =LABEL (repeatable)")
    p.add_argument("--real", default=str(REPO.parent / "shared" / "real-faces"))
    p.add_argument("--labels", default="landmarks_2d")
    p.add_argument("--out", default=str(REPO / "benchmarks" / "eval" / "expression_stats.json"))
    args = p.parse_args()
    result = {"command": " ".join(sys.argv), "real": {}, "datasets": {}}
    for folder in sorted(Path(args.real).iterdir()):
        files = sorted(folder.glob("*.pts"))
        if files:
            result["real"][folder.name] = summary(np.stack([np.loadtxt(f, skiprows=3, comments="}") for f in files]))
    for spec in args.dataset:
        path, _, label = spec.partition("=")
        result["datasets"][label or Path(path).name] = summary(dataset_points(Path(path), args.labels))
    for group in ("real", "datasets"):
        for name, row in result[group].items():
            print(f"{name:24s} {row}")
    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
