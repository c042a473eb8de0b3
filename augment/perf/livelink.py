"""Live Link Face CSV reader and the import of takes onto a rig.

The format (Epic's Live Link Face app, CSV export), as found in ``../shared/performances``:

- Header ``Timecode,BlendShapeCount,<52 ARKit PascalCase names>,HeadYaw,HeadPitch,HeadRoll,
  LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll`` (63 columns).
- ``Timecode`` is ``HH:MM:SS:FF.mmm`` where ``FF.mmm`` counts in 60 fps units (a 30 fps take steps
  by 2), so ``t = h*3600 + m*60 + s + FF.mmm/60``. Frames are dropped now and then, so time stamps,
  not row numbers, give the timing; a take that runs past midnight wraps to ``00:`` and is unwrapped.
- Rows with ``BlendShapeCount`` 0 and no further cells are frames where the app lost the face
  (``S88-001`` has 277, ``apfel`` 35); they are skipped and counted like duplicate stamps.
- Head rotation is all zero in the shared takes (head tracking off).
- Eye rotations are in **radians**: over ``alex_rom_3`` ``LeftEyeYaw`` follows
  ``-0.61 * (EyeLookOutLeft - EyeLookInLeft)`` and ``RightEyeYaw`` ``+0.60 * (EyeLookOutRight -
  EyeLookInRight)`` (correlation 0.999), i.e. a full look-out is ~0.6 rad (~35°), a plausible eye
  range; read as degrees it would be 0.6°. Pitch follows ``-0.56 * (EyeLookUp - EyeLookDown)``.
  So yaw > 0 looks to the subject's right and pitch > 0 looks down, for both eyes.
"""

from __future__ import annotations

import csv
import dataclasses
import re
import weakref
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..rig.model import FaceRig
from ..rig.names import ARKIT_SHAPES, map_onto_rig
from .performance import Performance, clamp_weights

# The 52 ARKit shapes as Live Link names (EyeBlinkLeft, JawOpen, ...), in ARKit order.
LIVE_LINK_SHAPES: tuple[str, ...] = tuple(
    (n[:-2] + ("Left" if n.endswith("_L") else "Right")) if n[-2:] in ("_L", "_R") else n
    for n in (s[:1].upper() + s[1:] for s in ARKIT_SHAPES))
HEAD_COLUMNS = ("HeadYaw", "HeadPitch", "HeadRoll")
EYE_COLUMNS = ("LeftEyeYaw", "LeftEyePitch", "LeftEyeRoll", "RightEyeYaw", "RightEyePitch", "RightEyeRoll")
_TIMECODE = re.compile(r"^(\d{1,2}):(\d{2}):(\d{2}):(\d{1,2}(?:\.\d+)?)$")
_DAY = 86400.0


def parse_timecode(text: str, where: str) -> float:
    """``HH:MM:SS:FF.mmm`` → seconds since midnight; ``FF.mmm`` is in 60 fps units."""
    m = _TIMECODE.match(text.strip())
    if m is None:
        raise InputError(f"{where}: Timecode {text!r} is not HH:MM:SS:FF.mmm")
    h, mi, s, ff = int(m.group(1)), int(m.group(2)), int(m.group(3)), float(m.group(4))
    if h > 23 or mi > 59 or s > 59 or ff >= 60.0:
        raise InputError(f"{where}: Timecode {text!r} out of range (HH<24, MM<60, SS<60, FF<60)")
    return h * 3600.0 + mi * 60.0 + s + ff / 60.0


def _unwrap_and_order(stamps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Seconds on one clock across midnight, and which rows to keep (strictly increasing stamps).

    Each stamp is moved by whole days to lie nearest the latest kept stamp, so a take that runs
    past 24:00 continues at 86400 s while a stale out-of-order stamp stays a small step back
    (and is dropped with the duplicates).
    """
    out = np.empty_like(stamps)
    keep = np.zeros(stamps.shape, dtype=bool)
    latest = stamps[0]
    for i, t in enumerate(stamps):
        out[i] = t + _DAY * np.round((latest - t) / _DAY)
        if i == 0 or out[i] > latest:
            keep[i] = True
            latest = out[i]
    return out, keep


def _column_index(header: list[str], path: Path) -> dict[str, int]:
    index = {name.strip(): i for i, name in enumerate(header)}
    missing = [n for n in ("Timecode", *LIVE_LINK_SHAPES) if n not in index]
    if missing:
        raise InputError(f"{path}: missing columns {missing}; expected a Live Link Face CSV export")
    for group in (HEAD_COLUMNS, EYE_COLUMNS):
        have = [n for n in group if n in index]
        if have and len(have) != len(group):
            raise InputError(f"{path}: has {have} but lacks {[n for n in group if n not in index]}")
    return index


def _parse_numbers(rows: list[list[str]], row_numbers: list[int], cols: list[int], header: list[str],
                   path: Path) -> np.ndarray:
    """(N, C) float64 of the given columns; InputError naming file, row and column for bad cells."""
    try:
        out = np.array([[r[c] for c in cols] for r in rows], dtype=np.float64).reshape(len(rows), len(cols))
        bad = ~np.isfinite(out)
        if not bad.any():
            return out
        i, j = np.argwhere(bad)[0]
        raise InputError(f"{path}: row {row_numbers[i]}, column {header[cols[j]]!r}: "
                         f"value {rows[i][cols[j]]!r} is not finite")
    except ValueError:
        for i, r in enumerate(rows):
            for c in cols:
                try:
                    float(r[c])
                except ValueError:
                    raise InputError(f"{path}: row {row_numbers[i]}, column {header[c]!r}: "
                                     f"{r[c]!r} is not a number") from None
        raise


def _read_rows(path: Path) -> tuple[list[str], list[list[str]], list[int], int]:
    """Header, face rows, their 1-based line numbers, and the count of no-face rows."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise InputError(f"{path}: empty file; expected a Live Link Face CSV export")
            rows, numbers, no_face = [], [], 0
            for line, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                if len(row) == len(header):
                    rows.append(row)
                    numbers.append(line)
                elif len(row) == 2 and row[1].strip() == "0":
                    no_face += 1  # the app lost the face: a time code and BlendShapeCount 0
                else:
                    raise InputError(f"{path}: row {line} has {len(row)} cells, the header has {len(header)}")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc})") from exc
    return header, rows, numbers, no_face


