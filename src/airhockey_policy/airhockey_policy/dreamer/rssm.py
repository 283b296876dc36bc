"""Recurrent state-space model: block GRU deterministic state plus discrete stochastic latents."""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .config import DreamerConfig
from .distributions import mode_onehot, sample_onehot, unimix_logprobs
from .nets import MLP, BlockLinear, NormAct, fanin_init_, linear


class RSSM(nn.Module):
    """The 2024 RSSM. The first block layer's input, concat(deter_g, x) per block, is split
    into a block-diagonal part on deter and one dense matrix on the shared x: the same map
    and parameter count as the reference, but the shared part is one efficient matmul."""

    def __init__(self, cfg: DreamerConfig, act_dim: int, embed_dim: int) -> None:
        super().__init__()
        self.cfg = cfg
        d, h, g = cfg.deter, cfg.hidden, cfg.blocks
        self.dynin0 = linear(d, h)
        self.dynin0_norm = NormAct(h, cfg.norm_eps)
        self.dynin1 = linear(cfg.stoch_flat, h)
        self.dynin1_norm = NormAct(h, cfg.norm_eps)
        self.dynin2 = linear(act_dim, h)
        self.dynin2_norm = NormAct(h, cfg.norm_eps)
        fan_in = d // g + 3 * h
        self.hid_deter = BlockLinear(d, d, g, bias=True)
        fanin_init_(self.hid_deter.weight, fan_in)
        self.hid_shared = nn.Linear(3 * h, d, bias=False)
        fanin_init_(self.hid_shared.weight, fan_in)
        self.hid_norm = NormAct(d, cfg.norm_eps)
        self.extra = nn.ModuleList(
            nn.Sequential(BlockLinear(d, d, g), NormAct(d, cfg.norm_eps))
            for _ in range(cfg.dyn_layers - 1)
        )
        self.gru = BlockLinear(d, 3 * d, g)
        self.prior_mlp = MLP(d, h, cfg.img_layers, cfg.norm_eps)
        self.prior_out = linear(h, cfg.stoch_flat)
        self.post_deter = linear(d, h)
        self.post_embed = nn.Linear(embed_dim, h, bias=False)
        fanin_init_(self.post_embed.weight, d + embed_dim)
        fanin_init_(self.post_deter.weight, d + embed_dim)
        self.post_norm = NormAct(h, cfg.norm_eps)
        self.post_mlp = MLP(h, h, cfg.obs_layers - 1, cfg.norm_eps)
        self.post_out = linear(h, cfg.stoch_flat)

    def initial(self, batch: int, device: torch.device | str) -> tuple[Tensor, Tensor]:
        """Zero initial state (deter, flat stoch)."""
        cfg = self.cfg
        return (
            torch.zeros(batch, cfg.deter, device=device),
            torch.zeros(batch, cfg.stoch_flat, device=device),
        )

    def action_features(self, action: Tensor) -> Tensor:
        """dynin2 branch; actions are divided by max(1, |a|) so large inputs cannot blow up."""
        action = action / torch.clamp(action.abs(), min=1.0).detach()
        return self.dynin2_norm(self.dynin2(action))

    def embed_projection(self, embed: Tensor) -> Tensor:
        """The embedding's share of the posterior's first layer (computed for all steps at once)."""
        return self.post_embed(embed)

    def core(self, deter: Tensor, stoch: Tensor, act_feat: Tensor) -> Tensor:
        """One block-GRU step: next deter from (deter, flat stoch, action features)."""
        x0 = self.dynin0_norm(self.dynin0(deter))
        x1 = self.dynin1_norm(self.dynin1(stoch))
        x = torch.cat([x0, x1, act_feat], -1)
        hid = self.hid_norm(self.hid_deter(deter) + self.hid_shared(x))
        for layer in self.extra:
            hid = layer(hid)
        b, g = deter.shape[0], self.cfg.blocks
        gates = self.gru(hid).view(b, g, 3, -1)
        reset = torch.sigmoid(gates[:, :, 0].reshape(b, -1))
        cand = torch.tanh(reset * gates[:, :, 1].reshape(b, -1))
        update = torch.sigmoid(gates[:, :, 2].reshape(b, -1) - 1.0)
        return torch.lerp(deter, cand, update)

    def prior_logprobs(self, deter: Tensor) -> Tensor:
        logits = self.prior_out(self.prior_mlp(deter))
        return unimix_logprobs(logits, self.cfg.classes, self.cfg.unimix)

    def post_logprobs(self, deter: Tensor, embed_proj: Tensor) -> Tensor:
        x = self.post_mlp(self.post_norm(self.post_deter(deter) + embed_proj))
        return unimix_logprobs(self.post_out(x), self.cfg.classes, self.cfg.unimix)

    def observe(
        self,
        embed: Tensor,
        prev_action: Tensor,
        is_first: Tensor,
        deter: Tensor,
        stoch: Tensor,
        uniform: Tensor,
    ) -> tuple[Tensor, Tensor, Tensor]:
        """Posterior roll over a (B, T) sequence. prev_action[:, t] is the action that led to
        step t; is_first resets state and action to zero; `uniform` (B, T, S, C) is the
        sampling noise of the latents. Returns deters (B, T, D), flat stochs (B, T, S*C) and
        posterior log-probs (B, T, S, C)."""
        b, t_len = embed.shape[:2]
        keep = (~is_first).to(embed.dtype).unsqueeze(-1)
        act_feat = self.action_features(prev_action * keep)
        proj = self.embed_projection(embed)
        deters, stochs, logps = [], [], []
        for t in range(t_len):
            k = keep[:, t]
            deter = self.core(deter * k, stoch * k, act_feat[:, t])
            logp = self.post_logprobs(deter, proj[:, t])
            stoch = sample_onehot(logp, uniform=uniform[:, t]).reshape(b, -1)
            deters.append(deter)
            stochs.append(stoch)
            logps.append(logp)
        return torch.stack(deters, 1), torch.stack(stochs, 1), torch.stack(logps, 1)

    def img_step(
        self, deter: Tensor, stoch: Tensor, action: Tensor, uniform: Tensor
    ) -> tuple[Tensor, Tensor]:
        deter = self.core(deter, stoch, self.action_features(action))
        logp = self.prior_logprobs(deter)
        return deter, sample_onehot(logp, uniform=uniform).reshape(deter.shape[0], -1)

    @torch.no_grad()
    def imagine(
        self,
        deter: Tensor,
        stoch: Tensor,
        policy: Callable[[Tensor, int], Tensor],
        uniform: Tensor,
    ) -> tuple[Tensor, Tensor]:
        """Roll the prior forward under `policy(feat, t) -> action` for H = len(uniform) steps
        without gradients (the actor learns by REINFORCE); `uniform` (H, N, S, C) is the
        latents' sampling noise. Returns feats (N, H+1, F) and actions (N, H+1, A); the last
        action is sampled at the final state and only pads the sequence."""
        feats = [torch.cat([deter, stoch], -1)]
        actions = []
        for t in range(uniform.shape[0]):
            action = policy(feats[-1], t)
            deter, stoch = self.img_step(deter, stoch, action, uniform[t])
            actions.append(action)
            feats.append(torch.cat([deter, stoch], -1))
        actions.append(policy(feats[-1], uniform.shape[0]))
        return torch.stack(feats, 1), torch.stack(actions, 1)

    def mode_stoch(self, logp: Tensor) -> Tensor:
        return mode_onehot(logp).reshape(logp.shape[0], -1)


def stoch_indices(stoch: Tensor, classes: int) -> Tensor:
    """Flat one-hot (…, S*C) -> class indices (…, S) as uint8 for compact replay storage."""
    return stoch.reshape(*stoch.shape[:-1], -1, classes).argmax(-1).to(torch.uint8)


def stoch_from_indices(index: Tensor, classes: int) -> Tensor:
    """Inverse of stoch_indices."""
    return F.one_hot(index.long(), classes).float().reshape(*index.shape[:-1], -1)
