"""Training data for the motion model: real takes × identities from the rig prior, padded batches.

Performances come from Live Link CSV folders (``perf.livelink.load_shared_takes``) or from
performance files (``.npz`` written by ``augment perf import`` / ``augment fit``); identities are
drawn from the rig prior N(0, I) for every batch. Ground truth is the rig's own evaluation, so the
network's targets are ``identity @ identity_coeffs + weights @ expression_coeffs`` (``OutputSpace``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import torch

from ...errors import InputError, RigMismatchError
from ...perf.livelink import load_shared_takes, map_to_rig
from ...perf.performance import Performance, load_performances, random_window, split_by_take
from ...rig.model import FaceRig
from .window_aug import WindowAugmentation, augmented_window, mirror_permutation


@dataclass(frozen=True)
class Batch:
    """Padded windows (padding at the end) with one identity each. Numpy, float32."""

    weights: np.ndarray
    """(B, T, E) blend weights, zero at padded frames."""
    times: np.ndarray
    """(B, T) seconds from each window's first frame (padded frames continue the frame rate)."""
    padding: np.ndarray
    """(B, T) bool, True at padded frames."""
    identity: np.ndarray
    """(B, K) identity weights of the rig prior."""
    time_shift: np.ndarray | None = None
    """(B,) seconds added to the decoder's output times (training augmentation), or None."""

    @property
    def lengths(self) -> np.ndarray:
        return (~self.padding).sum(1)

    def to_torch(self, device: torch.device | str) -> dict[str, torch.Tensor]:
        names = ("weights", "times", "padding", "identity") + (("time_shift",) if self.time_shift is not None else ())
        return {k: torch.from_numpy(getattr(self, k)).to(device) for k in names}


def load_takes(sources: Sequence[str | Path], rig: FaceRig, fps: float) -> list[Performance]:
    """Takes from CSV folders (recursively) and/or performance ``.npz`` files, mapped onto ``rig``.

    Performance files that record another rig's fingerprint are refused (``RigMismatchError``).
    """
    takes: list[Performance] = []
    for src in sources:
        path = Path(src)
        if path.is_dir():
            takes += load_shared_takes(path, rig, fps)
        elif path.suffix == ".npz" and path.is_file():
            for perf in load_performances(path):
                if perf.rig_fingerprint not in (None, rig.fingerprint()):
                    raise RigMismatchError(f"performance file {str(path)!r} (take {perf.source!r}) was made for rig "
                                           f"{perf.rig_fingerprint}, not {rig.name!r} ({rig.fingerprint()})")
                takes.append(map_to_rig(perf.resample(fps), rig))
        else:
            raise InputError(f"performances: {str(path)!r} is neither a folder of Live Link CSVs nor a .npz file")
    if not takes:
        raise InputError(f"performances: no takes found in {[str(s) for s in sources]}")
    return takes


def split_takes(takes: Sequence[Performance], validation: Sequence[str], min_frames: int
                ) -> tuple[list[Performance], list[Performance]]:
    """(train, validation) by whole take; takes shorter than ``min_frames`` are left out of both."""
    train, val = split_by_take(list(takes), list(validation))
    train = [p for p in train if p.n_frames >= min_frames]
    val = [p for p in val if p.n_frames >= min_frames]
    if not train or not val:
        raise InputError(f"validation_takes {list(validation)}: need at least one take of ≥ {min_frames} frames "
                         f"on each side, got {len(train)} training and {len(val)} validation takes")
    return train, val


def pad_windows(windows: Sequence[Performance], identity: np.ndarray) -> Batch:
    """Stack windows of any lengths into one padded ``Batch``; identity: (B, K)."""
    t_max = max(w.n_frames for w in windows)
    b, e = len(windows), windows[0].weights.shape[1]
    weights = np.zeros((b, t_max, e), np.float32)
    times = np.zeros((b, t_max), np.float32)
    padding = np.ones((b, t_max), bool)
    for i, w in enumerate(windows):
        n = w.n_frames
        weights[i, :n] = w.weights
        t = w.times - w.times[0]
        times[i, :n] = t
        times[i, n:] = t[-1] + np.arange(1, t_max - n + 1) / w.fps
        padding[i, :n] = False
    return Batch(weights, times, padding, np.asarray(identity, np.float32))


def sample_batch(takes: Sequence[Performance], rng: np.random.Generator, batch_size: int, min_frames: int,
                 max_frames: int, n_identity: int, time_shift_max_s: float = 0.0, identity_scale: float = 1.0,
                 aug: WindowAugmentation | None = None) -> Batch:
    """Random windows (takes drawn in proportion to their length), varied by ``aug`` when it is active,
    with prior identities N(0, identity_scale² I) and, when ``time_shift_max_s`` > 0, time shifts
    uniform in [0, time_shift_max_s]."""
    frames = np.array([p.n_frames for p in takes], float)
    picks = rng.choice(len(takes), size=batch_size, p=frames / frames.sum())
    if aug is not None and aug.active:
        mirror = mirror_permutation(takes[0].names)
        windows = [augmented_window(takes[i], rng, min_frames, max_frames, aug, mirror, takes) for i in picks]
    else:
        windows = [random_window(takes[i], rng, min_frames, max_frames) for i in picks]
    batch = pad_windows(windows, identity_scale * rng.standard_normal((batch_size, n_identity)))
    if time_shift_max_s > 0:
        shift = rng.uniform(0.0, time_shift_max_s, batch_size).astype(np.float32)
        batch = Batch(batch.weights, batch.times, batch.padding, batch.identity, shift)
    return batch


def validation_set(takes: Sequence[Performance], rng: np.random.Generator, n_windows: int, n_identities: int,
                   frames: int, n_identity: int, identity_scale: float = 1.0) -> list[Batch]:
    """Fixed held-out set: ``n_windows`` windows of ``frames`` frames (evenly spread over the takes)
    × ``n_identities`` prior identities (N(0, identity_scale² I)); one batch per identity."""
    windows: list[Performance] = []
    for i in range(n_windows):
        take = takes[i % len(takes)]
        length = min(frames, take.n_frames)
        slots = max(1, -(-n_windows // len(takes)))
        start = int(round((take.n_frames - length) * ((i // len(takes)) + 0.5) / slots))
        windows.append(take.window(start, length))
    return identity_batches(windows, identity_scale * rng.standard_normal((n_identities, n_identity)))


def identity_batches(windows: Sequence[Performance], identities: np.ndarray) -> list[Batch]:
    """Every window × every identity: one padded batch of ``windows`` per row of ``identities`` (N, K)."""
    return [pad_windows(windows, np.repeat(identities[j:j + 1], len(windows), axis=0)) for j in range(len(identities))]
