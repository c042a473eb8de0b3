"""Training loop of the motion model: reconstruction of real-take windows on rig-prior identities.

A run folder holds a checkpoint (``checkpoint.py``) plus ``train_state.safetensors`` / ``train_state.json``
(optimizer moments, step, numpy generator state) so a run resumes exactly where it stopped, and
``val_curve.json`` / ``val_curve.png`` (validation error in mm against step).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Literal, Sequence

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ...errors import InputError
from ...rig.model import FaceRig
from ...rig.torch_rig import RigLayer
from .data import Batch, load_takes, sample_batch, split_takes, validation_set
from .window_aug import WindowAugmentation
from ..network.model import MotionBase, MotionConfig

_REPO_SHARED = Path(__file__).resolve().parents[4] / "shared" / "performances"


def default_performances() -> list[str]:
    """``$AUGMENT_SHARED/performances`` or the ``shared/performances`` folder beside the repository."""
    shared = os.environ.get("AUGMENT_SHARED")
    return [str(Path(shared) / "performances")] if shared else [str(_REPO_SHARED)]


class TrainConfig(BaseModel):
    """Everything a training run depends on (the YAML config maps 1:1 onto it; unknown keys are errors)."""

    model_config = ConfigDict(frozen=True, extra="forbid", use_attribute_docstrings=True)

    rig: str = "builtin"
    """``builtin``, ``ict`` (imported and cached by ``rig.ict``) or a native rig ``.npz``."""
    performances: list[str] = Field(default_factory=default_performances)
    """Folders of Live Link CSVs and/or performance ``.npz`` files (``augment perf import`` / ``augment fit``)."""
    validation_takes: list[str] = ["facial", "MySlate_3_Jason_Millers_iPhone"]
    """Takes held out for validation (matched on the take name); never trained on."""
    fps: float = Field(30.0, gt=0)
    """Every take is resampled to this rate."""
    min_frames: int = Field(30, ge=2)
    """Shortest training window, frames."""
    max_frames: int = Field(120, ge=2)
    """Longest training window, frames."""
    time_shift_max_s: float = Field(0.0, ge=0)
    """Each training window is placed at a random start time U(0, this) seconds (encoder and decoder
    times shifted alike), so that γ(t) up to this + the window length is seen (extrapolation); 0
    turns the augmentation off. Off by default for training from scratch: with it at 12 s the model
    had not yet learned the timing of motion after 900 steps (within-window face error 1.37 mm against
    1.08 mm without it; a still face scores 1.36 mm; built-in head, expressions only,
    benchmarks/motion/motion_layout.json). Switched on to fine-tune a trained model (``init_from``), it keeps
    the accuracy and brings one code's 4× extrapolation into the training range: both shipped
    checkpoints were made that way (their READMEs; BENCHMARKS.md)."""
    mirror_prob: float = Field(0.5, ge=0, le=1)
    """Probability that a training window is mirrored left/right (``…_L`` ↔ ``…_R``, ``…Left`` ↔
    ``…Right`` channels trade values; ``motion.window_aug``). 0: off. With the three augmentations
    (these defaults) the ICT model's face error on the other performer's held-out take fell from
    1.93 to 1.56 mm and rose from 0.39 to 0.45 mm on the training performer's (BENCHMARKS.md).
    Runs begun before the options existed resume only with them off."""
    speed_range: tuple[float, float] = (0.8, 1.25)
    """Each training window is read from its take at a playback speed drawn log-uniformly from this
    range (source frames per output frame, linear interpolation). (1, 1): as captured."""
    gain_std: float = Field(0.2, ge=0)
    """σ of a log-normal gain per training window and channel (weights clipped to [0, 1]): other
    performers' ranges of each blend shape. 0: off."""
    pose_offset_max: float = Field(0.0, ge=0, le=1)
    """Each training window gets a held pose added to every frame, ``u`` × the weights of one frame
    drawn uniformly from the training takes, u ~ U(0, this) per window (sum clipped to [0, 1];
    ``motion.window_aug``): the same motion over another performer's resting face. 0: off. A 2,000-step
    fine-tune of the shipped ICT checkpoint with 0.6 (BENCHMARKS.md): the other performer's take 1.469 →
    1.392 mm over every frame, the training performer's held-out take 0.394 → 0.457; not shipped."""
    loss_emphasis: dict[str, float] = {}
    """Expression shapes whose region weighs more in the training loss, as {shape name: weight ≥ 1},
    e.g. ``{eyeBlink_L: 10, eyeBlink_R: 10}``. Every vertex that a named shape moves by more than 5 % of
    that shape's largest displacement is weighted by its weight (the largest, where several apply), the
    others by 1; the loss stays a mean over vertices (weights normalised to mean 1). Validation and the
    benchmarks stay unweighted. Small regions that move briefly, like the eyelids in a blink, otherwise
    count for little in a mean over the whole mesh (BENCHMARKS.md). Empty: off."""
    identity_scale: float = Field(1.0, ge=0)
    """Standard deviation of the prior identity weights drawn for training and validation windows
    (1: the rig prior). 0 puts every window on the rig's mean face, so that only expressions are
    learned and scored: a diagnostic (``benchmarks/motion/motion_reconstruction.py ablation --zero-identity``)."""
    batch_size: int = Field(16, ge=1)
    """Windows per step, each with its own prior identity."""
    steps: int = Field(2000, ge=1)
    """Optimiser steps in total (a resumed run continues up to this number)."""
    time_budget_min: float | None = Field(None, gt=0)
    """Wall-clock bound in minutes (summed over resumed sessions): the cosine schedule follows
    max(step / steps, elapsed / budget) and training stops when the budget is spent. Makes the run's
    length depend on machine speed, so leave it None where exact reproducibility matters. A resumed
    run may be given a larger budget (or more steps): the schedule then stretches over the new
    length, so the learning rate rises again from where the old schedule had brought it."""
    lr: float = Field(5e-4, gt=0)
    """Peak AdamW learning rate (linear warm-up, cosine decay to 5 %)."""
    warmup_steps: int = Field(100, ge=0)
    """Linear warm-up length."""
    weight_decay: float = Field(0.0, ge=0)
    """AdamW weight decay."""
    grad_clip: float = Field(1.0, gt=0)
    """Gradient-norm clip."""
    seed: int = 0
    """Seeds the weights, the batches and the validation set."""
    val_every: int = Field(100, ge=1)
    """Validate and write the last checkpoint every this many steps."""
    val_windows: int = Field(8, ge=1)
    """Held-out windows, spread evenly over the validation takes, so each take weighs the same
    however long it is (``benchmarks/motion/motion_reconstruction.py eval`` also scores every frame once)."""
    val_identities: int = Field(4, ge=1)
    """Held-out prior identities; the metric covers every window × identity pair."""
    val_frames: int = Field(120, ge=2)
    """Length of each validation window, frames."""
    latent_windows: int = Field(512, ge=2)
    """Training windows whose z_perf the final Gaussian is fitted to."""
    latent_identities: int = Field(512, ge=2)
    """Prior identities whose z_id the final Gaussian is fitted to."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """``auto``: CUDA when available."""
    threads: int | None = Field(None, ge=1)
    """CPU threads for torch (``torch.set_num_threads``); None leaves torch's default."""
    bf16: bool = True
    """bf16 autocast on CUDA (ignored on CPU, where it is slower)."""
    model: MotionConfig = MotionConfig()
    """The network (``kind: simple`` for the ablation baseline)."""
    init_from: str | None = None
    """Start from the weights of this checkpoint (``builtin``, ``ict`` or a run folder) instead of a
    seeded initialisation: fine-tuning, on other takes or with other training options. The network
    is the checkpoint's (``model`` fields given here must agree with it) and it must be for ``rig``;
    the optimiser, schedule, step count and latent Gaussians start afresh."""

    @field_validator("loss_emphasis")
    @classmethod
    def _loss_emphasis(cls, value: dict[str, float]) -> dict[str, float]:
        bad = {k: v for k, v in value.items() if not (math.isfinite(v) and v >= 1)}
        if bad:
            raise ValueError(f"loss_emphasis weights must be finite and >= 1, got {bad}")
        return value

    @field_validator("speed_range")
    @classmethod
    def _speed_range(cls, value: tuple[float, float]) -> tuple[float, float]:
        lo, hi = value
        if not (0 < lo <= hi and math.isfinite(hi)):
            raise ValueError(f"speed_range must be [low, high] with 0 < low <= high, got {list(value)}")
        return value

    def window_augmentation(self) -> WindowAugmentation:
        return WindowAugmentation(self.mirror_prob, tuple(self.speed_range), self.gain_std, self.pose_offset_max)


