"""Motion decode stage: a ``SequencePlan`` → mesh sequence through the motion model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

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
    """(T, E) float32 source blend weights (``take``; the α-blend for ``interpolate``), else None."""


@torch.no_grad()
def decode_plan(plan: SequencePlan, rig: FaceRig, model: torch.nn.Module) -> DecodedSequence:
    """Encode the plan's identity and performance, decode at the plan's frame times."""
    space = model.space
    if plan.identity_weights is not None:
        ident = torch.as_tensor(plan.identity_weights, dtype=torch.float32)[None]  # (1, K)
        neutral_coeffs = ident @ space.identity_coeffs  # (1, C)
        z_id = model.encode_identity(neutral_coeffs)
        rest = rig.evaluate(plan.identity_weights, None)
    else:
        z_id = torch.as_tensor(plan.z_id, dtype=torch.float32)[None]
        rest = None
    times = torch.as_tensor(plan.times, dtype=torch.float32)[None]  # (1, T)
    perf = plan.performance
    weights = None
    if perf.source == "sample":
        z_perf = torch.as_tensor(perf.z_perf, dtype=torch.float32)[None]
    else:
        codes = [model.encode_performance(torch.as_tensor(w.weights)[None], times) for w in perf.windows]
        z_perf = codes[0] if len(codes) == 1 else (1 - perf.alpha) * codes[0] + perf.alpha * codes[1]
        weights = source_weights(plan)
    vertices = model.decode(z_id, z_perf, times)[0].float().numpy()  # (T, V, 3)
    if rest is None:
        # A sampled z_id has no rig weights: its rest face is the decode of the neutral performance
        # (all blend weights zero) under that identity.
        neutral = model.encode_performance(torch.zeros(1, 2, rig.n_expressions), times[:, :2])
        rest = model.decode(z_id, neutral, times[:, :1])[0, 0].float().numpy()
    return DecodedSequence(vertices=vertices, rest=np.asarray(rest, np.float32),
                           z_id=z_id[0].float().numpy(), z_perf=z_perf[0].float().numpy(),
                           weights=None if weights is None else np.asarray(weights, np.float32))


def source_weights(plan: SequencePlan) -> np.ndarray | None:
    """(T, E) blend weights of the plan's take window(s) (α-blended for ``interpolate``), else None."""
    w = [win.weights for win in plan.performance.windows]
    if not w:
        return None
    return w[0] if len(w) == 1 else (1 - plan.performance.alpha) * w[0] + plan.performance.alpha * w[1]


def evaluate_plan(plan: SequencePlan, rig: FaceRig) -> DecodedSequence:
    """``decoder: rig``: the meshes straight from the rig, identity weights × take blend weights."""
    weights = source_weights(plan)
    if weights is None or plan.identity_weights is None:
        raise ValueError("rig evaluation needs take weights and prior identity weights")
    vertices = rig.evaluate(plan.identity_weights[None], weights)  # (T, V, 3)
    return DecodedSequence(vertices=vertices, rest=rig.evaluate(plan.identity_weights, None), z_id=None, z_perf=None,
                           weights=np.asarray(weights, np.float32))
