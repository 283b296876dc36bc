"""LaProp with per-tensor adaptive gradient clipping and a linear learning-rate warm-up."""

from __future__ import annotations

from collections.abc import Iterable

import torch
from torch import Tensor


@torch.no_grad()
def agc_(params: list[Tensor], grads: list[Tensor], clip: float, pmin: float) -> Tensor:
    """Scale each gradient tensor down to at most clip * max(||param||, pmin) in L2 norm.
    Returns the fraction of tensors that were clipped."""
    gnorm = torch.stack(torch._foreach_norm(grads))
    pnorm = torch.stack(torch._foreach_norm(params)).clamp_min(pmin)
    limit = clip * pnorm
    factor = torch.where(gnorm > limit, limit / gnorm.clamp_min(1e-30), torch.ones_like(gnorm))
    torch._foreach_mul_(grads, list(factor.unbind()))
    return (gnorm > limit).float().mean()


class LaProp(torch.optim.Optimizer):
    """LaProp (Ziyin et al.): normalise the gradient by its RMS first, then apply momentum,
    both bias-corrected. AGC runs first on the raw gradients; lr ramps up over `warmup` steps."""

    def __init__(
        self,
        params: Iterable[Tensor],
        lr: float = 4e-5,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-20,
        agc: float = 0.3,
        agc_pmin: float = 1e-3,
        warmup: int = 1000,
    ) -> None:
        defaults = {"lr": lr, "betas": betas, "eps": eps, "agc": agc, "agc_pmin": agc_pmin}
        super().__init__(params, defaults)
        self.warmup = warmup
        self.clip_fraction = torch.zeros(())

    def current_lr(self, step: int, lr: float) -> float:
        return lr * min(1.0, step / self.warmup) if self.warmup > 0 else lr

    @torch.no_grad()
    def step(self, closure: None = None) -> None:  # type: ignore[override]
        for group in self.param_groups:
            params = [p for p in group["params"] if p.grad is not None]
            if not params:
                continue
            grads = [p.grad for p in params]
            if group["agc"] > 0:
                self.clip_fraction = agc_(params, grads, group["agc"], group["agc_pmin"])
            beta1, beta2 = group["betas"]
            for p in params:
                state = self.state[p]
                if not state:
                    state["step"] = 0
                    state["nu"] = torch.zeros_like(p)
                    state["mu"] = torch.zeros_like(p)
            step = self.state[params[0]]["step"] + 1
            for p in params:
                self.state[p]["step"] = step
            nus = [self.state[p]["nu"] for p in params]
            mus = [self.state[p]["mu"] for p in params]
            torch._foreach_mul_(nus, beta2)
            torch._foreach_addcmul_(nus, grads, grads, value=1.0 - beta2)
            denom = torch._foreach_div(nus, 1.0 - beta2**step)
            torch._foreach_sqrt_(denom)
            torch._foreach_add_(denom, group["eps"])
            normed = torch._foreach_div(grads, denom)
            torch._foreach_mul_(mus, beta1)
            torch._foreach_add_(mus, normed, alpha=1.0 - beta1)
            lr = self.current_lr(step, group["lr"]) / (1.0 - beta1**step)
            torch._foreach_add_(params, mus, alpha=-lr)
