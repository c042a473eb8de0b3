"""``edit_project.project`` with ``augment.portable`` arithmetic: the same codes on every CPU.

The objective, initialisation, best-iterate rule and Adam settings are ``edit_project``'s; here the
loss and its gradient come from ``network.portable_backward.DecodeGradient`` (or, for the
``simple`` baseline, ``network.portable_simple_backward.SimpleDecodeGradient``; float64, exact
fixed-point products) and Adam runs in numpy on elementwise IEEE operations, each correctly
rounded, so a key-frame dataset is the same bits whatever CPU, thread count or BLAS made it. The
prior's precision is ``Gaussian.precision`` (Jacobi, portable) and the learning-rate schedule
``lr (1 + cos(π k / steps)) / 2`` uses ``portable.cos``. The time shift is not fitted here
(``ProjectionConfig.optimise_time_shift`` needs ``edit_project.project``).
"""

from __future__ import annotations

import math

import numpy as np

from ... import portable as P
from ...rig.model import FaceRig
from ..network.portable_backward import DecodeGradient
from ..network.portable_forward import PortableForward
from ..network.portable_simple import SimplePortableForward
from ..network.portable_simple_backward import SimpleDecodeGradient
from ..training.latents import Gaussian
from .edit import decode
from .edit_project import ProjectionConfig, ProjectionResult, _checked_masks, initial_codes

_BETAS, _EPS = (0.9, 0.999), 1e-8  # torch.optim.Adam's defaults, as edit_project uses it


