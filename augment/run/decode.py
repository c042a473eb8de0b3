"""Motion decode stage: a ``SequencePlan`` → mesh sequence, through the motion model or the rig."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..rig.model import FaceRig
from .blink_layer import apply_blinks
from .eye_layer import apply_eye_rotation
from .plan import SequencePlan
from .weight_layer import apply_weight_layer, dynamics_filter, weight_summary


@dataclass(frozen=True, eq=False)
class DecodedSequence:
    """The geometry of one sequence in rig space (metres)."""

    vertices: np.ndarray
    """(T, V, 3) float32 decoded meshes."""
    rest: np.ndarray
    """(V, 3) float32 neutral face of the identity (for materials and the face anchor)."""
    z_id: np.ndarray | None
    """(D,) float32 identity code (None when the rig evaluated the meshes)."""
    z_perf: np.ndarray | None
    """(S, D) float32 performance codes, one per segment (None when the rig evaluated the meshes)."""
    weights: np.ndarray | None
    """(T, E) float32 source blend weights (``take``/``keyframes``; the α-blend for ``interpolate``), else None;
    with a held expression, plus the hold, clipped to [0, 1]."""
    weight_layer: dict[str, Any] | None = None
    """What ``performance.bounded``/``dynamics`` did (``weight_layer.weight_summary``), None when off."""
    eye_rotation: dict[str, Any] | None = None
    """How ``performance.eye_rotation`` turned the eyes (``rig.eye_rotation.turn_eyes``), None when it did not."""


def source_weights(plan: SequencePlan) -> np.ndarray | None:
    """(T, E) blend weights of the plan's take window(s) (α-blended for ``interpolate``), else None."""
    w = [win.weights for win in plan.performance.windows]
    if not w:
        return None
    return w[0] if len(w) == 1 else (1 - plan.performance.alpha) * w[0] + plan.performance.alpha * w[1]


def held(weights: np.ndarray, hold: np.ndarray | None) -> np.ndarray:
    """(T, E) ``weights`` with the (E,) held expression added, clipped to [0, 1] (as they are without one)."""
    if hold is None:
        return weights
    return np.clip(np.asarray(weights, np.float64) + np.asarray(hold, np.float64)[None, :], 0.0, 1.0)


def decode_plan(plan: SequencePlan, rig: FaceRig, checkpoint: Any) -> DecodedSequence:
    """Codes for the plan's identity and performance, decoded at the plan's frame times.

    A sequence longer than the model's training window has several segments
    (``sampling.segments``), each with its own performance code: drawn (``sample``), encoded from
    its part of the take window(s) (``take``, ``interpolate``) or projected onto its key-frames
    (``keyframes``); ``motion.chain.decode_segments`` cross-fades them.
    """
    from ..motion.apps.chain import decode_segments, segment_codes
    from ..motion.apps.edit import encode_identities, rest_face

    model, perf = checkpoint.inference, plan.performance
    starts = np.asarray(perf.segment_starts, np.float64)
    if plan.identity_weights is not None:
        z_id = encode_identities(model, plan.identity_weights)[0]
        rest = rig.evaluate(plan.identity_weights, None)
    else:
        z_id = np.asarray(plan.z_id, np.float32)
        rest = rest_face(model, z_id, checkpoint.window_s)
    weights = source_weights(plan)
    if perf.source == "sample":
        z_perf = np.asarray(perf.z_perf, np.float32)
    elif perf.source == "keyframes":
        z_id, z_perf = _keyframe_codes(plan, rig, checkpoint, weights, starts)
    else:
        codes = [segment_codes(model, w.weights, plan.times, starts, checkpoint.window_s) for w in perf.windows]
        z_perf = codes[0] if len(codes) == 1 else (1 - perf.alpha) * codes[0] + perf.alpha * codes[1]
    vertices = decode_segments(model, z_id, z_perf, plan.times, starts, checkpoint.window_s, perf.segment_overlap_s)
    vertices, layer, eyes = _layers(plan, rig, vertices, rest)
    return DecodedSequence(vertices=vertices, rest=np.asarray(rest, np.float32), z_id=np.asarray(z_id, np.float32),
                           z_perf=np.asarray(z_perf, np.float32),
                           weights=None if weights is None else np.asarray(held(weights, perf.hold), np.float32),
                           weight_layer=layer,
                           eye_rotation=eyes)