def resolve_training_rig(spec: str) -> FaceRig:
    from ...rig.resolve import resolve_rig

    return resolve_rig(spec)


def pick_device(choice: str) -> torch.device:
    if choice == "cuda" and not torch.cuda.is_available():
        raise InputError("device: 'cuda' requested but torch sees no CUDA device")
    return torch.device("cuda" if choice == "cuda" or (choice == "auto" and torch.cuda.is_available()) else "cpu")


def lr_factor(step: int, cfg: TrainConfig, time_fraction: float = 0.0) -> float:
    """Linear warm-up to 1, then cosine decay to 0.05 at ``cfg.steps`` (or at the end of the time budget)."""
    if step < cfg.warmup_steps:
        return (step + 1) / cfg.warmup_steps
    progress = min(1.0, max((step - cfg.warmup_steps) / max(1, cfg.steps - cfg.warmup_steps), time_fraction))
    return 0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * progress))


def reconstruction_loss(model: MotionBase, tensors: dict[str, torch.Tensor], generator: torch.Generator | None = None,
                        metric: torch.Tensor | None = None) -> torch.Tensor:
    """Mean over real frames of the mean squared per-vertex distance (network units², cm² by default);
    ``metric``: per-vertex weights (``OutputSpace.vertex_metric``, ``TrainConfig.loss_emphasis``)."""
    space = model.space
    neutral = tensors["identity"] @ space.identity_coeffs  # (B, C)
    target = neutral[:, None] + tensors["weights"] @ space.expression_coeffs  # (B, T, C)
    shift = tensors.get("time_shift")
    decode_times = None if shift is None else tensors["times"] + shift[:, None]
    pred, reg = model.reconstruct(neutral, tensors["weights"], tensors["times"], tensors["padding"], generator,
                                  decode_times)
    real = (~tensors["padding"]).float()
    return (space.sq_error(pred, target, metric) * real).sum() / real.sum() + reg


