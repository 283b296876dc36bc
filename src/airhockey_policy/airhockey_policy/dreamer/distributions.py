"""Numerical pieces of DreamerV3: symlog, two-hot bins, unimix categoricals, bounded normal."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor


def symlog(x: Tensor) -> Tensor:
    return torch.sign(x) * torch.log1p(torch.abs(x))


def symexp(x: Tensor) -> Tensor:
    return torch.sign(x) * torch.expm1(torch.abs(x))


def twohot_bins(n: int, limit: float = 20.0) -> Tensor:
    """Bins at symexp(linspace(-limit, limit, n)), built mirror-symmetric so zero is exact."""
    if n % 2 == 0:
        raise ValueError("two-hot needs an odd number of bins")
    half = symexp(torch.linspace(-limit, 0.0, (n - 1) // 2 + 1, dtype=torch.float64))
    return torch.cat([half, -half[:-1].flip(0)]).to(torch.float32)


def twohot_encode(x: Tensor, bins: Tensor) -> Tensor:
    """Spread each value over its two neighbouring bins, weights proportional to closeness."""
    x = x.clamp(bins[0], bins[-1])
    above = torch.searchsorted(bins, x.contiguous(), right=True).clamp(1, len(bins) - 1)
    below = above - 1
    lo, hi = bins[below], bins[above]
    w_hi = ((x - lo) / (hi - lo)).clamp(0.0, 1.0)
    out = torch.zeros(*x.shape, len(bins), dtype=x.dtype, device=x.device)
    out.scatter_(-1, below.unsqueeze(-1), (1.0 - w_hi).unsqueeze(-1))
    out.scatter_add_(-1, above.unsqueeze(-1), w_hi.unsqueeze(-1))
    return out


def twohot_mean(logits: Tensor, bins: Tensor) -> Tensor:
    """Expected value under softmax(logits); summed from both ends so uniform gives exactly 0."""
    probs = torch.softmax(logits.float(), -1)
    m = (len(bins) - 1) // 2
    weighted = probs * bins
    left = weighted[..., :m].flip(-1)
    right = weighted[..., m + 1 :]
    return weighted[..., m] + (left + right).sum(-1)


def twohot_loss(logits: Tensor, target: Tensor, bins: Tensor) -> Tensor:
    """Cross-entropy of softmax(logits) against the two-hot code of the (detached) target."""
    code = twohot_encode(target.detach().float(), bins)
    return -(code * torch.log_softmax(logits.float(), -1)).sum(-1)


def unimix_logprobs(logits: Tensor, classes: int, unimix: float) -> Tensor:
    """Log-probabilities of (1 - unimix) softmax + unimix uniform over the last axis (grouped)."""
    shape = logits.shape
    probs = torch.softmax(logits.reshape(*shape[:-1], -1, classes).float(), -1)
    if unimix > 0:
        probs = (1.0 - unimix) * probs + unimix / classes
    return torch.log(probs)


def sample_onehot(
    logprobs: Tensor, generator: torch.Generator | None = None, uniform: Tensor | None = None
) -> Tensor:
    """Straight-through one-hot sample of a grouped categorical (Gumbel-max). `uniform` (the
    shape of `logprobs`, in [0, 1)) replaces drawing from `generator`: noise drawn ahead keeps
    the learner's update a pure function of its inputs, which torch.compile needs."""
    u = uniform
    if u is None:
        u = torch.rand(logprobs.shape, generator=generator, device=logprobs.device)
    gumbel = -torch.log(-torch.log(u.clamp_min(1e-20)))
    index = (logprobs.detach() + gumbel).argmax(-1)
    probs = logprobs.exp()
    onehot = F.one_hot(index, logprobs.shape[-1]).to(probs.dtype)
    return onehot + probs - probs.detach()


def mode_onehot(logprobs: Tensor) -> Tensor:
    return F.one_hot(logprobs.argmax(-1), logprobs.shape[-1]).to(logprobs.dtype)


def categorical_kl(logp: Tensor, logq: Tensor) -> Tensor:
    """KL(p || q) of grouped categoricals (..., groups, classes), summed over groups."""
    return (logp.exp() * (logp - logq)).sum((-2, -1))


def free_bits(kl: Tensor, free: float) -> Tensor:
    """No gradient below `free` nats: the loss is max(free, kl)."""
    return torch.clamp(kl, min=free)


class BoundedNormal:
    """Diagonal normal with tanh mean and std squashed into [minstd, maxstd]."""

    def __init__(self, raw: Tensor, minstd: float, maxstd: float) -> None:
        mean, std = raw.float().chunk(2, -1)
        self.mean = torch.tanh(mean)
        self.std = (maxstd - minstd) * torch.sigmoid(std + 2.0) + minstd

    def sample(
        self, generator: torch.Generator | None = None, noise: Tensor | None = None
    ) -> Tensor:
        """A sample; `noise` (standard normal, the mean's shape) replaces drawing it."""
        if noise is None:
            noise = torch.randn(self.mean.shape, generator=generator, device=self.mean.device)
        return self.mean + self.std * noise

    def log_prob(self, x: Tensor) -> Tensor:
        z = (x - self.mean) / self.std
        return (-0.5 * z * z - torch.log(self.std) - 0.5 * math.log(2 * math.pi)).sum(-1)

    def entropy(self) -> Tensor:
        return (torch.log(self.std) + 0.5 * math.log(2 * math.pi * math.e)).sum(-1)
