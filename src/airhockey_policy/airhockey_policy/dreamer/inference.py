"""Stateful batched policy for acting: one recurrent state per environment, no autograd."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from .actor_critic import Actor
from .agent import DreamerAgent
from .checkpoint import load_checkpoint
from .distributions import BoundedNormal, mode_onehot
from .world_model import WorldModel


class PolicyStep(nn.Module):
    """One acting step as a pure function of (obs, state, noise): the unit that torch.compile
    and TorchScript export see. Noise is passed in so that the module holds no RNG."""

    def __init__(self, wm: WorldModel, actor: Actor, deterministic: bool) -> None:
        super().__init__()
        self.wm, self.actor = wm, actor
        self.deterministic = deterministic
        cfg = wm.cfg
        self.classes, self.minstd, self.maxstd = cfg.classes, cfg.minstd, cfg.maxstd

    def forward(
        self,
        obs: Tensor,
        deter: Tensor,
        stoch: Tensor,
        prev_action: Tensor,
        keep: Tensor,
        latent_u: Tensor,
        action_noise: Tensor,
    ) -> tuple[Tensor, Tensor, Tensor]:
        """keep (N, 1) is 0 where an episode starts. Returns (action, deter, stoch)."""
        rssm = self.wm.rssm
        embed = self.wm.encode(obs)
        deter = rssm.core(deter * keep, stoch * keep, rssm.action_features(prev_action * keep))
        logp = rssm.post_logprobs(deter, rssm.embed_projection(embed))
        if self.deterministic:
            onehot = mode_onehot(logp)
        else:
            gumbel = -torch.log(-torch.log(latent_u.clamp_min(1e-20)))
            onehot = mode_onehot(logp + gumbel)
        stoch = onehot.reshape(obs.shape[0], -1)
        raw = self.actor.net(torch.cat([deter, stoch], -1))
        dist = BoundedNormal(raw, self.minstd, self.maxstd)
        action = dist.mean if self.deterministic else dist.mean + dist.std * action_noise
        return action.clamp(-1.0, 1.0), deter, stoch


class Policy:
    """Acts for `n_envs` environments at once. Observations outside [-obs_clip, obs_clip] are
    clipped and non-finite ones replaced by 0, so bad input never reaches the networks."""

    def __init__(
        self,
        source: DreamerAgent | str | Path,
        n_envs: int = 1,
        seed: int = 0,
        deterministic: bool = False,
        device: str | torch.device | None = None,
        compile: bool = False,
        obs_clip: float | None = 1.0,
    ) -> None:
        agent = source if isinstance(source, DreamerAgent) else load_checkpoint(source, device)
        if n_envs < 1:
            raise ValueError("n_envs must be >= 1")
        self.device = agent.device
        self.obs_dim, self.act_dim, self.n_envs = agent.obs_dim, agent.act_dim, n_envs
        cfg = agent.config
        self._latent_shape = (n_envs, cfg.stoch, cfg.classes)
        self.obs_clip = obs_clip
        self.deterministic = deterministic
        self.step_module = PolicyStep(agent.wm, agent.actor, deterministic).eval()
        self._step = torch.compile(self.step_module, dynamic=False) if compile else self.step_module
        self.generator = torch.Generator(self.device).manual_seed(seed)
        self.deter = torch.zeros(n_envs, cfg.deter, device=self.device)
        self.stoch = torch.zeros(n_envs, cfg.stoch_flat, device=self.device)
        self.prev_action = torch.zeros(n_envs, self.act_dim, device=self.device)
        self.needs_reset = torch.ones(n_envs, dtype=torch.bool, device=self.device)
        self.bad_inputs = 0

    def reset(self, env_ids: Sequence[int] | np.ndarray | None = None) -> None:
        """Forget the recurrent state of these environments (all when None) at the next act."""
        if env_ids is None:
            self.needs_reset[:] = True
        else:
            self.needs_reset[torch.as_tensor(np.asarray(env_ids, np.int64))] = True

    def _clean(self, obs: np.ndarray) -> Tensor:
        obs = np.asarray(obs, np.float32)
        if obs.shape != (self.n_envs, self.obs_dim):
            want = (self.n_envs, self.obs_dim)
            raise ValueError(f"obs must have shape {want}, got {obs.shape}")
        if not np.isfinite(obs).all():
            self.bad_inputs += 1
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        if self.obs_clip is not None:
            obs = np.clip(obs, -self.obs_clip, self.obs_clip)
        return torch.from_numpy(obs).to(self.device)

    @torch.inference_mode()
    def act(self, obs: np.ndarray, is_first: np.ndarray | None = None) -> np.ndarray:
        """Actions (n_envs, act_dim) in [-1, 1]; is_first marks environments whose episode
        starts with this observation."""
        x = self._clean(obs)
        first = self.needs_reset.clone()
        if is_first is not None:
            flags = np.asarray(is_first, bool).reshape(-1)
            if flags.shape != (self.n_envs,):
                raise ValueError(f"is_first must have shape ({self.n_envs},), got {flags.shape}")
            first |= torch.from_numpy(flags).to(self.device)
        keep = (~first).float().unsqueeze(-1)
        u = torch.rand(self._latent_shape, generator=self.generator, device=self.device)
        noise = torch.randn(self.n_envs, self.act_dim, generator=self.generator, device=self.device)
        action, self.deter, self.stoch = self._step(
            x, self.deter, self.stoch, self.prev_action, keep, u, noise
        )
        self.prev_action = action
        self.needs_reset[:] = False
        return action.cpu().numpy()

    def export_torchscript(self, path: str | Path) -> None:
        """Trace the step module (batch n_envs) to a TorchScript file for deployment."""
        cfg = self.step_module.wm.cfg
        n, dev = self.n_envs, self.device
        example = (
            torch.zeros(n, self.obs_dim, device=dev),
            torch.zeros(n, cfg.deter, device=dev),
            torch.zeros(n, cfg.stoch_flat, device=dev),
            torch.zeros(n, self.act_dim, device=dev),
            torch.ones(n, 1, device=dev),
            torch.rand(self._latent_shape, device=dev),
            torch.zeros(n, self.act_dim, device=dev),
        )
        with torch.inference_mode(False), torch.no_grad():
            traced = torch.jit.trace(self.step_module, example, check_trace=False)
        torch.jit.save(traced, str(path))
