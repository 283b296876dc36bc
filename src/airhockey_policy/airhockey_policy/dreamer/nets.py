"""Building blocks: Linear + RMSNorm + SiLU layers, block-diagonal linear, fan-in init."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

# Std of a unit normal truncated to [-2, 2]; dividing by it keeps the intended variance.
_TRUNC_STD = 0.87962566103423978


def fanin_init_(weight: Tensor, fan_in: int, scale: float = 1.0) -> None:
    """Truncated-normal fan-in init (variance scale / fan_in); scale 0 gives zeros."""
    if scale == 0.0:
        nn.init.zeros_(weight)
        return
    std = math.sqrt(scale / fan_in) / _TRUNC_STD
    nn.init.trunc_normal_(weight, 0.0, std, -2.0 * std, 2.0 * std)


def linear(in_dim: int, out_dim: int, scale: float = 1.0, bias: bool = True) -> nn.Linear:
    layer = nn.Linear(in_dim, out_dim, bias=bias)
    fanin_init_(layer.weight, in_dim, scale)
    if bias:
        nn.init.zeros_(layer.bias)
    return layer


class NormAct(nn.Module):
    """RMSNorm (learned scale) followed by SiLU."""

    def __init__(self, dim: int, eps: float) -> None:
        super().__init__()
        self.scale = nn.Parameter(torch.ones(dim))
        self.eps = eps

    def forward(self, x: Tensor) -> Tensor:
        return F.silu(F.rms_norm(x, self.scale.shape, self.scale, self.eps))


class MLP(nn.Module):
    """`layers` x (Linear + RMSNorm + SiLU); the output width is `units`."""

    def __init__(self, in_dim: int, units: int, layers: int, eps: float) -> None:
        super().__init__()
        mods: list[nn.Module] = []
        for i in range(layers):
            mods += [linear(in_dim if i == 0 else units, units), NormAct(units, eps)]
        self.net = nn.Sequential(*mods)
        self.out_dim = units if layers else in_dim

    def forward(self, x: Tensor) -> Tensor:
        return self.net(x)


class Head(nn.Module):
    """MLP trunk plus a plain linear output layer with a scaled (possibly zero) init."""

    def __init__(
        self, in_dim: int, out_dim: int, units: int, layers: int, eps: float, outscale: float
    ) -> None:
        super().__init__()
        self.trunk = MLP(in_dim, units, layers, eps)
        self.out = linear(self.trunk.out_dim, out_dim, scale=outscale)

    def forward(self, x: Tensor) -> Tensor:
        return self.out(self.trunk(x))


class BlockLinear(nn.Module):
    """Block-diagonal linear map: `blocks` independent (in/blocks -> out/blocks) matrices."""

    def __init__(self, in_dim: int, out_dim: int, blocks: int, bias: bool = True) -> None:
        super().__init__()
        if in_dim % blocks or out_dim % blocks:
            raise ValueError("block linear sizes must be divisible by the number of blocks")
        self.blocks = blocks
        self.weight = nn.Parameter(torch.empty(blocks, in_dim // blocks, out_dim // blocks))
        fanin_init_(self.weight, in_dim // blocks)
        self.bias = nn.Parameter(torch.zeros(out_dim)) if bias else None

    def forward(self, x: Tensor) -> Tensor:
        """(B, in) -> (B, out): one batched matmul over the blocks."""
        b = x.shape[0]
        y = torch.bmm(x.view(b, self.blocks, -1).transpose(0, 1), self.weight)
        y = y.transpose(0, 1).reshape(b, -1)
        return y if self.bias is None else y + self.bias
