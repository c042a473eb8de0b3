"""Eyes turned from the decoded motion's eyeLook weights (``performance.eye_rotation``), on rigs whose
eyeLook shapes move only the lids (``rig.eye_rotation.needs_eye_rotation``: ICT).

The weights are the ones that describe the output meshes: the weight layer's (``bounded``/``dynamics``
on), else the take's own for ``decoder: rig`` (the meshes are the rig evaluated at them), else the
least-squares fit of the decoded meshes that the weight layer starts from (``weight_layer.solve_normal``),
so the eyes turn the way the decoded lids look. The layer runs last in the motion decode; the rig's
expression shapes do not move the eyeballs, so the turn is orthogonal to every shape and a later fit
of the meshes reads the same weights.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..rig.eye_rotation import needs_eye_rotation, turn_eyes
from ..rig.model import FaceRig
from .weight_layer import normal_matrix, projections, solve_normal


def apply_eye_rotation(rig: FaceRig, vertices: np.ndarray, rest: np.ndarray, weights: np.ndarray | None,
                       weights_from: str) -> tuple[np.ndarray, dict[str, Any] | None]:
    """((T, V, 3) meshes with the eyes turned, meta.json record) for (T, V, 3) ``vertices`` about the
    (V, 3) ``rest`` face; ``weights`` (T, E) with where they came from (``weights_from``), or None to
    fit them from the meshes. Rigs that do not need it get the meshes back as they are and None."""
    if not needs_eye_rotation(rig):
        return vertices, None
    if weights is None:
        weights, weights_from = solve_normal(normal_matrix(rig), projections(rig, vertices, rest)), "fitted"
    return turn_eyes(rig, vertices, weights, weights_from)
