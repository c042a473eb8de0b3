"""Handlers of ``augment rig import ict|objdir`` and ``augment rig info``."""

from __future__ import annotations

import json as jsonlib
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..rig.model import PART_NAMES, FaceRig
from .options import IctImportOptions, ObjdirImportOptions, RigInfoOptions


def _report_written(rig: FaceRig, out: str, seconds: float) -> None:
    print(f"imported {rig.name!r}: {rig.n_vertices} vertices, {rig.triangles.shape[0]} triangles, "
          f"{rig.n_identity} identity modes, {rig.n_expressions} expressions in {seconds:.2f} s")
    print(f"wrote {out} (fingerprint {rig.fingerprint()})")


def import_ict(opts: IctImportOptions) -> int:
    """Find (or download) the ICT-FaceKit, import it and save the native rig to ``opts.out``."""
    from ..rig.ict import import_ict as do_import
    from ..rig.ict import resolve_ict_source
    from ..rig.io import save_rig

    t0 = time.perf_counter()
    src = resolve_ict_source(opts.source, opts.url)
    print(f"ICT-FaceKit source: {src}")
    rig = do_import(src, n_identity=opts.identities)
    seconds = time.perf_counter() - t0
    save_rig(rig, Path(opts.out))
    _report_written(rig, opts.out, seconds)
    return 0


def import_objdir(opts: ObjdirImportOptions) -> int:
    """Import a neutral OBJ plus blend-shape OBJs and save the native rig to ``opts.out``."""
    from ..rig.io import save_rig
    from ..rig.objdir import import_objdir as do_import

    t0 = time.perf_counter()
    rig = do_import(opts.source, neutral=opts.neutral, units=opts.units, landmarks=opts.landmarks, name=opts.name)
    seconds = time.perf_counter() - t0
    save_rig(rig, Path(opts.out))
    _report_written(rig, opts.out, seconds)
    return 0


def summarize(rig: FaceRig, load_seconds: float | None = None) -> dict[str, Any]:
    """Counts, parts (triangles and vertices each), expression names, landmarks, units, fingerprint."""
    tri_counts = np.bincount(rig.triangle_parts, minlength=len(PART_NAMES))
    vert_counts = np.bincount(rig.vertex_parts, minlength=len(PART_NAMES))
    extent = rig.canonical.max(axis=0) - rig.canonical.min(axis=0)
    return {
        "name": rig.name,
        "vertices": rig.n_vertices,
        "triangles": int(rig.triangles.shape[0]),
        "polygons": int(rig.polygon_offsets.shape[0] - 1),
        "identity_modes": rig.n_identity,
        "expressions": rig.n_expressions,
        "expression_names": list(rig.expression_names),
        "parts": {name: {"triangles": int(tri_counts[i]), "vertices": int(vert_counts[i])}
                  for i, name in enumerate(PART_NAMES) if tri_counts[i] or vert_counts[i]},
        "landmarks": int(rig.landmarks.shape[0]),
        "units": "m",
        "source_units": rig.source_units,
        "extent_mm": [round(float(e) * 1000.0, 1) for e in extent],
        "fingerprint": rig.fingerprint(),
        "load_seconds": None if load_seconds is None else round(load_seconds, 4),
        "source": rig.metadata.get("source"),
        "licence": rig.metadata.get("licence"),
    }


def _print_table(s: dict[str, Any]) -> None:
    rows = [("name", s["name"]), ("vertices", s["vertices"]), ("triangles", s["triangles"]),
            ("polygons", s["polygons"]), ("identity modes", s["identity_modes"]), ("expressions", s["expressions"]),
            ("landmarks", s["landmarks"]), ("units", f"{s['units']} (imported from {s['source_units']})"),
            ("extent (mm)", " x ".join(f"{e:g}" for e in s["extent_mm"])), ("fingerprint", s["fingerprint"]),
            ("load time", f"{s['load_seconds']:.3f} s" if s["load_seconds"] is not None else "-")]
    if s.get("source"):
        rows.append(("source", s["source"]))
    if s.get("licence"):
        rows.append(("licence", s["licence"]))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    print("\nparts            triangles  vertices")
    for name, c in s["parts"].items():
        print(f"  {name:<15}{c['triangles']:>9}{c['vertices']:>10}")
    print(f"\nexpressions ({s['expressions']}): " + ", ".join(s["expression_names"]))


def info(opts: RigInfoOptions) -> int:
    """Print a rig's summary (``builtin``, ``ict`` or a native ``.npz``)."""
    from ..rig.resolve import resolve_rig

    t0 = time.perf_counter()
    face_rig = resolve_rig(opts.rig)
    summary = summarize(face_rig, time.perf_counter() - t0)
    if opts.json:
        print(jsonlib.dumps(summary, indent=2))
    else:
        _print_table(summary)
    return 0
