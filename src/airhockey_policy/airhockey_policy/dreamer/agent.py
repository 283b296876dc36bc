"""The DreamerV3 learner: one update() trains world model, actor and critic on a replay batch."""

from __future__ import annotations

import contextlib
import copy
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from .actor_critic import Actor, Critic, PercentileNorm, imag_loss, repl_loss
from .config import DreamerConfig
from .distributions import BoundedNormal, twohot_bins, twohot_mean
from .optim import LaProp
from .replay import Replay
from .rssm import stoch_from_indices, stoch_indices
from .world_model import Posterior, WorldModel


def resolve_device(device: str | torch.device | None) -> torch.device:
    """None means CUDA when present, else CPU."""
    if device is None:
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def bc_weights(
    demo: Tensor, label: Tensor, prev_action: Tensor, is_first: Tensor, keyframe: float
) -> Tensor:
    """Cloning weight per step (B, T): 0 unlabelled, else 1 + keyframe * |label - prev_action|
    (the action that led to the step; none at an episode's first step, which weighs 1)."""
    weight = demo.float()
    if keyframe > 0.0:
        change = torch.linalg.vector_norm(label - prev_action, dim=-1) * (~is_first).float()
        weight = weight * (1.0 + keyframe * change)
    return weight


class TrainRatio:
    """Turns environment steps into due updates: `ratio` replayed steps per environment step,
    each update replaying batch_size x batch_length steps; fractions carry over."""

    def __init__(self, ratio: float, batch_steps: int) -> None:
        self.per_step = ratio / batch_steps
        self.credit = 0.0

    def __call__(self, env_steps: int) -> int:
        self.credit += env_steps * self.per_step
        due = int(self.credit)
        self.credit -= due
        return due


