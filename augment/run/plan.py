"""Per-sequence sampling: everything random about sequence i, drawn from generators of (seed, i).

``plan_sequence`` is pure numpy: no model, no renderer. Its result is the whole recipe for one
sequence, so re-planning the same (recipe, index) gives the same sequence anywhere.
"""

from __future__ import annotations

import glob
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import InputError, quoted, quoted_path
from ..perf.performance import Performance, load_performances
from ..recipe.schema import Recipe
from ..rig.model import FaceRig
from ..sampling.blinks import BlinkTrack, load_blink_statistics, sample_blinks
from ..sampling.expression_hold import sample_hold
from ..sampling.head_pose import HeadPoseProcess
from ..sampling.segments import segment_starts
from ..sampling.seeds import sequence_rng, sequence_seed
from .blink_layer import blink_summary

GENERATED = ("sample", "interpolate", "keyframes")
"""Sources whose motion the model makes up (and so gets ``performance.blinks``, ``bounded``, ``dynamics``);
``take`` reconstructs a real one."""


@dataclass(frozen=True, eq=False)
class PerformanceChoice:
    """How the sequence's motion code is made."""

    source: str
    """``sample``, ``take`` or ``interpolate``."""
    z_perf: np.ndarray | None = None
    """(S, D) codes drawn from the z_perf Gaussian, one per segment (``sample``)."""
    segment_starts: tuple[float, ...] = (0.0,)
    """Start time of each decoded window (``augment.motion.apps.chain``): one segment unless the sequence is
    longer than the motion model's training window."""
    segment_overlap_s: float = 0.0
    """Cross-fade length between segments, seconds."""
    windows: tuple[Performance, ...] = ()
    """One (``take``) or two (``interpolate``) real take windows at the sequence's frame times."""
    window_starts: tuple[float, ...] = ()
    """Start time of each window in its take, seconds."""
    alpha: float = 0.0
    """``interpolate``: z_perf = (1 - alpha) * code(window 0) + alpha * code(window 1)."""
    keyframe_every: int = 0
    """``keyframes``: spacing of the observed key-frames."""
    projection_steps: int = 0
    """``keyframes``: optimiser steps of the projection."""
    blinks: BlinkTrack | None = None
    """Blinks drawn for generated motion (``performance.blinks``), applied after decoding; None keeps the decoded eyelids."""
    bounded: bool = False
    """Generated motion fitted to bounded expression weights after decoding (``performance.bounded``)."""
    dynamics: bool = False
    """Generated motion brought to the real per-channel dynamics after decoding (``performance.dynamics``)."""
    eye_rotation: bool = False
    """Eyeballs turned by the eyeLook weights after decoding, on rigs that need it (``performance.eye_rotation``)."""
    hold: np.ndarray | None = None
    """(E,) expression weights held over the motion (``performance.expression_hold``), None: no hold."""
    hold_record: dict[str, Any] | None = None
    """What was held (kind, amplitude, asymmetry), for meta.json."""


@dataclass(frozen=True, eq=False)
class SequencePlan:
    """Everything sampled for one sequence (arrays float64 unless noted)."""

    index: int
    seed: int
    """Informative 63-bit id of (root seed, index)."""
    fps: float
    times: np.ndarray
    """(T,) seconds from the first frame."""
    identity_weights: np.ndarray | None
    """(K,) rig-prior identity weights (``identity.source: prior``), else None."""
    z_id: np.ndarray | None
    """(D,) identity code drawn from the z_id Gaussian (``identity.source: gaussian``), else None."""
    performance: PerformanceChoice
    head_pose: np.ndarray
    """(T, 4, 4) rigid head transforms about the face centre."""
    scene_params: dict[str, Any] = field(default_factory=dict)
    """Scene template and randomised scene values (filled by the scene stage)."""

    @property
    def n_frames(self) -> int:
        return int(self.times.shape[0])

    def summary(self) -> dict[str, Any]:
        """JSON-ready description for the manifest and meta.json."""
        perf = self.performance
        return {
            "id": self.index, "seed": self.seed, "n_frames": self.n_frames, "fps": self.fps,
            "duration_s": float(self.times[-1]) if self.n_frames else 0.0,
            "identity": {"source": "prior" if self.identity_weights is not None else "gaussian"},
            "performance": {"source": perf.source, "takes": [w.source for w in perf.windows],
                            "window_starts_s": list(perf.window_starts), "alpha": perf.alpha,
                            "keyframe_every": perf.keyframe_every or None,
                            "segment_starts_s": list(perf.segment_starts),
                            "blinks": blink_summary(perf.blinks, self.times), "expression_hold": perf.hold_record},
            "scene": self.scene_params,
        }