@torch.no_grad()
def mean_errors_mm(rig_layer: RigLayer, batches: Sequence[Batch], face: np.ndarray, device: torch.device,
                   predict: Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor],
                   within_window: bool = False) -> dict[str, float]:
    """Mean per-vertex Euclidean error in mm of ``predict(identity (1, K), weights (1, n, E), times
    (1, n)) → (n, V, 3)`` against the rig's own meshes, face region and whole mesh, over every real frame.

    ``within_window``: first subtract each window's mean mesh from prediction and truth alike, so
    only the motion inside the window is scored (a still face then scores the motion's own size)."""
    face_idx = torch.as_tensor(face, device=device)
    sums = {"face_mm": 0.0, "all_mm": 0.0}
    frames = 0
    for batch in batches:
        t = batch.to_torch(device)
        for i in range(t["weights"].shape[0]):  # one sequence at a time: ICT meshes are 320 kB per frame
            n = int(batch.lengths[i])
            w, times, ident = t["weights"][i:i + 1, :n], t["times"][i:i + 1, :n], t["identity"][i:i + 1]
            truth, pred = rig_layer(ident[:, None], w)[0], predict(ident, w, times)
            if within_window:
                truth, pred = truth - truth.mean(0), pred - pred.mean(0)
            dist = (pred - truth).norm(dim=-1) * 1000.0  # (n, V) mm
            sums["all_mm"] += float(dist.mean(1).sum())
            sums["face_mm"] += float(dist[:, face_idx].mean(1).sum())
            frames += n
    return {k: v / frames for k, v in sums.items()}