def take_name(path: Path) -> str:
    """``<folder>/<stem>``, e.g. ``livelinkface-alexdjulin/apfel``."""
    return f"{path.parent.name}/{path.stem}" if path.parent.name else path.stem


def read_live_link_csv(path: Path | str) -> Performance:
    """A raw take: Live Link names, values as recorded (unclamped), times from the time codes.

    Duplicate or non-increasing stamps are dropped (the first row of a stamp wins) and counted,
    with no-face rows, in ``skipped_rows``. ``fps`` is the measured mean rate.
    """
    path = Path(path)
    header, rows, numbers, no_face = _read_rows(path)
    index = _column_index(header, path)
    if len(rows) < 2:
        raise InputError(f"{path}: {len(rows)} frames with face data; a take needs at least 2 (to measure its rate)")
    tc = index["Timecode"]
    stamps = np.array([parse_timecode(r[tc], f"{path}: row {n}") for r, n in zip(rows, numbers)])
    stamps, keep = _unwrap_and_order(stamps)
    rows = [r for r, k in zip(rows, keep) if k]
    numbers = [n for n, k in zip(numbers, keep) if k]
    stamps = stamps[keep]
    shape_cols = [index[n] for n in LIVE_LINK_SHAPES]
    weights = _parse_numbers(rows, numbers, shape_cols, header, path).astype(np.float32)
    head = eye = None
    if HEAD_COLUMNS[0] in index:
        head = _parse_numbers(rows, numbers, [index[n] for n in HEAD_COLUMNS], header, path).astype(np.float32)
    if EYE_COLUMNS[0] in index:
        eye = _parse_numbers(rows, numbers, [index[n] for n in EYE_COLUMNS], header, path)
        eye = eye.reshape(-1, 2, 3).astype(np.float32)
    times = stamps - stamps[0]
    if len(times) < 2:
        raise InputError(f"{path}: all {keep.size} time stamps are equal; expected increasing Timecodes")
    fps = (len(times) - 1) / times[-1]
    return Performance(weights=weights, names=LIVE_LINK_SHAPES, times=times, fps=float(fps),
                       source=take_name(path), head_rotation=head, eye_rotation=eye,
                       skipped_rows=int(no_face + np.count_nonzero(~keep)))


_FINGERPRINTS: "weakref.WeakKeyDictionary[FaceRig, str]" = weakref.WeakKeyDictionary()


def _fingerprint(rig: FaceRig) -> str:
    """The rig's fingerprint, hashed once per rig object (ICT's bases are ~50 MB)."""
    if rig not in _FINGERPRINTS:
        _FINGERPRINTS[rig] = rig.fingerprint()
    return _FINGERPRINTS[rig]


def map_to_rig(perf: Performance, rig: FaceRig) -> Performance:
    """Channels in ``rig.expression_names`` order; zeros where the take lacks a channel.

    A side-less source shape the rig splits (``BrowInnerUp`` → ``browInnerUp_L``/``_R``) feeds both
    halves; source channels the rig lacks go to ``dropped``, rig channels without data to ``absent``.
    """
    pairs, dropped = map_onto_rig(perf.names, rig.expression_names)
    weights = np.zeros((perf.n_frames, rig.n_expressions), dtype=np.float32)
    fed = np.zeros(rig.n_expressions, dtype=bool)
    for col, channel in pairs:
        weights[:, channel] = perf.weights[:, col]
        fed[channel] = True
    absent = tuple(n for n, f in zip(rig.expression_names, fed) if not f)
    return dataclasses.replace(perf, weights=weights, names=tuple(rig.expression_names),
                               rig_fingerprint=_fingerprint(rig), dropped=perf.dropped + tuple(dropped),
                               absent=absent)


def import_take(path: Path | str, rig: FaceRig, fps: float = 30.0) -> Performance:
    """Read a Live Link CSV, clamp weights into [0, 1] (counted), resample to ``fps``, map onto ``rig``."""
    raw = clamp_weights(read_live_link_csv(path))
    return map_to_rig(raw.resample(fps), rig)


def load_shared_takes(root: Path | str, rig: FaceRig, fps: float = 30.0) -> list[Performance]:
    """Every ``*.csv`` under ``root`` (recursively, sorted by path), imported with ``import_take``."""
    root = Path(root)
    paths = sorted(root.rglob("*.csv"))
    if not paths:
        raise InputError(f"no Live Link CSV files under {str(root)!r}")
    return [import_take(p, rig, fps) for p in paths]