def load_takes(recipe: Recipe, rig: FaceRig, base: Path) -> list[Performance]:
    """The recipe's ``performance.takes`` (CSV or .npz, globs; relative to ``base``) mapped onto ``rig``."""
    from ..perf.livelink import import_take, map_to_rig

    takes: list[Performance] = []
    for p in take_paths(recipe.performance.takes, base):
        if p.endswith(".csv"):
            takes.append(import_take(p, rig, fps=60.0))
        else:
            takes.extend(map_to_rig(t, rig) if t.names != rig.expression_names else t for t in load_performances(p))
    return takes


def take_paths(patterns: Sequence[str], base: Path) -> list[str]:
    """The files ``performance.takes`` names (globs expanded, relative to ``base``); InputError for a
    pattern that matches nothing and for a file that is neither .csv nor .npz."""
    out: list[str] = []
    for pattern in patterns:
        full = pattern if Path(pattern).is_absolute() else str(base / pattern)
        paths = sorted(glob.glob(full)) or ([full] if Path(full).exists() else [])
        if not paths:
            raise InputError(f"performance.takes: {quoted(pattern)} matches no file (looked in {quoted_path(base)})")
        for p in paths:
            if not p.endswith((".csv", ".npz")) or not Path(p).is_file():
                raise InputError(f"performance.takes: {quoted(p)} is neither a Live Link .csv nor a performance .npz file")
        out.extend(paths)
    return out


def _window(takes: Sequence[Performance], rng: np.random.Generator, times: np.ndarray, fps: float,
            exclude: int | None = None) -> tuple[int, Performance, float]:
    """A random take (long enough) and a window of it sampled at ``times`` (T,) by interpolation."""
    need = float(times[-1])
    ok = [i for i, t in enumerate(takes) if t.duration >= need and i != exclude]
    if not ok:
        ok = [i for i, t in enumerate(takes) if t.duration >= need]
    if not ok:
        longest = max(t.duration for t in takes)
        raise InputError(f"performance.takes: no take lasts {need:.2f} s (longest {longest:.2f} s); "
                         "shorten timing.duration_s")
    i = int(ok[rng.integers(len(ok))])
    take = takes[i]
    start = float(rng.uniform(0.0, take.duration - need))
    weights = np.stack([np.interp(start + times, take.times, take.weights[:, e])
                        for e in range(take.weights.shape[1])], axis=1).astype(np.float32)
    window = Performance(weights=weights, names=take.names, times=np.asarray(times, np.float64), fps=fps,
                         source=take.source, rig_fingerprint=take.rig_fingerprint)
    return i, window, start


def sequence_timing(recipe: Recipe, index: int) -> tuple[float, np.ndarray]:
    """(fps, frame times (T,) in seconds) of sequence ``index``: the first draw of its timing stream."""
    rng = sequence_rng(recipe.seed, index, "timing")
    fps = float(recipe.timing.fps.sample(rng))
    duration = float(recipe.timing.duration_s.sample(rng))
    n = max(2, int(round(duration * fps)))
    return fps, np.arange(n, dtype=np.float64) / fps


def motion_source(recipe: Recipe, index: int) -> str:
    """Sequence ``index``'s ``performance.source`` (sample, take, interpolate, keyframes): the first draw
    of its performance stream, as ``plan_sequence`` makes it, without the rest of the plan."""
    return str(recipe.performance.source.sample(sequence_rng(recipe.seed, index, "performance")))


