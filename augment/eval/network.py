"""The landmark network: a small ResNet-style regressor, plain PyTorch.

Input (B, 3, S, S) RGB in [0, 1] (S = 128 by default, any multiple of 32); output (B, 68, 2)
landmarks in input pixels. A stride-2 stem, four stages of two basic residual blocks (3×3 convs,
batch norm, ReLU; widths 32, 64, 128, 256, each stage halving the resolution), then the S/32 ×
S/32 × 256 map flattened into a linear layer. ``LandmarkNet()`` at 128 px has 3,354,856 parameters
(557,192 of them in the linear head); ``count_parameters`` gives it for any config.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

MEAN = (0.5, 0.5, 0.5)


@dataclass(frozen=True)
class NetConfig:
    """Shape of the landmark network."""

    size: int = 128
    """Input side in pixels (a multiple of 32)."""
    widths: tuple[int, ...] = (32, 64, 128, 256)
    """Channels of each stage; each stage halves the resolution."""
    blocks: int = 2
    """Residual blocks per stage."""

    def to_json(self) -> dict:
        return asdict(self)


class _Block(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.skip = (nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))
                     if stride != 1 or cin != cout else nn.Identity())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = torch.relu(self.bn1(self.conv1(x)))
        return torch.relu(self.bn2(self.conv2(y)) + self.skip(x))


class LandmarkNet(nn.Module):
    """(B, 3, S, S) -> (B, 68, 2) pixel coordinates (see the module docstring)."""

    def __init__(self, config: NetConfig = NetConfig()) -> None:
        super().__init__()
        if config.size % 32:
            raise ValueError(f"network size must be a multiple of 32, got {config.size}")
        self.config = config
        w0 = config.widths[0]
        self.stem = nn.Sequential(nn.Conv2d(3, w0, 5, 2, 2, bias=False), nn.BatchNorm2d(w0), nn.ReLU())
        layers, cin = [], w0
        for w in config.widths:
            for b in range(config.blocks):
                layers.append(_Block(cin, w, 2 if b == 0 else 1))
                cin = w
        self.body = nn.Sequential(*layers)
        side = config.size // 32
        self.head = nn.Linear(cin * side * side, 68 * 2)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)
        self.register_buffer("mean", torch.tensor(MEAN).view(1, 3, 1, 1), persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.body(self.stem(x - self.mean)).flatten(1)
        # offsets from the input's centre, in units of half the side: a zero head predicts the centre
        return (self.head(y).view(-1, 68, 2) + 1.0) * (self.config.size / 2)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