class DreamerAgent:
    def __init__(
        self,
        config: DreamerConfig,
        obs_dim: int,
        act_dim: int,
        device: str | torch.device | None = "cpu",
        seed: int = 0,
    ) -> None:
        self.config, self.obs_dim, self.act_dim = config, obs_dim, act_dim
        self.device = resolve_device(device)
        self.seed = seed
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.wm = WorldModel(config, obs_dim, act_dim).to(self.device)
            self.actor = Actor(config, act_dim).to(self.device)
            self.critic = Critic(config).to(self.device)
        self.slow_critic = copy.deepcopy(self.critic).requires_grad_(False)
        self.retnorm = PercentileNorm(
            config.retnorm_decay, config.retnorm_limit, config.retnorm_lo, config.retnorm_hi
        ).to(self.device)
        self.bins = twohot_bins(config.bins, config.bin_range).to(self.device)
        self.generator = torch.Generator(self.device).manual_seed(seed)
        self.opt = LaProp(
            self.parameters(),
            lr=config.lr,
            betas=(config.beta1, config.beta2),
            eps=config.eps,
            agc=config.agc,
            agc_pmin=config.agc_pmin,
            warmup=config.warmup,
        )
        self._loss_fn = self._loss_tensors
        if config.compile:
            self._loss_fn = torch.compile(self._loss_tensors, dynamic=False)
        self.updates = 0
        self.extra: dict[str, Any] = {}  # caller counters kept in checkpoints (plain types)

    def parameters(self) -> list[nn.Parameter]:
        return [*self.wm.parameters(), *self.actor.parameters(), *self.critic.parameters()]

    def param_count(self) -> int:
        """Trainable parameters (world model, actor, critic; the slow critic is a copy)."""
        return sum(p.numel() for p in self.parameters())

    def modules(self) -> dict[str, nn.Module]:
        return {
            "wm": self.wm,
            "actor": self.actor,
            "critic": self.critic,
            "slow_critic": self.slow_critic,
            "retnorm": self.retnorm,
        }

    def _autocast(self) -> contextlib.AbstractContextManager:
        if self.config.bf16:
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    def _tensors(self, batch: dict[str, np.ndarray]) -> dict[str, Tensor]:
        return {
            k: torch.as_tensor(v, device=self.device)
            for k, v in batch.items()
            if k not in ("env", "pos")
        }

    def loss(self, batch: dict[str, np.ndarray]) -> tuple[Tensor, dict[str, Tensor], Posterior]:
        """Total scaled loss, metrics and the posterior of the training window. All sampling
        noise of the update is drawn here, up front, so that what follows is a pure function
        of the batch, the noise and the parameters (the part `compile` hands to torch.compile)."""
        d = self._tensors(batch)
        total, metrics, deter, stoch, logp = self._loss_fn(d, self._noise(d["obs"].shape[:2]))
        return total, metrics, Posterior(deter, stoch, logp)

    def _noise(self, batch_shape: torch.Size) -> dict[str, Tensor]:
        """The update's random numbers: posterior latents (B, T', S, C), imagined latents
        (H, N, S, C) and the actor's samples (H+1, N, A), with N = B * imagination starts."""
        cfg = self.config
        b, t = batch_shape[0], batch_shape[1] - cfg.replay_context
        n = b * (cfg.imag_last or t)
        gen, dev = self.generator, self.device
        latent = (cfg.stoch, cfg.classes)
        return {
            "post": torch.rand((b, t, *latent), generator=gen, device=dev),
            "imag": torch.rand((cfg.imag_horizon, n, *latent), generator=gen, device=dev),
            "act": torch.randn((cfg.imag_horizon + 1, n, self.act_dim), generator=gen, device=dev),
        }

    def _loss_tensors(
        self, d: dict[str, Tensor], noise: dict[str, Tensor]
    ) -> tuple[Tensor, dict[str, Tensor], Tensor, Tensor, Tensor]:
        """The update's forward pass: (total loss, metrics, posterior deter, stoch, logp)."""
        cfg = self.config
        c = cfg.replay_context
        if c:
            valid = d["has_latent"][:, 0].float().unsqueeze(-1)
            deter0 = d["deter"][:, 0].float() * valid
            stoch0 = stoch_from_indices(d["stoch"][:, 0], cfg.classes) * valid
            prev_action = d["action"][:, :-1]
            is_first = d["is_first"][:, 1:]
        else:
            deter0, stoch0 = self.wm.rssm.initial(d["obs"].shape[0], self.device)
            prev_action = torch.cat([torch.zeros_like(d["action"][:, :1]), d["action"][:, :-1]], 1)
            is_first = d["is_first"].clone()
            is_first[:, 0] = True
        obs, reward = d["obs"][:, c:], d["reward"][:, c:]
        is_last, is_term = d["is_last"][:, c:], d["is_terminal"][:, c:]
        with self._autocast():
            losses, post = self.wm.loss(
                obs,
                prev_action,
                reward,
                is_first,
                is_term,
                deter0,
                stoch0,
                self.bins,
                noise["post"],
            )
            b, k = obs.shape[0], cfg.imag_last or obs.shape[1]
            start_deter = post.deter[:, -k:].detach().reshape(b * k, -1)
            start_stoch = post.stoch[:, -k:].detach().reshape(b * k, -1)
            raw: list[Tensor] = []
            feat, action = self.wm.rssm.imagine(
                start_deter,
                start_stoch,
                lambda f, t: self._imagine_policy(f, raw, noise["act"][t]),
                noise["imag"],
            )
            dist = BoundedNormal(
                torch.stack(raw, 1).reshape(b * k * (cfg.imag_horizon + 1), -1),
                cfg.minstd,
                cfg.maxstd,
            )
            with torch.no_grad():
                flat = feat.reshape(-1, feat.shape[-1])
                rew = twohot_mean(self.wm.reward(flat), self.bins).reshape(feat.shape[:2])
                con = self.wm.cont_prob(flat).reshape(feat.shape[:2])
            ac_losses, ret, metrics = imag_loss(
                cfg,
                dist,
                self.critic,
                self.slow_critic,
                self.retnorm,
                feat,
                action,
                rew,
                con,
                self.bins,
            )
            losses.update(ac_losses)
            boot = ret[:, 0].reshape(b, k)
            losses["repval"] = repl_loss(
                cfg,
                self.critic,
                self.slow_critic,
                post.feat[:, -k:].detach(),
                is_last[:, -k:],
                is_term[:, -k:],
                reward[:, -k:],
                boot,
                self.bins,
            )
            if cfg.bc_scale > 0.0:
                demo = d["demo"][:, c:]
                label = d["demo_action"][:, c:]
                weight = bc_weights(demo, label, prev_action, is_first, cfg.bc_keyframe)
                losses["bc"] = self._bc_loss(post.feat.detach(), label, weight)
                metrics["demo_fraction"] = demo.float().mean()
        scales = {
            "dyn": cfg.dyn_scale,
            "rep": cfg.rep_scale,
            "rec": cfg.rec_scale,
            "rew": cfg.rew_scale,
            "con": cfg.con_scale,
            "policy": cfg.policy_scale,
            "value": cfg.value_scale,
            "repval": cfg.repval_scale,
            "bc": cfg.bc_scale,
        }
        means = {k: v.float().mean() for k, v in losses.items()}
        total = sum(scales[k] * means[k] for k in means)
        metrics.update({f"loss_{k}": v.detach() for k, v in means.items()})
        metrics["loss_wm"] = sum(scales[k] * means[k] for k in ("dyn", "rep", "rec", "rew", "con"))
        return total, metrics, post.deter, post.stoch, post.logp

    def _bc_loss(self, feat: Tensor, action: Tensor, weight: Tensor) -> Tensor:
        """Weighted mean negative log-likelihood of the demonstrated actions (B, T, A) under the
        actor at the posterior features (B, T, F); `weight` (B, T) is 0 on unlabelled steps, and
        the loss 0 without any labelled one."""
        cfg = self.config
        logp = BoundedNormal(self.actor.net(feat), cfg.minstd, cfg.maxstd).log_prob(action)
        return -(logp * weight).sum() / weight.sum().clamp(min=1.0)

    def _imagine_policy(self, feat: Tensor, raw: list[Tensor], noise: Tensor) -> Tensor:
        """Actor step inside the no-grad imagination; its graph is kept so that the policy
        loss needs no second forward pass over the imagined states."""
        with torch.enable_grad():
            out = self.actor.net(feat)
        raw.append(out)
        cfg = self.config
        return BoundedNormal(out.detach(), cfg.minstd, cfg.maxstd).sample(noise=noise)

    def update(self, replay: Replay) -> dict[str, float]:
        """One gradient step on a uniformly sampled batch; writes the posterior latents back."""
        batch = replay.sample(self.config.batch_size)
        for m in (self.wm, self.actor, self.critic):
            m.train()
        total, metrics, post = self.loss(batch)
        self.opt.zero_grad(set_to_none=True)
        total.backward()
        self.opt.step()
        with torch.no_grad():
            slow = list(self.slow_critic.parameters())
            torch._foreach_lerp_(slow, list(self.critic.parameters()), 1.0 - self.config.slow_decay)
        c = self.config.replay_context
        replay.write_latents(
            batch["env"],
            batch["pos"][:, c:],
            post.deter.detach().float().cpu().numpy(),
            stoch_indices(post.stoch.detach(), self.config.classes).cpu().numpy(),
        )
        self.updates += 1
        out = {k: float(v.detach()) for k, v in metrics.items()}
        out["loss_total"] = float(total.detach())
        out["agc_clip_fraction"] = float(self.opt.clip_fraction)
        return out
