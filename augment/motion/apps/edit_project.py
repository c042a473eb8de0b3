"""Projection by optimisation: codes (and optionally a time shift) whose decoding matches observations.

The model is frozen; Adam moves z_id, z_perf (and a scalar time shift) to minimise

    mean over observed (frame, vertex) of |decode(z_id, z_perf, t + shift)_tv - target_tv|²   (cm²)
    + prior_weight * (mahalanobis²(z_perf) + mahalanobis²(z_id)) / D

where the Mahalanobis terms use the checkpoint's fitted Gaussians (the codes stay where the model
was trained). A mask over frames and/or vertices says what is observed; the same routine then does
key-frame in-betweening (sparse frames), gap completion (missing frames or vertex regions),
denoising (every frame observed, noisy) and blending (two sequences stacked with a free transition).

Initialisation matters: the identity comes from a joint least-squares fit of the rig's identity and
expression modes to the observed frames (or given rig identity weights), z_perf from encoding the
blend weights fitted to the observed frames, linearly interpolated over the unobserved ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from ...errors import InputError
from ...perf.fit import solve_weights
from ...rig.model import FaceRig
from .edit import encode_identities, encode_performance
from ..training.latents import Gaussian
from ..network.model import MotionBase


@dataclass(frozen=True)
class ProjectionConfig:
    """Optimiser settings of ``project``."""

    steps: int = 150
    """Adam steps."""
    lr: float = 0.01
    """Peak Adam learning rate on the codes (they are O(1)); cosine decay to 0 over ``steps``."""
    prior_weight: float = 1e-4
    """Weight of the Mahalanobis pull towards the fitted Gaussians (per code dimension)."""
    optimise_identity: bool = True
    """Also move z_id (False keeps the initial identity code)."""
    optimise_time_shift: bool = False
    """Also fit one time offset in seconds added to every decode time."""
    time_shift_lr: float = 0.01
    """Adam learning rate of the time shift (seconds)."""


@dataclass(frozen=True, eq=False)
class ProjectionResult:
    """What ``project`` found."""

    vertices: np.ndarray
    """(T, V, 3) float32 decoding of the final codes at the observation times (+ shift)."""
    z_id: np.ndarray
    """(D,) float32 identity code."""
    z_perf: np.ndarray
    """(D,) float32 performance code."""
    time_shift_s: float
    """Fitted time offset (0 unless ``optimise_time_shift``)."""
    observed_rms_mm: float
    """Root-mean-square distance on the observed entries at the end, millimetres."""
    losses: list[float] = field(default_factory=list)
    """Total loss before each step and after the last (steps + 1 values); the result is the best."""


# ---- masks ----------------------------------------------------------------------------------------
def keyframe_mask(n_frames: int, every: int) -> np.ndarray:
    """(T,) bool: frames 0, every, 2·every, ... and the last frame observed."""
    if every < 1:
        raise InputError(f"key-frame spacing must be >= 1, got {every}")
    mask = np.zeros(n_frames, bool)
    mask[::every] = True
    mask[-1] = True
    return mask


def gap_mask(n_frames: int, start: int, length: int) -> np.ndarray:
    """(T,) bool: every frame observed except ``start .. start + length - 1``."""
    if start < 0 or length < 1 or start + length > n_frames:
        raise InputError(f"gap [{start}, {start + length}) is outside the {n_frames} frames")
    mask = np.ones(n_frames, bool)
    mask[start:start + length] = False
    return mask


def linear_fill(values: np.ndarray, times: np.ndarray, frame_mask: np.ndarray) -> np.ndarray:
    """(T, ...) values with unobserved frames replaced by linear interpolation in time between the
    observed ones (held constant beyond the first/last observed frame): the classic baseline."""
    obs = np.flatnonzero(frame_mask)
    if obs.size == 0:
        raise InputError("linear_fill: no frame is observed")
    flat = values[obs].reshape(obs.size, -1).astype(np.float64)
    t = np.asarray(times, np.float64)
    t_obs = t[obs]
    # np.interp's formula, written out so that no compiled loop can fuse its multiply-add
    j = np.clip(np.searchsorted(t_obs, t, side="right") - 1, 0, max(obs.size - 2, 0))
    j1 = np.minimum(j + 1, obs.size - 1)
    span = np.where(j1 > j, t_obs[j1] - t_obs[j], 1.0)
    slope = (flat[j1] - flat[j]) / span[:, None]
    out = slope * np.clip(t - t_obs[j], 0.0, span)[:, None] + flat[j]
    out = np.where((t >= t_obs[-1])[:, None], flat[-1], np.where((t <= t_obs[0])[:, None], flat[0], out))
    return out.reshape((len(t),) + values.shape[1:]).astype(np.float32)


def blend_target(first: np.ndarray, second: np.ndarray, transition: int) -> tuple[np.ndarray, np.ndarray]:
    """Two sequences stacked with ``transition`` free frames between them: (target (T, ...), frame mask (T,)).

    The free frames are NaN in the target and False in the mask, for ``project`` to fill.
    """
    if transition < 0 or first.shape[1:] != second.shape[1:]:
        raise InputError(f"blend: need transition >= 0 and matching frame shapes, got {transition}, "
                         f"{first.shape[1:]} vs {second.shape[1:]}")
    gap = np.full((transition,) + first.shape[1:], np.nan, np.float32)
    target = np.concatenate([first.astype(np.float32), gap, second.astype(np.float32)])
    mask = np.concatenate([np.ones(len(first), bool), np.zeros(transition, bool), np.ones(len(second), bool)])
    return target, mask


# ---- initialisation ----------------------------------------------------------------------------------
def estimate_identity(rig: FaceRig, frames: np.ndarray, vertex_idx: np.ndarray, rounds: int = 2,
                      ridge: float = 1e-4) -> np.ndarray:
    """(K,) rig identity weights from (F, V, 3) frames over ``vertex_idx``.

    A joint ridge least-squares fit of identity and expression modes per frame (median over frames)
    starts it; then ``rounds`` alternations of bounded expression weights per frame and identity
    weights shared by all frames. The ridge (× mean diagonal) matters: identity and expression modes
    overlap (and the built-in head's expression shapes are linearly dependent), so the plain
    least-squares solution can put tens of units on nearly cancelling modes.
    """
    k = rig.n_identity
    full = np.asarray(frames, np.float32)
    frames = full[:, vertex_idx].astype(np.float64)
    canon = rig.canonical[vertex_idx].astype(np.float64)
    ident_b = rig.identity_basis[:, vertex_idx].reshape(k, -1).astype(np.float64)  # (K, n*3)
    both = np.concatenate([ident_b, rig.expression_basis[:, vertex_idx].reshape(rig.n_expressions, -1)])
    rhs = (frames - canon).reshape(len(frames), -1)  # (F, n*3)
    gram = both @ both.T
    sol = np.linalg.solve(gram + ridge * np.diag(gram).mean() * np.eye(len(gram)), both @ rhs.T)  # (K+E, F)
    ident = np.median(sol[:k], axis=1)
    gram_i = ident_b @ ident_b.T
    for _ in range(rounds):
        expr = fit_expression_weights(rig, full, ident.astype(np.float32), vertex_idx)
        resid = rhs - expr.astype(np.float64) @ both[k:]  # what the expressions leave to the identity
        ident = np.linalg.solve(gram_i + ridge * np.diag(gram_i).mean() * np.eye(k), ident_b @ resid.mean(0))
    return ident.astype(np.float32)


def fit_expression_weights(rig: FaceRig, frames: np.ndarray, identity_weights: np.ndarray,
                           vertex_idx: np.ndarray, ridge: float = 1e-6) -> np.ndarray:
    """(F, E) weights in [0, 1] reproducing (F, V, 3) frames over ``vertex_idx`` for a known identity.

    Bounded least squares (``perf.fit.solve_weights``) with a tiny ridge (``ridge`` × mean diagonal),
    because a rig's expression shapes can be linearly dependent (the built-in head's are).
    """
    base = rig.canonical + np.tensordot(np.asarray(identity_weights, np.float32), rig.identity_basis, axes=1)
    A = rig.expression_basis[:, vertex_idx].reshape(rig.n_expressions, -1).astype(np.float64)  # (E, n*3)
    H = A @ A.T
    H += ridge * float(np.diag(H).mean()) * np.eye(len(H))
    G = (frames[:, vertex_idx] - base[vertex_idx]).reshape(len(frames), -1).astype(np.float64) @ A.T  # (F, E)
    weights, _ = solve_weights(H, G, 0.0, (0.0, 1.0))
    return weights.astype(np.float32)


def initial_codes(model: MotionBase, rig: FaceRig, target: np.ndarray, times: np.ndarray, frame_mask: np.ndarray,
                  vertex_mask: np.ndarray, identity_weights: np.ndarray | None = None,
                  weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(z_id (D,), z_perf (D,)) to start the projection from (see the module docstring).

    weights: (T, E) observed blend weights (only rows where ``frame_mask`` is True are used); when
    absent they are fitted to the observed vertices of the observed frames.
    """
    obs = np.flatnonzero(frame_mask)
    vidx = np.flatnonzero(vertex_mask)
    if identity_weights is None:
        pick = obs[np.linspace(0, obs.size - 1, min(obs.size, 16)).round().astype(int)]
        identity_weights = estimate_identity(rig, target[pick], vidx)
    if weights is None:
        fitted = fit_expression_weights(rig, target[obs], identity_weights, vidx)
        weights = np.zeros((len(times), rig.n_expressions), np.float32)
        weights[obs] = fitted
    filled = np.clip(linear_fill(np.asarray(weights, np.float32), times, frame_mask), 0.0, 1.0)
    z_id = encode_identities(model, np.asarray(identity_weights, np.float32)[None])[0]
    return z_id, encode_performance(model, filled, times)


