"""Seed derivation: one root seed per run; every sequence and every stream in it gets its own Generator.

Sequence ``i``'s randomness depends only on ``(root seed, i, stream)``, so any sequence can be
re-rendered alone, in any order, on any worker, and comes out the same.
"""

from __future__ import annotations

import numpy as np

# Independent random streams inside one sequence. Appending new names keeps old streams unchanged.
STREAMS: tuple[str, ...] = ("identity", "performance", "timing", "head_pose", "scene", "camera", "render", "materials",
                          "blinks", "accessories", "body", "expression")


def sequence_rng(root_seed: int, index: int, stream: str) -> np.random.Generator:
    """The Generator for ``stream`` of sequence ``index`` under ``root_seed``."""
    if stream not in STREAMS:
        raise KeyError(f"unknown random stream {stream!r}; known: {STREAMS}")
    if root_seed < 0 or index < 0:
        raise ValueError(f"seed and index must be >= 0, got {root_seed}, {index}")
    ss = np.random.SeedSequence(entropy=root_seed, spawn_key=(index, STREAMS.index(stream)))
    return np.random.default_rng(ss)


def sequence_seed(root_seed: int, index: int) -> int:
    """A 63-bit integer naming sequence ``index`` (written to its meta.json; informative)."""
    ss = np.random.SeedSequence(entropy=root_seed, spawn_key=(index,))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
