"""World model: symlog vector encoder, RSSM, symlog-MSE decoder, two-hot reward, continue head."""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .config import DreamerConfig
from .distributions import categorical_kl, free_bits, symlog, twohot_loss, twohot_mean
from .nets import MLP, Head
from .rssm import RSSM


@dataclass
class Posterior:
    """Result of observing a replayed batch (B, T)."""

    deter: Tensor
    stoch: Tensor
    logp: Tensor

    @property
    def feat(self) -> Tensor:
        return torch.cat([self.deter, self.stoch], -1)


class WorldModel(nn.Module):
    def __init__(self, cfg: DreamerConfig, obs_dim: int, act_dim: int) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder = MLP(obs_dim, cfg.units, cfg.enc_layers, cfg.norm_eps)
        self.rssm = RSSM(cfg, act_dim, self.encoder.out_dim)
        f, u, eps = cfg.feat_dim, cfg.units, cfg.norm_eps
        self.decoder = Head(f, obs_dim, u, cfg.dec_layers, eps, outscale=1.0)
        self.reward = Head(f, cfg.bins, u, cfg.rew_layers, eps, outscale=0.0)
        self.cont = Head(f, 1, u, cfg.con_layers, eps, outscale=1.0)

    def encode(self, obs: Tensor) -> Tensor:
        return self.encoder(symlog(obs))

    def reward_mean(self, feat: Tensor, bins: Tensor) -> Tensor:
        return twohot_mean(self.reward(feat), bins)

    def cont_prob(self, feat: Tensor) -> Tensor:
        return torch.sigmoid(self.cont(feat).squeeze(-1).float())

    def loss(
        self,
        obs: Tensor,
        prev_action: Tensor,
        reward: Tensor,
        is_first: Tensor,
        is_terminal: Tensor,
        deter0: Tensor,
        stoch0: Tensor,
        bins: Tensor,
        uniform: Tensor,
    ) -> tuple[dict[str, Tensor], Posterior]:
        """Per-step losses (each (B, T), unscaled) and the posterior states; `uniform`
        (B, T, S, C) is the posterior's sampling noise."""
        cfg = self.cfg
        embed = self.encode(obs)
        rssm = self.rssm
        deter, stoch, post = rssm.observe(embed, prev_action, is_first, deter0, stoch0, uniform)
        b, t = obs.shape[:2]
        prior = self.rssm.prior_logprobs(deter.reshape(b * t, -1)).reshape(post.shape)
        dyn = categorical_kl(post.detach(), prior)
        rep = categorical_kl(post, prior.detach())
        feat = torch.cat([deter, stoch], -1)
        rec = (self.decoder(feat).float() - symlog(obs)).square().sum(-1)
        rew = twohot_loss(self.reward(feat), reward, bins)
        con_target = (1.0 - is_terminal.float()) * cfg.discount
        con = F.binary_cross_entropy_with_logits(
            self.cont(feat).squeeze(-1).float(), con_target, reduction="none"
        )
        losses = {
            "dyn": free_bits(dyn, cfg.free_nats),
            "rep": free_bits(rep, cfg.free_nats),
            "rec": rec,
            "rew": rew,
            "con": con,
        }
        return losses, Posterior(deter, stoch, post)
