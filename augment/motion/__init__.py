"""The 4D motion model (Chandran et al., SCA 2022): identity and performance codes → mesh sequences.

Three parts, imported on demand so that a worker that only decodes never loads the trainer:
``network`` (the models), ``training`` (config, loop, checkpoints) and ``apps`` (what a trained model
is used for). Main entry points are re-exported lazily: ``MotionConfig`` / ``MotionModel`` /
``SimpleModel`` (``build_model``), ``load_checkpoint`` / ``resolve_checkpoint``, ``Gaussian``,
``TrainConfig`` and ``train_run``.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Checkpoint": "training.checkpoint", "load_checkpoint": "training.checkpoint",
    "resolve_checkpoint": "training.checkpoint", "save_checkpoint": "training.checkpoint",
    "Gaussian": "training.latents", "train_run": "training.loop", "TrainConfig": "training.train",
    "MotionConfig": "network.model", "MotionModel": "network.model",
    "SimpleModel": "network.simple", "build_model": "network.simple",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'augment.motion' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
