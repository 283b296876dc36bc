"""Actor (REINFORCE, bounded normal) and critic (two-hot) with the 2024 loss functions."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from .config import DreamerConfig
from .distributions import BoundedNormal, twohot_loss, twohot_mean
from .nets import Head


class Actor(nn.Module):
    def __init__(self, cfg: DreamerConfig, act_dim: int) -> None:
        super().__init__()
        self.cfg = cfg
        self.net = Head(
            cfg.feat_dim, 2 * act_dim, cfg.units, cfg.actor_layers, cfg.norm_eps, outscale=0.01
        )

    def forward(self, feat: Tensor) -> BoundedNormal:
        return BoundedNormal(self.net(feat), self.cfg.minstd, self.cfg.maxstd)


class Critic(nn.Module):
    def __init__(self, cfg: DreamerConfig) -> None:
        super().__init__()
        self.net = Head(cfg.feat_dim, cfg.bins, cfg.units, cfg.critic_layers, cfg.norm_eps, 0.0)

    def forward(self, feat: Tensor) -> Tensor:
        """Two-hot logits over the symexp bins."""
        return self.net(feat)


class PercentileNorm(nn.Module):
    """EMA of the P5 and P95 of the returns; the scale is max(limit, P95 - P5)."""

    def __init__(self, decay: float, limit: float, lo: float, hi: float) -> None:
        super().__init__()
        self.decay, self.limit = decay, limit
        self.register_buffer("q", torch.tensor([lo / 100.0, hi / 100.0]))
        self.register_buffer("lo", torch.zeros(()))
        self.register_buffer("hi", torch.zeros(()))

    @torch.no_grad()
    def update(self, x: Tensor) -> None:
        lo, hi = torch.quantile(x.detach().float().flatten(), self.q)
        self.lo.lerp_(lo, 1.0 - self.decay)
        self.hi.lerp_(hi, 1.0 - self.decay)

    def scale(self) -> Tensor:
        return torch.clamp(self.hi - self.lo, min=self.limit)


def lambda_return(
    last: Tensor, term: Tensor, rew: Tensor, boot: Tensor, disc: float, lam: float
) -> Tensor:
    """TD(lambda) returns over (N, T) for steps 0..T-2. rew[:, t] and term[:, t] belong to
    arriving at step t; `last` cuts the lambda chain (episode end without termination) and
    bootstraps from `boot` there; `term` stops all value flowing back through a step."""
    if not (last.shape == term.shape == rew.shape == boot.shape):
        raise ValueError("lambda_return inputs must share one shape")
    live = (1.0 - term[:, 1:].float()) * disc
    cont = (1.0 - last[:, 1:].float()) * lam
    interm = rew[:, 1:] + (1.0 - cont) * live * boot[:, 1:]
    ret = boot[:, -1]
    out = []
    for t in range(live.shape[1] - 1, -1, -1):
        ret = interm[:, t] + live[:, t] * cont[:, t] * ret
        out.append(ret)
    return torch.stack(out[::-1], 1)


def imag_loss(
    cfg: DreamerConfig,
    dist: BoundedNormal,
    critic: Critic,
    slow_critic: Critic,
    retnorm: PercentileNorm,
    feat: Tensor,
    action: Tensor,
    rew: Tensor,
    con: Tensor,
    bins: Tensor,
    update: bool = True,
) -> tuple[dict[str, Tensor], Tensor, dict[str, Tensor]]:
    """Policy and value losses on imagined trajectories feat (N, H+1, F) (detached); `dist`
    is the actor's distribution at those states (flattened to N*(H+1), with gradients).
    Returns per-step losses (N, H), the lambda-returns (N, H) and metrics."""
    n, h1 = feat.shape[:2]
    flat = feat.reshape(n * h1, -1)
    logits = critic(flat).reshape(n, h1, -1)
    val = twohot_mean(logits, bins)
    with torch.no_grad():
        slow_val = twohot_mean(slow_critic(flat), bins).reshape(n, h1)
    weight = torch.cumprod(con, 1).detach()  # contdisc: the discount lives in `con`
    zeros = torch.zeros_like(con)
    ret = lambda_return(zeros, 1.0 - con, rew, val.detach(), 1.0, cfg.lam)
    if update:
        retnorm.update(ret)
    scale = retnorm.scale()
    adv = ((ret - val[:, :-1].detach()) / scale).detach()
    logp = dist.log_prob(action.reshape(n * h1, -1).detach()).reshape(n, h1)[:, :-1]
    ent = dist.entropy().reshape(n, h1)[:, :-1]
    w = weight[:, :-1]
    policy = w * -(logp * adv + cfg.actent * ent)
    value = w * (
        twohot_loss(logits[:, :-1], ret, bins)
        + cfg.slowreg * twohot_loss(logits[:, :-1], slow_val[:, :-1], bins)
    )
    metrics = {
        "ret_mean": ret.mean().detach(),
        "ret_scale": scale.detach(),
        "adv_abs": adv.abs().mean(),
        "policy_ent": ent.mean().detach(),
        "policy_std": dist.std.mean().detach(),
        "imag_val": val.mean().detach(),
    }
    return {"policy": policy, "value": value}, ret, metrics


def repl_loss(
    cfg: DreamerConfig,
    critic: Critic,
    slow_critic: Critic,
    feat: Tensor,
    last: Tensor,
    term: Tensor,
    rew: Tensor,
    boot: Tensor,
    bins: Tensor,
) -> Tensor:
    """Value loss on replayed sequences (B, T): lambda-returns of the real rewards that
    bootstrap from the imagination returns; per-step (B, T-1)."""
    b, t = feat.shape[:2]
    flat = feat.reshape(b * t, -1).detach()
    logits = critic(flat).reshape(b, t, -1)
    with torch.no_grad():
        slow_val = twohot_mean(slow_critic(flat), bins).reshape(b, t)
    disc = cfg.discount
    ret = lambda_return(last, term, rew, boot.detach(), disc, cfg.lam)
    weight = 1.0 - last[:, :-1].float()
    return weight * (
        twohot_loss(logits[:, :-1], ret, bins)
        + cfg.slowreg * twohot_loss(logits[:, :-1], slow_val[:, :-1], bins)
    )
