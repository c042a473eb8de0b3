"""Gaussians over the latent codes: fitted after training, stored with the checkpoint, sampled with a temperature."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch

from ... import portable
from ...errors import InputError
from ...perf.performance import Performance
from .data import sample_batch

PRECISION_FLOOR = 1e-4
"""Smallest eigenvalue of a covariance, relative to its largest, that ``Gaussian.precision`` inverts."""


@dataclass(frozen=True)
class Gaussian:
    """A full-covariance Gaussian in code space."""

    mean: np.ndarray
    """(D,) float64 mean."""
    cov: np.ndarray
    """(D, D) float64 covariance (symmetric, positive semi-definite)."""

    @classmethod
    def fit(cls, samples: np.ndarray) -> Gaussian:
        """Maximum-likelihood fit of (N, D) samples (N ≥ 2)."""
        x = np.asarray(samples, np.float64)
        if x.ndim != 2 or x.shape[0] < 2:
            raise InputError(f"Gaussian.fit needs (N >= 2, D) samples, got shape {x.shape}")
        return cls(x.mean(0), np.cov(x, rowvar=False, bias=True))

    def sample(self, rng: np.random.Generator, n: int, temperature: float = 1.0) -> np.ndarray:
        """(n, D) float32 codes ``mean + temperature * L eps`` with ``L L^T = cov`` (``portable.cholesky_psd``:
        unique, computed in a fixed order, so the codes are the same on every machine; a rank-deficient
        covariance is fine)."""
        eps = rng.standard_normal((n, self.mean.shape[0]))
        return (self.mean + temperature * portable.matmul(eps, self.factor.T)).astype(np.float32)

    @functools.cached_property
    def factor(self) -> np.ndarray:
        """(D, D) ``portable.cholesky_psd(cov)``, computed once (it dominated planning: 23 ms of a
        sequence's 28 ms with a 64-dimensional code)."""
        return portable.cholesky_psd(self.cov)

    @functools.cached_property
    def precision(self) -> np.ndarray:
        """(D, D) inverse covariance with the eigenvalues floored at 1e-4 × the largest (a fitted
        covariance is often rank-deficient), from ``portable.eigh_jacobi``: the same bits everywhere."""
        vals, vecs = portable.eigh_jacobi(self.cov)
        vals = np.maximum(vals, PRECISION_FLOOR * max(float(np.max(vals)), 1e-12))
        prec = portable.matmul(vecs / vals, vecs.T)
        return 0.5 * (prec + prec.T)  # symmetric to the last bit

    def to_tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {f"{prefix}.mean": torch.from_numpy(self.mean.copy()), f"{prefix}.cov": torch.from_numpy(self.cov.copy())}

    @classmethod
    def from_tensors(cls, tensors: dict[str, torch.Tensor], prefix: str) -> Gaussian:
        return cls(tensors[f"{prefix}.mean"].double().numpy(), tensors[f"{prefix}.cov"].double().numpy())


@torch.no_grad()
def fit_latents(model, takes: Sequence[Performance], rng: np.random.Generator, n_windows: int, n_identities: int,
                min_frames: int, max_frames: int, device: torch.device | str = "cpu", chunk: int = 32
                ) -> dict[str, Gaussian]:
    """Gaussians of z_perf over ``n_windows`` random training windows and of z_id over ``n_identities``
    prior identities (the identity encoder applied to rig-prior neutrals)."""
    was_training = model.training
    model.eval()
    space = model.space
    z_perf, z_id = [], []
    for done in range(0, max(n_windows, n_identities), chunk):
        b = min(chunk, max(n_windows, n_identities) - done)
        batch = sample_batch(takes, rng, b, min_frames, max_frames, space.identity_coeffs.shape[0]).to_torch(device)
        if done < n_windows:
            z = model.encode_performance(batch["weights"], batch["times"], batch["padding"])
            z_perf.append(z[: n_windows - done].float().cpu().numpy())
        if done < n_identities:
            z = model.encode_identity(batch["identity"] @ space.identity_coeffs)
            z_id.append(z[: n_identities - done].float().cpu().numpy())
    model.train(was_training)
    return {"z_perf": Gaussian.fit(np.concatenate(z_perf)), "z_id": Gaussian.fit(np.concatenate(z_id))}