def plan_sequence(recipe: Recipe, index: int, rig: FaceRig, takes: Sequence[Performance],
                  latents: dict[str, Any] | None, window_s: float | None = None) -> SequencePlan:
    """Sample sequence ``index`` of ``recipe``: timing, identity, performance, head pose.

    ``window_s``: the motion model's training window; a longer sequence is planned as segments of
    it (``motion.chain``), each with its own code. None (rig decoding): one segment.
    """
    seed = recipe.seed
    fps, times = sequence_timing(recipe, index)
    n = times.shape[0]
    overlap = recipe.performance.chain_overlap_s
    starts = (0.0,) if window_s is None else tuple(float(x) for x in segment_starts(float(times[-1]), window_s, overlap, fps))
    chain = {"segment_starts": starts, "segment_overlap_s": overlap if len(starts) > 1 else 0.0}

    rng_i = sequence_rng(seed, index, "identity")
    ident, z_id = None, None
    if recipe.identity.source == "prior":
        ident = rng_i.standard_normal(rig.n_identity) * recipe.identity.temperature
    else:
        z_id = _gaussian(latents, "z_id").sample(rng_i, 1, recipe.identity.temperature)[0]

    rng_p = sequence_rng(seed, index, "performance")
    source = str(recipe.performance.source.sample(rng_p))  # the first draw: motion_source repeats it
    if source == "sample":
        # one code per segment; the first is the draw a one-segment sequence has always had
        perf = PerformanceChoice("sample", z_perf=_gaussian(latents, "z_perf").sample(
            rng_p, len(starts), recipe.performance.temperature), **chain)
    elif source in ("take", "keyframes"):
        _, w, start = _window(takes, rng_p, times, fps)
        spec = recipe.performance
        perf = PerformanceChoice(source, windows=(w,), window_starts=(start,), keyframe_every=spec.keyframe_every,
                                 projection_steps=spec.projection_steps, **chain)
    else:
        i, w0, s0 = _window(takes, rng_p, times, fps)
        _, w1, s1 = _window(takes, rng_p, times, fps, exclude=i)
        perf = PerformanceChoice("interpolate", windows=(w0, w1), window_starts=(s0, s1),
                                 alpha=float(rng_p.uniform(0.0, 1.0)), **chain)

    if recipe.performance.blinks and window_s is not None and source in GENERATED:
        perf = replace(perf, blinks=sample_blinks(_blink_statistics(), sequence_rng(seed, index, "blinks"), times))
    if window_s is not None and source in GENERATED:
        perf = replace(perf, bounded=recipe.performance.bounded, dynamics=recipe.performance.dynamics)
    if recipe.performance.eye_rotation:
        perf = replace(perf, eye_rotation=True)
    hold = recipe.performance.expression_hold
    drawn = sample_hold(rig.expression_names, sequence_rng(seed, index, "expression"), hold.probability,
                        hold.amplitude, hold.open_share, hold.asymmetry)
    if drawn is not None:
        perf = replace(perf, hold=drawn[0], hold_record=drawn[1])
    hp = recipe.head_pose
    rot, trans = HeadPoseProcess(hp.rotation_std_deg, (0.0, 0.0, 0.0), hp.translation_std_m,
                                 hp.timescale_s).sample(sequence_rng(seed, index, "head_pose"), times)
    pose = np.tile(np.eye(4), (n, 1, 1))
    pose[:, :3, :3], pose[:, :3, 3] = rot, trans
    return SequencePlan(index, sequence_seed(seed, index), fps, times, ident, z_id, perf, pose)


@lru_cache(maxsize=1)
def _blink_statistics() -> Any:
    return load_blink_statistics()


def _gaussian(latents: dict[str, Any] | None, name: str) -> Any:
    if not latents or name not in latents:
        raise InputError(f"the motion checkpoint has no fitted {name} Gaussian; use a checkpoint trained "
                         f"with latents or another source")
    return latents[name]
