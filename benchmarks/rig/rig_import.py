"""Rig import and native I/O timings on the real ICT Face Model Light.

    python benchmarks/rig/rig_import.py [--archive PATH] [--folder PATH] [--repeat N] [--json OUT]

Prints a table (best and median of N runs): import from the .tar.xz, import from the unpacked
folder, native save (compressed .npz), native load (with fingerprint check), and the ``ict_rig``
cache hit. Writes the figures as JSON (default ``benchmarks/rig/rig_import.json``).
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

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.rig.ict import ict_rig, import_ict  # noqa: E402
from augment.io.paths import atomic_path  # noqa: E402
from augment.rig.io import load_rig, save_rig  # noqa: E402

DEFAULT_ARCHIVE = REPO.parent / "shared" / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"
DEFAULT_FOLDER = Path.home() / ".cache" / "augment-tests" / "ict" / "FaceXModel"


def timed(fn: Callable[[], object], repeat: int) -> tuple[list[tuple[float, float]], object]:
    """(wall, cpu) seconds per run and the last result. CPU time (all threads of this process) shows the
    cost on a shared machine, where wall time also counts waiting for a core."""
    times, result = [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        times.append((time.perf_counter() - t0, time.process_time() - c0))
    return times, result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--archive", type=Path, default=DEFAULT_ARCHIVE, help="ICT-FaceKit-FaceXModel.tar.xz")
    ap.add_argument("--folder", type=Path, default=DEFAULT_FOLDER, help="an unpacked FaceXModel folder")
    ap.add_argument("--repeat", type=int, default=3, help="runs per step (best and median are reported)")
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "rig" / "rig_import.json",
                    help="where to write the figures")
    args = ap.parse_args()
    for p in (args.archive, args.folder):
        if not p.exists():
            print(f"missing {p}: pass --archive / --folder", file=sys.stderr)
            return 2
    rows: dict[str, list[tuple[float, float]]] = {}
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
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average {load:.1f} on {os.cpu_count()} cores (wall times grow with it; CPU times much less)")
    print(f"{'step':<22}{'wall best':>10}{'wall median':>12}{'cpu best':>10}")
    for name, t in rows.items():
        wall, cpu = [w for w, _ in t], [c for _, c in t]
        print(f"{name:<22}{min(wall):>10.3f}{statistics.median(wall):>12.3f}{min(cpu):>10.3f}")
    figures = {
        "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                    "load_average_1min": round(load, 2)},
        "repeat": args.repeat,
        "native_file_mb": round(size_mb, 2),
        "fingerprint": rig.fingerprint(),
        "seconds": {name: {"wall_best": round(min(w for w, _ in t), 4),
                           "wall_median": round(statistics.median(w for w, _ in t), 4),
                           "cpu_best": round(min(c for _, c in t), 4)} for name, t in rows.items()},
    }
    with atomic_path(args.json) as tmp:
        tmp.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
