"""Blinks layered on decoded motion, in the rig's expression space (the eyeBlink_L/R deltas).

The decoded eyelids are read back per frame by projecting the offsets from the rest face onto each
eyeBlink delta (over the coordinates it moves most); a morphological opening over ``BASE_WINDOW_S``
keeps their slow motion (gaze, squint) and drops the model's own slow, partial blinks; the
``sampling.blinks`` track then closes them from that base to its peak. The change is added along
the eyeBlink deltas only, so nothing else of the face moves. Min/max filters are exact and the
projection sums in a fixed order (``augment.portable``): the same bits on every CPU.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from .. import portable
from ..errors import InputError
from ..rig.model import FaceRig
from ..sampling.blinks import BlinkTrack

EYELIDS = ("eyeBlink_L", "eyeBlink_R")
BASE_WINDOW_S = 0.8
"""Length of the opening that removes decoded blinks (real blinks, 10-10 %, last under 0.5 s mostly)."""
BASE_MAX = 0.6
"""Highest eyelid base kept (an eye held shut for longer than the window is not a base to blink from)."""
SUPPORT = 0.2
"""Coordinates whose eyeBlink delta is at least this share of its largest one measure the eyelid."""


def check_eyelids(rig: FaceRig) -> None:
    """``InputError`` unless the rig has both eyeBlink shapes."""
    missing = [n for n in EYELIDS if n not in rig.expression_names]
    if missing:
        raise InputError(f"performance.blinks: rig {rig.name!r} has no {missing} expression shape(s); "
                         "set performance.blinks: false")


def eyelid_weights(rig: FaceRig, vertices: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """(T, 2) eyeBlink_L/R weights read from (T, V, 3) meshes about the (V, 3) rest face."""
    check_eyelids(rig)
    off = (np.asarray(vertices, np.float64) - np.asarray(rest, np.float64)).reshape(len(vertices), -1)
    out = []
    for name in EYELIDS:
        d = np.asarray(rig.expression_basis[rig.expression_names.index(name)], np.float64).reshape(-1)
        idx = np.flatnonzero(np.abs(d) >= SUPPORT * np.abs(d).max())
        out.append(portable.sum_axis(off[:, idx] * d[idx], axis=1) / portable.sum_axis(d[idx] * d[idx]))
    return np.stack(out, axis=1)


def eyelid_base(weights: np.ndarray, fps: float) -> np.ndarray:
    """(T, 2) morphological opening of (T, 2) eyelid weights over ``BASE_WINDOW_S``, in [0, BASE_MAX]."""
    size = max(1, int(round(BASE_WINDOW_S * fps))) | 1
    opened = maximum_filter1d(minimum_filter1d(weights, size, axis=0, mode="nearest"), size, axis=0, mode="nearest")
    return np.clip(opened, 0.0, BASE_MAX)


def apply_blinks(rig: FaceRig, vertices: np.ndarray, rest: np.ndarray, times: np.ndarray, track: BlinkTrack
                 ) -> np.ndarray:
    """(T, V, 3) float32 meshes whose eyelids follow ``track`` from their decoded base (see module)."""
    times = np.asarray(times, np.float64)
    fps = (len(times) - 1) / float(times[-1] - times[0]) if len(times) > 1 else 30.0
    current = eyelid_weights(rig, vertices, rest)
    base = eyelid_base(current, fps)
    target = base + track.closure[:, None] * (track.peak[:, None] - base)
    out = np.asarray(vertices, np.float64)
    for k, name in enumerate(EYELIDS):
        d = np.asarray(rig.expression_basis[rig.expression_names.index(name)], np.float64)
        out = out + (target[:, k] - current[:, k])[:, None, None] * d[None]
    return out.astype(np.float32)


def blink_summary(track: BlinkTrack | None, times: np.ndarray) -> dict[str, Any] | None:
    """JSON-ready record of the blinks a sequence was given (None: the decoded eyelids were kept)."""
    if track is None:
        return None
    t = np.asarray(times, np.float64)
    inside = track.onsets_s[(track.onsets_s >= t[0]) & (track.onsets_s <= t[-1])]
    return {"process": "renewal (sampling.blinks, assets/blink_statistics.json)", "stream": "blinks",
            "count": int(len(inside)), "onsets_s": [round(float(x), 4) for x in track.onsets_s]}
