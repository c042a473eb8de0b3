"""Rig import and native I/O timings on the real ICT Face Model Light.

    python benchmarks/rig_import.py [--archive PATH] [--folder PATH] [--repeat N] [--json OUT]

Prints a table (best and median of N runs): import from the .tar.xz, import from the unpacked
folder, native save (compressed .npz), native load (with fingerprint check), and the ``ict_rig``
cache hit. Writes the figures as JSON (default ``benchmarks/rig_import.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from augment.rig.ict import ict_rig, import_ict  # noqa: E402
from augment.paths import atomic_path  # noqa: E402
from augment.rig.io import load_rig, save_rig  # noqa: E402

DEFAULT_ARCHIVE = REPO.parent / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"
DEFAULT_FOLDER = Path.home() / ".cache" / "augment-tests" / "ict" / "FaceXModel"


def timed(fn: Callable[[], object], repeat: int) -> tuple[list[float], object]:
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return times, result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--archive", type=Path, default=DEFAULT_ARCHIVE, help="ICT-FaceKit-FaceXModel.tar.xz")
    ap.add_argument("--folder", type=Path, default=DEFAULT_FOLDER, help="an unpacked FaceXModel folder")
    ap.add_argument("--repeat", type=int, default=3, help="runs per step (best and median are reported)")
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "rig_import.json", help="where to write the figures")
    args = ap.parse_args()
    for p in (args.archive, args.folder):
        if not p.exists():
            print(f"missing {p}: pass --archive / --folder", file=sys.stderr)
            return 2
    rows: dict[str, list[float]] = {}
    rows["import .tar.xz"], rig = timed(lambda: import_ict(args.archive), args.repeat)
    rows["import folder"], _ = timed(lambda: import_ict(args.folder), args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ict.npz"
        rows["native save"], _ = timed(lambda: save_rig(rig, path), args.repeat)
        size_mb = path.stat().st_size / 1e6
        rows["native load"], back = timed(lambda: load_rig(path), args.repeat)
        os.environ["AUGMENT_CACHE"] = str(Path(tmp) / "cache")
        ict_rig(args.folder)  # fill the cache
        rows["ict_rig (cache hit)"], _ = timed(lambda: ict_rig(args.folder), args.repeat)
    assert back.fingerprint() == rig.fingerprint()
    print(f"ICT Face Model Light: {rig.n_vertices} vertices, {rig.n_identity} identity modes, "
          f"{rig.n_expressions} expressions; native file {size_mb:.1f} MB")
    print(f"{'step':<22}{'best s':>9}{'median s':>10}")
    for name, t in rows.items():
        print(f"{name:<22}{min(t):>9.3f}{statistics.median(t):>10.3f}")
    figures = {
        "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version()},
        "repeat": args.repeat,
        "native_file_mb": round(size_mb, 2),
        "fingerprint": rig.fingerprint(),
        "seconds": {name: {"best": round(min(t), 4), "median": round(statistics.median(t), 4)} for name, t in rows.items()},
    }
    with atomic_path(args.json) as tmp:
        tmp.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