class _Objective:
    """Loss and gradient of ``edit_project``'s objective at codes (z_id, z_perf), float64."""

    def __init__(self, fwd: PortableForward, goal: np.ndarray, t_in: np.ndarray, obs_f: np.ndarray,
                 obs_v: np.ndarray, latents: dict[str, Gaussian] | None, prior_weight: float) -> None:
        space = fwd.space
        if space.mode != "basis":
            raise ValueError("the portable projection covers output mode 'basis'")
        gradient = SimpleDecodeGradient if isinstance(fwd, SimplePortableForward) else DecodeGradient
        self.grad_net, self.obs_f = gradient(fwd), obs_f
        self.gamma = self.grad_net.time_encoding(t_in)
        cols = (3 * obs_v[:, None] + np.arange(3)).ravel()
        basis = space.basis.double().numpy()[:, cols] * (space.offset_scale / space.coeff_gain)  # (C, n*3)
        self.basis, self.basis_t = P.fixed_right_operand(basis), P.fixed_right_operand(basis.T)
        self.goal = goal.reshape(len(obs_f), -1).astype(np.float64)                          # (F, n*3)
        self.n_entries = goal.shape[0] * goal.shape[1]
        self.prior_weight, dim = prior_weight, fwd.config.dim
        self.dim = dim
        self.priors = [(np.zeros(dim), np.eye(dim)) if g is None else (g.mean, g.precision)
                       for g in ((latents or {}).get("z_id"), (latents or {}).get("z_perf"))]

    def data_term(self, z_id: np.ndarray, z_perf: np.ndarray) -> tuple[float, np.ndarray, object]:
        coeffs, back = self.grad_net.coeffs(z_id, z_perf, self.gamma)
        resid = P.exact_matmul(coeffs[self.obs_f], self.basis) - self.goal
        return P.total(resid * resid) / self.n_entries, resid, back

    def __call__(self, z_id: np.ndarray, z_perf: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(loss, d loss / d z_id (D,), d loss / d z_perf (D,))."""
        fit, resid, back = self.data_term(z_id, z_perf)
        d_obs = P.exact_matmul(resid * (2.0 / self.n_entries), self.basis_t)   # (F, C)
        dcoeffs = np.zeros((self.gamma.shape[1], d_obs.shape[1]))
        dcoeffs[self.obs_f] = d_obs
        grads = list(back(dcoeffs))
        loss = fit
        for i, (z, (mean, prec)) in enumerate(zip((z_id, z_perf), self.priors)):
            d = z - mean
            pd = P.matmul(prec, d)
            loss += self.prior_weight * float(P.sum_axis(d * pd)) / self.dim
            grads[i] = grads[i] + (2.0 * self.prior_weight / self.dim) * pd
        return loss, grads[0], grads[1]


def project_portable(fwd: PortableForward, rig: FaceRig, target: np.ndarray, times: np.ndarray,
                     frame_mask: np.ndarray | None = None, vertex_mask: np.ndarray | None = None,
                     latents: dict[str, Gaussian] | None = None, config: ProjectionConfig | None = None,
                     init: tuple[np.ndarray, np.ndarray] | None = None, identity_weights: np.ndarray | None = None,
                     weights: np.ndarray | None = None) -> ProjectionResult:
    """``edit_project.project``'s fit of codes to ``target`` (T, V, 3) metres at (T,) times, portable.

    Portable end to end when ``init`` is given or ``identity_weights`` (K,) and ``weights`` (T, E)
    are (the key-frame dataset path): estimating them fits through LAPACK. ``config`` defaults to
    ``ProjectionConfig()``.
    """
    config = ProjectionConfig() if config is None else config
    if config.optimise_time_shift:
        raise ValueError("the portable projection does not fit a time shift (use edit_project.project)")
    target = np.asarray(target, np.float32)
    frame_mask, vertex_mask = _checked_masks(fwd, target, times, frame_mask, vertex_mask)
    z_id0, z_perf0 = init if init is not None else initial_codes(fwd, rig, target, times, frame_mask, vertex_mask,
                                                                 identity_weights, weights)
    obs_f, obs_v = np.flatnonzero(frame_mask), np.flatnonzero(vertex_mask)
    scale = fwd.space.offset_scale
    goal = (target[obs_f][:, obs_v] - rig.canonical[obs_v]) * np.float32(scale)  # (F, n, 3), as the torch path
    t_in = np.asarray(times, np.float32) - np.float32(times[0])
    objective = _Objective(fwd, goal, t_in, obs_f, obs_v, latents, config.prior_weight)
    z_id, z_perf, losses = _adam(objective, np.asarray(z_id0, np.float64), np.asarray(z_perf0, np.float64), config)
    z_id32, z_perf32 = z_id.astype(np.float32), z_perf.astype(np.float32)
    fit = objective.data_term(z_id32.astype(np.float64), z_perf32.astype(np.float64))[0]
    vertices = decode(fwd, z_id32, z_perf32, t_in)
    return ProjectionResult(vertices=vertices, z_id=z_id32, z_perf=z_perf32, time_shift_s=0.0,
                            observed_rms_mm=math.sqrt(fit) * 1000.0 / scale, losses=losses)


def _adam(objective: _Objective, z_id: np.ndarray, z_perf: np.ndarray, config: ProjectionConfig
          ) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """Adam (torch's update rule) under a cosine learning-rate decay; the best iterate and the losses."""
    params = [z_id.copy(), z_perf.copy()]
    moving = [i for i in (0, 1) if i == 1 or config.optimise_identity]
    m = [np.zeros_like(x) for x in params]
    v = [np.zeros_like(x) for x in params]
    losses: list[float] = []
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    beta1_t = beta2_t = 1.0
    steps = max(config.steps, 1)
    for k in range(config.steps + 1):  # the extra pass only scores the last step
        loss, g_id, g_perf = objective(params[0], params[1])
        losses.append(loss)
        if best is None or loss < best[0]:  # Adam can overshoot: keep the best iterate seen
            best = (loss, params[0].astype(np.float32), params[1].astype(np.float32))
        if k == config.steps:
            break
        lr = config.lr * 0.5 * (1.0 + float(P.cos(np.float64(math.pi * k / steps))))
        beta1_t, beta2_t = beta1_t * _BETAS[0], beta2_t * _BETAS[1]
        for i, grad in ((0, g_id), (1, g_perf)):
            if i not in moving:
                continue
            m[i] = _BETAS[0] * m[i] + (1.0 - _BETAS[0]) * grad
            v[i] = _BETAS[1] * v[i] + (1.0 - _BETAS[1]) * (grad * grad)
            denom = np.sqrt(v[i]) / math.sqrt(1.0 - beta2_t) + _EPS
            params[i] = params[i] - (lr / (1.0 - beta1_t)) * (m[i] / denom)
    return best[1].astype(np.float64), best[2].astype(np.float64), losses