def still_face(rig_layer: RigLayer) -> Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]:
    """The best *static* answer as a ``mean_errors_mm`` predictor: every frame gets its window's mean
    weights. Its within-window error is the size of the motion itself."""
    def predict(ident: torch.Tensor, w: torch.Tensor, times: torch.Tensor) -> torch.Tensor:
        return rig_layer(ident[:, None], w.mean(1, keepdim=True).expand_as(w))[0]

    return predict


def evaluate_mm(model: MotionBase, rig_layer: RigLayer, batches: Sequence[Batch], face: np.ndarray,
                device: torch.device, within_window: bool = False) -> dict[str, float]:
    """Mean per-vertex Euclidean error in mm of the model's reconstructions, face region and whole
    mesh (``within_window``: of the motion inside each window only, see ``mean_errors_mm``)."""
    def reconstruct(ident: torch.Tensor, w: torch.Tensor, times: torch.Tensor) -> torch.Tensor:
        z_id = model.encode_identity(ident @ model.space.identity_coeffs)
        return model.decode(z_id, model.encode_performance(w, times), times)[0]  # (n, V, 3)

    was_training = model.training
    model.eval()
    result = mean_errors_mm(rig_layer, batches, face, device, reconstruct, within_window)
    model.train(was_training)
    return result


@dataclass
class RunData:
    """What a run trains and validates on."""

    rig: FaceRig
    train: list
    validation: list[Batch]
    vertex_weights: np.ndarray | None = None
    """(V,) training-loss weight per vertex (``TrainConfig.loss_emphasis``); None: all equal."""


def prepare_data(cfg: TrainConfig, rig: FaceRig | None = None, takes: list | None = None) -> RunData:
    """Load the rig and takes, split by take, and draw the fixed validation set (seeded by ``cfg.seed``)."""
    if cfg.max_frames < cfg.min_frames:
        raise InputError(f"max_frames ({cfg.max_frames}) is below min_frames ({cfg.min_frames})")
    rig = rig if rig is not None else resolve_training_rig(cfg.rig)
    takes = takes if takes is not None else load_takes(cfg.performances, rig, cfg.fps)
    train, val = split_takes(takes, cfg.validation_takes, cfg.min_frames)
    val_rng = np.random.default_rng([cfg.seed, 1])
    batches = validation_set(val, val_rng, cfg.val_windows, cfg.val_identities, cfg.val_frames, rig.n_identity,
                             cfg.identity_scale)
    return RunData(rig, train, batches, emphasis_weights(rig, cfg.loss_emphasis))


def emphasis_weights(rig: FaceRig, emphasis: dict[str, float], share: float = 0.05) -> np.ndarray | None:
    """(V,) loss weights of ``TrainConfig.loss_emphasis``: a named shape's weight on every vertex it moves
    by more than ``share`` of its largest displacement, 1 elsewhere; None when ``emphasis`` is empty."""
    if not emphasis:
        return None
    names = list(rig.expression_names)
    unknown = sorted(set(emphasis) - set(names))
    if unknown:
        raise InputError(f"loss_emphasis: {unknown} are not expression shapes of rig {rig.name!r}")
    weights = np.ones(rig.n_vertices)
    for name, weight in emphasis.items():
        moved = np.linalg.norm(rig.expression_basis[names.index(name)], axis=-1)  # (V,)
        region = moved > share * moved.max()
        weights[region] = np.maximum(weights[region], weight)
    return weights


def draw_batch(cfg: TrainConfig, data: RunData, rng: np.random.Generator) -> Batch:
    return sample_batch(data.train, rng, cfg.batch_size, cfg.min_frames, cfg.max_frames, data.rig.n_identity,
                        cfg.time_shift_max_s, cfg.identity_scale, cfg.window_augmentation())


def config_to_json(cfg: TrainConfig) -> dict[str, Any]:
    return cfg.model_dump(mode="json")