# ---- the optimisation ---------------------------------------------------------------------------------
def _precision(g: Gaussian | None, dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(mean (D,), precision (D, D)) of a Gaussian (``Gaussian.precision``), N(0, I) when absent."""
    if g is None:
        return torch.zeros(dim), torch.eye(dim)
    return torch.as_tensor(g.mean, dtype=torch.float32), torch.as_tensor(g.precision, dtype=torch.float32)


def _observed_offsets(model: MotionBase, coeffs: torch.Tensor, vertex_idx: torch.Tensor | None) -> torch.Tensor:
    """(T, C) coefficients → (T, n, 3) offsets in network units at the observed vertices only."""
    space = model.space
    if space.mode == "basis":
        basis = space.basis.view(space.basis.shape[0], space.n_vertices, 3)
        if vertex_idx is not None:
            basis = basis[:, vertex_idx]
        flat = coeffs.float() @ basis.reshape(basis.shape[0], -1)  # (T, n*3), coeffs / gain * offset_scale
        return (flat / space.coeff_gain * space.offset_scale).unflatten(-1, (-1, 3))
    out = coeffs.float().unflatten(-1, (space.n_vertices, 3))
    return out if vertex_idx is None else out[:, vertex_idx]


def _checked_masks(model: MotionBase, target: np.ndarray, times: np.ndarray, frame_mask: np.ndarray | None,
                   vertex_mask: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(T,) and (V,) bool masks (default all observed); errors name what does not fit."""
    t_n, v_n = len(times), model.space.n_vertices
    if target.shape != (t_n, v_n, 3):
        raise InputError(f"project: target must be ({t_n}, {v_n}, 3) for {t_n} times, got {target.shape}")
    frame_mask = np.ones(t_n, bool) if frame_mask is None else np.asarray(frame_mask, bool)
    vertex_mask = np.ones(v_n, bool) if vertex_mask is None else np.asarray(vertex_mask, bool)
    if frame_mask.shape != (t_n,) or vertex_mask.shape != (v_n,) or not frame_mask.any() or not vertex_mask.any():
        raise InputError(f"project: masks must be ({t_n},) and ({v_n},) with at least one True each")
    if not np.isfinite(target[frame_mask][:, vertex_mask]).all():
        raise InputError("project: target has NaN or infinite values where the masks say observed")
    return frame_mask, vertex_mask


def project(model: MotionBase, rig: FaceRig, target: np.ndarray, times: np.ndarray,
            frame_mask: np.ndarray | None = None, vertex_mask: np.ndarray | None = None,
            latents: dict[str, Gaussian] | None = None, config: ProjectionConfig = ProjectionConfig(),
            init: tuple[np.ndarray, np.ndarray] | None = None, identity_weights: np.ndarray | None = None,
            weights: np.ndarray | None = None) -> ProjectionResult:
    """Fit codes to ``target`` (T, V, 3) metres at (T,) times where both masks are True.

    frame_mask (T,) / vertex_mask (V,): observed frames / vertices (default all); unobserved
    entries of ``target`` may be NaN. init: (z_id, z_perf) to start from, else ``initial_codes``
    (using ``identity_weights`` (K,) and observed ``weights`` (T, E) when given).
    """
    target = np.asarray(target, np.float32)
    frame_mask, vertex_mask = _checked_masks(model, target, times, frame_mask, vertex_mask)
    z_id0, z_perf0 = init if init is not None else initial_codes(model, rig, target, times, frame_mask, vertex_mask,
                                                                 identity_weights, weights)
    obs_f, obs_v = np.flatnonzero(frame_mask), np.flatnonzero(vertex_mask)
    dev = model.space.canonical.device
    scale = model.space.offset_scale
    goal = torch.as_tensor((target[obs_f][:, obs_v] - rig.canonical[obs_v]) * scale, device=dev)  # (F, n, 3)
    observed = (torch.as_tensor(obs_f, device=dev),
                None if obs_v.size == len(vertex_mask) else torch.as_tensor(obs_v, device=dev), goal)
    t_in = torch.as_tensor(np.asarray(times, np.float32) - float(times[0]), device=dev)[None]
    was_training = model.training
    grad_flags = [p.requires_grad for p in model.parameters()]
    model.eval()
    for p in model.parameters():
        p.requires_grad_(False)
    try:
        z_id, z_perf, shift, losses = _optimise(model, z_id0, z_perf0, t_in, observed, latents, config)
        with torch.no_grad():
            fit = _data_term(model, z_id, z_perf, t_in + shift, *observed)
            vertices = model.decode(z_id, z_perf, t_in + shift)[0].float().cpu().numpy()
    finally:
        for p, flag in zip(model.parameters(), grad_flags):
            p.requires_grad_(flag)
        model.train(was_training)
    return ProjectionResult(vertices=vertices, z_id=z_id[0].cpu().numpy().copy(),
                            z_perf=z_perf[0].cpu().numpy().copy(), time_shift_s=float(shift),
                            observed_rms_mm=float(np.sqrt(float(fit))) * 1000.0 / scale, losses=losses)


def _optimise(model: MotionBase, z_id0: np.ndarray, z_perf0: np.ndarray, t_in: torch.Tensor, observed: tuple,
              latents: dict[str, Gaussian] | None, config: ProjectionConfig
              ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, list[float]]:
    """Adam on the codes (model frozen by the caller): best (z_id (1, D), z_perf (1, D), shift ()) and losses."""
    dev = t_in.device
    z_id = torch.nn.Parameter(torch.as_tensor(z_id0, dtype=torch.float32, device=dev)[None].clone())
    z_perf = torch.nn.Parameter(torch.as_tensor(z_perf0, dtype=torch.float32, device=dev)[None].clone())
    shift = torch.nn.Parameter(torch.zeros((), device=dev))
    groups = [{"params": [z_perf], "lr": config.lr}]
    if config.optimise_identity:
        groups.append({"params": [z_id], "lr": config.lr})
    if config.optimise_time_shift:
        groups.append({"params": [shift], "lr": config.time_shift_lr})
    opt = torch.optim.Adam(groups)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(config.steps, 1), eta_min=0.0)
    dim = z_perf.shape[1]
    mean_p, prec_p = (x.to(dev) for x in _precision((latents or {}).get("z_perf"), dim))
    mean_i, prec_i = (x.to(dev) for x in _precision((latents or {}).get("z_id"), dim))
    losses: list[float] = []
    best: tuple[float, torch.Tensor, torch.Tensor, torch.Tensor] | None = None
    for _ in range(config.steps + 1):  # the extra pass only scores the last step
        opt.zero_grad()
        fit = _data_term(model, z_id, z_perf, t_in + shift, *observed)
        dp, di = z_perf[0] - mean_p, z_id[0] - mean_i
        loss = fit + config.prior_weight * (dp @ prec_p @ dp + di @ prec_i @ di) / dim
        losses.append(float(loss.detach()))
        if best is None or losses[-1] < best[0]:  # Adam can overshoot: keep the best iterate seen
            best = (losses[-1], z_id.detach().clone(), z_perf.detach().clone(), shift.detach().clone())
        if len(losses) > config.steps:
            break
        loss.backward()
        opt.step()
        schedule.step()
    return best[1], best[2], best[3], losses


def _data_term(model: MotionBase, z_id: torch.Tensor, z_perf: torch.Tensor, times: torch.Tensor,
               f_idx: torch.Tensor, v_idx: torch.Tensor | None, goal: torch.Tensor) -> torch.Tensor:
    """Mean squared per-vertex distance (network units²) on the observed frames and vertices."""
    coeffs = model.decode_coeffs(z_id, z_perf, times)[0]  # (T, C)
    pred = _observed_offsets(model, coeffs[f_idx], v_idx)  # (F, n, 3)
    return (pred - goal).square().sum(-1).mean()
