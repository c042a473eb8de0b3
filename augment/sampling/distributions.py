"""Scalar distributions that recipes use for every randomised value.

In YAML a distribution is either a plain value (constant) or a mapping with a ``dist`` key::

    fps: 30
    duration_s: {dist: uniform, low: 2.0, high: 4.0}
    focal_mm: {dist: truncnormal, mean: 50, std: 10, low: 35, high: 85}
    exposure_ev: {dist: normal, mean: 0, std: 0.5}
    spp: {dist: loguniform, low: 8, high: 64}
    template: {dist: choice, values: [studio, office], weights: [3, 1]}

Every ``sample`` takes an explicit ``numpy.random.Generator``; nothing touches global random state.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator
from scipy.special import ndtr, ndtri

from .. import portable


class _Dist(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...] | None = None) -> Any:
        raise NotImplementedError  # abstract: every subclass below defines it

    def bounds(self) -> tuple[float, float]:
        """(low, high) of the support, for validating fields with a known valid range."""
        raise NotImplementedError

    def outcomes(self) -> list[Any] | None:
        """Every value it can draw, for discrete distributions (constant, choice); None for continuous ones."""
        return None


class Constant(_Dist):
    """Always the same value."""

    dist: Literal["constant"] = "constant"
    value: float | int | str | bool
    """The value."""

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...] | None = None) -> Any:
        return self.value if size is None else np.full(size, self.value)

    def bounds(self) -> tuple[float, float]:
        v = float(self.value) if not isinstance(self.value, str) else math.nan
        return v, v

    def outcomes(self) -> list[Any]:
        return [self.value]


class Uniform(_Dist):
    """Uniform on [low, high]."""

    dist: Literal["uniform"]
    low: float
    """Lower end."""
    high: float
    """Upper end (>= low)."""

    @model_validator(mode="after")
    def _ordered(self) -> "Uniform":
        if not self.high >= self.low:
            raise ValueError(f"high ({self.high}) must be >= low ({self.low})")
        return self

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...] | None = None) -> Any:
        return rng.uniform(self.low, self.high, size)

    def bounds(self) -> tuple[float, float]:
        return self.low, self.high


class Normal(_Dist):
    """Gaussian N(mean, std²)."""

    dist: Literal["normal"]
    mean: float
    """Mean."""
    std: float = Field(ge=0)
    """Standard deviation (>= 0)."""

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...] | None = None) -> Any:
        return rng.normal(self.mean, self.std, size)

    def bounds(self) -> tuple[float, float]:
        return (-math.inf, math.inf) if self.std > 0 else (self.mean, self.mean)


class TruncNormal(_Dist):
    """Gaussian N(mean, std²) restricted to [low, high], sampled exactly by inverse CDF."""

    dist: Literal["truncnormal"]
    mean: float
    """Mean of the untruncated Gaussian."""
    std: float = Field(gt=0)
    """Standard deviation of the untruncated Gaussian (> 0)."""
    low: float
    """Lower bound."""
    high: float
    """Upper bound (> low)."""

    @model_validator(mode="after")
    def _ordered(self) -> "TruncNormal":
        if not self.high > self.low:
            raise ValueError(f"high ({self.high}) must be > low ({self.low})")
        return self

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...] | None = None) -> Any:
        a, b = ndtr((self.low - self.mean) / self.std), ndtr((self.high - self.mean) / self.std)
        u = rng.uniform(a, b, size)
        return np.clip(self.mean + self.std * ndtri(u), self.low, self.high)

    def bounds(self) -> tuple[float, float]:
        return self.low, self.high


class LogUniform(_Dist):
    """Uniform in log space on [low, high] (both > 0): scales, intensities, sample counts."""

    dist: Literal["loguniform"]
    low: float = Field(gt=0)
    """Lower end (> 0)."""
    high: float = Field(gt=0)
    """Upper end (>= low)."""

    @model_validator(mode="after")
    def _ordered(self) -> "LogUniform":
        if not self.high >= self.low:
            raise ValueError(f"high ({self.high}) must be >= low ({self.low})")
        return self

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...] | None = None) -> Any:
        out = portable.exp(rng.uniform(*portable.log([self.low, self.high]), size))
        return float(out) if size is None else out

    def bounds(self) -> tuple[float, float]:
        return self.low, self.high


class Choice(_Dist):
    """One of ``values``, with optional relative ``weights``."""

    dist: Literal["choice"]
    values: list[float | int | str | bool] = Field(min_length=1)
    """The candidates."""
    weights: list[float] | None = None
    """Relative weights (>= 0, not all zero), one per value; uniform when omitted."""

    @model_validator(mode="after")
    def _weights(self) -> "Choice":
        if self.weights is not None:
            if len(self.weights) != len(self.values):
                raise ValueError(f"{len(self.weights)} weights for {len(self.values)} values")
            if min(self.weights) < 0 or sum(self.weights) <= 0:
                raise ValueError("weights must be >= 0 and not all zero")
        return self

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...] | None = None) -> Any:
        p = None if self.weights is None else np.asarray(self.weights, float) / sum(self.weights)
        idx = rng.choice(len(self.values), size=size, p=p)
        return self.values[int(idx)] if size is None else np.asarray(self.values, dtype=object)[idx]

    def outcomes(self) -> list[Any]:
        return list(self.values)

    def bounds(self) -> tuple[float, float]:
        nums = [float(v) for v in self.values if isinstance(v, (int, float)) and not isinstance(v, bool)]
        return (min(nums), max(nums)) if len(nums) == len(self.values) else (math.nan, math.nan)


Distribution = Annotated[Union[Uniform, Normal, TruncNormal, LogUniform, Choice, Constant], Field(discriminator="dist")]
"""A tagged distribution (the ``dist`` key picks the kind)."""


def as_distribution(value: Any) -> _Dist:
    """A plain value becomes ``Constant``; a mapping is validated as a tagged distribution."""
    if isinstance(value, _Dist):
        return value
    if isinstance(value, dict):
        from pydantic import TypeAdapter

        return TypeAdapter(Distribution).validate_python(value)
    return Constant(value=value)
