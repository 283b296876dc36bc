"""LaProp step, adaptive gradient clipping and the learning-rate warm-up."""

from __future__ import annotations

import torch
from airhockey_policy.dreamer.optim import LaProp, agc_
from dreamer_fixtures import one_torch_thread  # noqa: F401 (autouse fixture)


def test_when_gradient_exceeds_clip_times_param_norm_expect_rescaled_to_the_limit():
    params = [torch.ones(4), torch.ones(4)]  # norm 2 each
    grads = [torch.full((4,), 10.0), torch.full((4,), 0.1)]  # norms 20 and 0.2
    frac = agc_(params, grads, clip=0.3, pmin=1e-3)
    assert torch.isclose(grads[0].norm(), torch.tensor(0.6))
    assert torch.allclose(grads[1], torch.full((4,), 0.1))  # under the limit: untouched
    assert frac.item() == 0.5


def test_when_param_is_zero_expect_limit_from_pmin():
    grads = [torch.ones(3)]
    agc_([torch.zeros(3)], grads, clip=0.3, pmin=1e-3)
    assert torch.isclose(grads[0].norm(), torch.tensor(3e-4))


def test_when_laprop_steps_expect_rms_normalised_momentum_with_bias_correction():
    p = torch.nn.Parameter(torch.tensor([1.0, -2.0]))
    opt = LaProp([p], lr=0.1, betas=(0.9, 0.999), eps=1e-20, agc=0.0, warmup=0)
    g1, g2 = torch.tensor([0.5, -4.0]), torch.tensor([1.0, 2.0])
    p.grad = g1.clone()
    opt.step()
    # Step 1: nu_hat = g^2, so the normalised gradient is sign(g); m_hat = sign(g).
    assert torch.allclose(p.detach(), torch.tensor([1.0 - 0.1, -2.0 + 0.1]))
    p.grad = g2.clone()
    opt.step()
    nu = 0.999 * 0.001 * g1**2 + 0.001 * g2**2
    u1, u2 = torch.sign(g1), g2 / torch.sqrt(nu / (1 - 0.999**2))
    m = 0.9 * 0.1 * u1 + 0.1 * u2
    expected = torch.tensor([0.9, -1.9]) - 0.1 * m / (1 - 0.9**2)
    assert torch.allclose(p.detach(), expected, atol=1e-6)


def test_when_in_warmup_expect_learning_rate_ramps_linearly():
    p = torch.nn.Parameter(torch.zeros(1))
    opt = LaProp([p], lr=1.0, agc=0.0, warmup=10)
    p.grad = torch.ones(1)
    opt.step()
    assert torch.allclose(p.detach(), torch.tensor([-0.1]))
    assert opt.current_lr(5, 1.0) == 0.5 and opt.current_lr(50, 1.0) == 1.0


def test_when_gradient_is_huge_expect_agc_keeps_update_bounded_and_finite():
    p = torch.nn.Parameter(torch.ones(8))
    opt = LaProp([p], lr=1e-2, agc=0.3, warmup=0)
    p.grad = torch.full((8,), 1e30)
    opt.step()
    assert torch.isfinite(p).all() and (p - 1).abs().max() <= 1e-2 + 1e-6