def _layers(plan: SequencePlan, rig: FaceRig, vertices: np.ndarray, rest: np.ndarray
            ) -> tuple[np.ndarray, dict[str, Any] | None, dict[str, Any] | None]:
    """(T, V, 3) decoded meshes through the blink, weight and eye layers, with the latter two's records.
    The eyes turn by the weight layer's weights, or by a fit of the meshes when it is off (the
    take's weights describe the take, not the model's reconstruction of it)."""
    perf = plan.performance
    if perf.blinks is not None:
        vertices = apply_blinks(rig, vertices, rest, plan.times, perf.blinks)
    layer, fitted = None, None
    if perf.bounded or perf.dynamics or perf.hold is not None:
        dyn = dynamics_filter(rig) if perf.dynamics else None
        bounded = perf.bounded or perf.hold is not None  # a held smile on top of a take stays inside [0, 1]
        result = apply_weight_layer(rig, vertices, rest, bounded, dyn, plan.fps, perf.hold)
        vertices, layer, fitted = result.vertices, weight_summary(result, bounded, dyn), result.weights
    eyes = None
    if perf.eye_rotation:
        vertices, eyes = apply_eye_rotation(rig, vertices, rest, fitted, "weight_layer")
    return vertices, layer, eyes


def _keyframe_codes(plan: SequencePlan, rig: FaceRig, checkpoint: Any, weights: np.ndarray, starts: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(z_id (D,), z_perf (S, D)) projected onto the take on this identity, seen only at every k-th
    frame (``motion.apps.project_portable``: the same codes on every CPU, for either model kind).
    Segments after the first keep the first one's z_id, so the sequence has one identity code."""
    from dataclasses import replace

    from ..motion.apps.edit_project import ProjectionConfig, initial_codes, keyframe_mask
    from ..motion.apps.project_portable import project_portable
    from ..sampling.segments import segment_frames

    perf = plan.performance
    mask = keyframe_mask(plan.n_frames, perf.keyframe_every)
    target = rig.evaluate(plan.identity_weights, weights)  # (T, V, 3) the take on this face
    target[~mask] = np.nan  # only the key-frames are observed
    observed = np.where(mask[:, None], weights, np.nan)
    config = ProjectionConfig(steps=perf.projection_steps)
    model = checkpoint.inference
    z_id, z_perfs = None, []
    for frames in segment_frames(plan.times, starts, checkpoint.window_s):
        args = (model, rig, target[frames], plan.times[frames], mask[frames])
        if z_id is None:
            found = project_portable(*args, latents=checkpoint.latents, config=config,
                                     identity_weights=plan.identity_weights, weights=observed[frames])
            z_id = found.z_id
        else:
            _, z_perf0 = initial_codes(*args, np.ones(rig.n_vertices, bool), plan.identity_weights, observed[frames])
            found = project_portable(*args, latents=checkpoint.latents, config=replace(config, optimise_identity=False),
                                     init=(z_id, z_perf0))
        z_perfs.append(found.z_perf)
    return z_id, np.stack(z_perfs)


def evaluate_plan(plan: SequencePlan, rig: FaceRig) -> DecodedSequence:
    """``decoder: rig``: the meshes straight from the rig, identity weights × take blend weights."""
    weights = source_weights(plan)
    if weights is None or plan.identity_weights is None:
        raise ValueError("rig evaluation needs take weights and prior identity weights")
    weights = held(weights, plan.performance.hold)
    vertices = rig.evaluate(plan.identity_weights[None], weights)  # (T, V, 3)
    rest = rig.evaluate(plan.identity_weights, None)
    eyes = None
    if plan.performance.eye_rotation:
        vertices, eyes = apply_eye_rotation(rig, vertices, rest, weights, "source")
    return DecodedSequence(vertices=vertices, rest=rest, z_id=None, z_perf=None,
                           weights=np.asarray(weights, np.float32), eye_rotation=eyes)
