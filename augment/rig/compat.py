"""A rig's identity: its exact content fingerprint, and a signature for "is this the same rig?".

``fingerprint`` hashes every byte of the geometry, so it says whether two rigs are *identical*
(rig files check their own content with it). Whether a checkpoint or a golden image fits a rig is
a looser question: a rig imported or generated on another CPU may differ in the last bits of its
floats and is still the same rig. ``rig_signature`` records what must match exactly (vertex count,
triangles, landmarks, part labels, identity count, expression names) and, for the geometry,
statistics of every shape over 16 chunks of its coordinates (sum, norm, position-weighted sum).
``check_compatible`` divides each statistic's change by √n (n coordinates a chunk) and accepts it
up to ``GEOMETRY_TOL_M``: independent per-coordinate differences up to 1 µm RMS pass (a last-bit
change on another CPU is ~10 nm), a single coordinate moved by more than 1 µm·√n (38 µm on the
built-in head, 71 µm on ICT) or a coherent shift of all of them by more than 1 µm/√n fails, and
the message names the shape and chunk.
"""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import portable
from ..errors import RigMismatchError

if TYPE_CHECKING:
    from .model import FaceRig

GEOMETRY_TOL_M = 1e-6
"""Largest accepted change of a chunk statistic divided by √(coordinates in the chunk), metres."""
SIGNATURE_VERSION = 1
CHUNKS = 16
"""Vertex chunks per shape: a local edit shows in its chunk's statistics, not diluted over the head."""
_GEOMETRY = ("canonical", "identity_basis", "expression_basis")


def fingerprint(rig: "FaceRig") -> str:
    """sha256 (first 16 hex digits) over topology, geometry and expression names, byte for byte."""
    h = hashlib.sha256()
    for name in ("canonical", "identity_basis", "expression_basis", "triangles", "landmarks"):
        arr = np.ascontiguousarray(getattr(rig, name))
        h.update(name.encode())
        h.update(str(arr.dtype).encode() + str(arr.shape).encode())
        h.update(arr.tobytes())
    h.update("\0".join(rig.expression_names).encode())
    return h.hexdigest()[:16]


def topology_hash(rig: "FaceRig") -> str:
    """sha256 (16 hex digits) of what must match exactly: triangles, landmarks and part labels."""
    h = hashlib.sha256()
    for name in ("triangles", "landmarks", "vertex_parts"):
        arr = np.ascontiguousarray(getattr(rig, name)).astype(np.int64)
        h.update(name.encode() + str(arr.shape).encode() + arr.tobytes())
    return h.hexdigest()[:16]


def chunk_length(n_vertices: int) -> int:
    """Coordinates per chunk: the (V·3) coordinates of a shape in CHUNKS runs (the last zero-padded)."""
    return -(-(n_vertices * 3) // CHUNKS)


def _chunk_stats(shapes: np.ndarray) -> np.ndarray:
    """(S, V, 3) shapes → (S, CHUNKS, 3): per chunk of coordinates [sum, sqrt(sum of squares),
    position-weighted sum (weights 0..1 along the chunk, so reordered vertices show)].

    When each of a chunk's n coordinates moves by at most δ, its statistics move by at most δ·n
    and typically by δ·√n (independent last-bit changes); ``compatibility_problem`` divides by √n. Summed in a fixed
    order (64 lanes, then across them), so the statistics are the same on every machine."""
    s = np.asarray(shapes, np.float64).reshape(shapes.shape[0], -1)
    length = chunk_length(shapes.shape[1])
    lanes = -(-length // 64) * 64
    padded = np.zeros((s.shape[0], CHUNKS, lanes))
    for c in range(CHUNKS):
        part = s[:, c * length:(c + 1) * length]
        padded[:, c, :part.shape[1]] = part
    ramp = np.zeros(lanes)
    ramp[:length] = (np.arange(length) + 0.5) / length
    blocks = lambda x: x.reshape(s.shape[0], CHUNKS, -1, 64)  # noqa: E731
    stats = [portable.sum_axis(portable.sum_axis(blocks(x), axis=2), axis=2)
             for x in (padded, padded * padded, padded * ramp)]
    stats[1] = np.sqrt(stats[1])
    return np.stack(stats, -1)


def rig_signature(rig: "FaceRig") -> dict[str, Any]:
    """JSON-able description of ``rig`` for ``check_compatible``."""
    geometry = {name: np.round(_chunk_stats(np.asarray(getattr(rig, name)).reshape(-1, rig.n_vertices, 3)), 12).tolist()
                for name in _GEOMETRY}
    return {"version": SIGNATURE_VERSION, "name": rig.name, "fingerprint": fingerprint(rig),
            "n_vertices": rig.n_vertices, "n_identity": rig.n_identity,
            "expression_names": list(rig.expression_names), "topology": topology_hash(rig),
            "chunks": CHUNKS, "geometry": geometry}


def _shape_name(rig: "FaceRig", array: str, index: int) -> str:
    if array == "expression_basis":
        return f"expression {rig.expression_names[index]!r}"
    return "the canonical face" if array == "canonical" else f"identity mode {index}"


def compatibility_problem(stored: dict[str, Any], rig: "FaceRig", tol_m: float = GEOMETRY_TOL_M) -> str | None:
    """None when ``rig`` is the rig ``stored`` (a ``rig_signature``) describes, else what differs."""
    if stored.get("version") != SIGNATURE_VERSION:
        return f"rig signature version {stored.get('version')!r} is not {SIGNATURE_VERSION}"
    if stored["fingerprint"] == fingerprint(rig):
        return None
    for key, have in (("n_vertices", rig.n_vertices), ("n_identity", rig.n_identity)):
        if stored[key] != have:
            return f"{key} {have} instead of {stored[key]}"
    if stored["expression_names"] != list(rig.expression_names):
        missing = sorted(set(stored["expression_names"]) - set(rig.expression_names))
        return f"other expression names or order (missing {missing[:5]})" if missing else "expressions in another order"
    if stored["topology"] != topology_hash(rig):
        return "other triangles, landmarks or part labels"
    mine = rig_signature(rig)["geometry"]
    n_coords = chunk_length(rig.n_vertices)
    worst = (0.0, "")
    for array in _GEOMETRY:
        diff = np.abs(np.asarray(mine[array]) - np.asarray(stored["geometry"][array])) / np.sqrt(n_coords)
        s, c, _ = np.unravel_index(int(np.argmax(diff)), diff.shape)
        if diff[s, c].max() > worst[0]:
            worst = (float(diff[s, c].max()), f"{_shape_name(rig, array, int(s))}, vertex chunk {int(c) + 1}/{stored['chunks']}")
    if worst[0] > tol_m:
        return f"geometry differs by {worst[0] * 1e6:.3g} µm RMS per coordinate in {worst[1]} (tolerance {tol_m * 1e6:g} µm)"
    return None


def check_compatible(stored: dict[str, Any], rig: "FaceRig", what: str, tol_m: float = GEOMETRY_TOL_M) -> None:
    """Raise ``RigMismatchError`` naming ``what`` and the difference unless ``rig`` matches ``stored``."""
    problem = compatibility_problem(stored, rig, tol_m)
    if problem is not None:
        raise RigMismatchError(f"{what} was made for rig {stored.get('name')!r}, not this rig {rig.name!r}: {problem}")
