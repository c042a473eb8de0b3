"""The 4D motion model (Chandran et al., SCA 2022): identity and performance codes → mesh sequences.

Main entry points: ``MotionConfig`` / ``MotionModel`` / ``SimpleModel`` (``build_model``),
``load_checkpoint`` / ``resolve_checkpoint`` (``"builtin"`` and ``"ict"`` name the checkpoints
shipped for those rigs), ``Gaussian`` (latent distributions stored with a checkpoint), ``TrainConfig`` and
``train_run`` (what ``augment train`` runs).
"""

from .checkpoint import Checkpoint, load_checkpoint, resolve_checkpoint, save_checkpoint
from .latents import Gaussian
from .loop import train_run
from .model import MotionConfig, MotionModel
from .simple import SimpleModel, build_model
from .train import TrainConfig

__all__ = ["Checkpoint", "Gaussian", "MotionConfig", "MotionModel", "SimpleModel", "TrainConfig", "build_model",
           "load_checkpoint", "resolve_checkpoint", "save_checkpoint", "train_run"]
