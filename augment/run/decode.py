"""Motion decode stage: a ``SequencePlan`` → mesh sequence, through the motion model or the rig."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..rig.model import FaceRig
from .plan import SequencePlan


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
    """(D,) float32 performance code (None when the rig evaluated the meshes)."""
    weights: np.ndarray | None
    """(T, E) float32 source blend weights (``take``/``keyframes``; the α-blend for ``interpolate``), else None."""


def source_weights(plan: SequencePlan) -> np.ndarray | None:
    """(T, E) blend weights of the plan's take window(s) (α-blended for ``interpolate``), else None."""
    w = [win.weights for win in plan.performance.windows]
    if not w:
        return None
    return w[0] if len(w) == 1 else (1 - plan.performance.alpha) * w[0] + plan.performance.alpha * w[1]


def decode_plan(plan: SequencePlan, rig: FaceRig, checkpoint: Any) -> DecodedSequence:
    """Codes for the plan's identity and performance, decoded at the plan's frame times.

    ``keyframes``: the take on this identity is observed only at every k-th frame, and the codes
    are found by projection (``motion.edit_project.project``); the model fills the frames between.
    """
    from ..motion.edit import decode, encode_identities, encode_performance, rest_face
    from ..motion.edit_project import ProjectionConfig, keyframe_mask, project

    model, perf = checkpoint.model, plan.performance
    if plan.identity_weights is not None:
        z_id = encode_identities(model, plan.identity_weights)[0]
        rest = rig.evaluate(plan.identity_weights, None)
    else:
        z_id = np.asarray(plan.z_id, np.float32)
        rest = rest_face(model, z_id)
    weights = source_weights(plan)
    if perf.source == "sample":
        z_perf = np.asarray(perf.z_perf, np.float32)
    elif perf.source == "keyframes":
        mask = keyframe_mask(plan.n_frames, perf.keyframe_every)
        target = rig.evaluate(plan.identity_weights, weights)  # (T, V, 3) the take on this face
        target[~mask] = np.nan  # only the key-frames are observed
        found = project(model, rig, target, plan.times, frame_mask=mask, latents=checkpoint.latents,
                        config=ProjectionConfig(steps=perf.projection_steps),
                        identity_weights=plan.identity_weights, weights=np.where(mask[:, None], weights, np.nan))
        z_id, z_perf = found.z_id, found.z_perf
    else:
        codes = [encode_performance(model, w.weights, plan.times) for w in perf.windows]
        z_perf = codes[0] if len(codes) == 1 else (1 - perf.alpha) * codes[0] + perf.alpha * codes[1]
    vertices = decode(model, z_id, z_perf, plan.times)
    return DecodedSequence(vertices=vertices, rest=np.asarray(rest, np.float32), z_id=np.asarray(z_id, np.float32),
                           z_perf=np.asarray(z_perf, np.float32),
                           weights=None if weights is None else np.asarray(weights, np.float32))


def evaluate_plan(plan: SequencePlan, rig: FaceRig) -> DecodedSequence:
    """``decoder: rig``: the meshes straight from the rig, identity weights × take blend weights."""
    weights = source_weights(plan)
    if weights is None or plan.identity_weights is None:
        raise ValueError("rig evaluation needs take weights and prior identity weights")
    vertices = rig.evaluate(plan.identity_weights[None], weights)  # (T, V, 3)
    return DecodedSequence(vertices=vertices, rest=rig.evaluate(plan.identity_weights, None), z_id=None, z_perf=None,
                           weights=np.asarray(weights, np.float32))
