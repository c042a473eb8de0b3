"""Torch evaluation of a ``FaceRig``: a module holding the bases as buffers (CPU or CUDA)."""

from __future__ import annotations

import torch
from torch import nn

from ..errors import InputError
from .model import FaceRig


class RigLayer(nn.Module):
    """Differentiable rig evaluation, equal to ``evaluate_numpy`` within float tolerance.

    Buffers: canonical (V, 3), identity_basis (K, V*3), expression_basis (E, V*3).
    """

    def __init__(self, rig: FaceRig) -> None:
        super().__init__()
        self.n_vertices = rig.n_vertices
        self.register_buffer("canonical", torch.from_numpy(rig.canonical.astype("float32")))
        self.register_buffer("identity_basis", torch.from_numpy(rig.identity_basis.reshape(rig.n_identity, -1).astype("float32")))
        self.register_buffer("expression_basis",
                             torch.from_numpy(rig.expression_basis.reshape(rig.n_expressions, -1).astype("float32")))

    def identity_offsets(self, identity_weights: torch.Tensor) -> torch.Tensor:
        """(..., K) → (..., V, 3) identity offsets from the canonical face."""
        if identity_weights.shape[-1] != self.identity_basis.shape[0]:
            raise InputError(f"identity weights have {identity_weights.shape[-1]} channels, "
                             f"the rig has {self.identity_basis.shape[0]}")
        return (identity_weights @ self.identity_basis).unflatten(-1, (self.n_vertices, 3))

    def expression_offsets(self, expression_weights: torch.Tensor) -> torch.Tensor:
        """(..., E) → (..., V, 3) expression offsets."""
        if expression_weights.shape[-1] != self.expression_basis.shape[0]:
            raise InputError(f"expression weights have {expression_weights.shape[-1]} channels, "
                             f"the rig has {self.expression_basis.shape[0]}")
        return (expression_weights @ self.expression_basis).unflatten(-1, (self.n_vertices, 3))

    def forward(self, identity_weights: torch.Tensor | None, expression_weights: torch.Tensor | None) -> torch.Tensor:
        """(..., K) identity and (..., E) expression weights (broadcasting) → (..., V, 3) vertices."""
        out = self.canonical
        if identity_weights is not None:
            out = out + self.identity_offsets(identity_weights)
        if expression_weights is not None:
            out = out + self.expression_offsets(expression_weights)
        return out
