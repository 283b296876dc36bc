"""Lambda-returns with terminals and cuts, the percentile return normaliser, the losses' shapes."""

from __future__ import annotations

import torch
from airhockey_policy.dreamer.actor_critic import PercentileNorm, lambda_return
from dreamer_fixtures import one_torch_thread  # noqa: F401 (autouse fixture)


def _reference(last, term, rew, boot, disc, lam):
    """R_t = r_{t+1} + live_{t+1} ((1 - cont_{t+1}) boot_{t+1} + cont_{t+1} R_{t+1})."""
    n, t_len = rew.shape
    out = torch.zeros(n, t_len - 1)
    for i in range(n):
        ret = boot[i, -1]
        for t in range(t_len - 2, -1, -1):
            live = (1 - term[i, t + 1]) * disc
            cont = (1 - last[i, t + 1]) * lam
            ret = rew[i, t + 1] + live * ((1 - cont) * boot[i, t + 1] + cont * ret)
            out[i, t] = ret
    return out


def test_when_no_terminals_and_lambda_one_expect_discounted_sum_plus_bootstrap():
    rew = torch.tensor([[0.0, 1.0, 2.0, 3.0]])
    boot = torch.tensor([[9.0, 9.0, 9.0, 10.0]])
    zeros = torch.zeros_like(rew)
    ret = lambda_return(zeros, zeros, rew, boot, disc=0.5, lam=1.0)
    assert torch.allclose(ret[0, 0], torch.tensor(1 + 0.5 * 2 + 0.25 * 3 + 0.125 * 10))
    assert torch.allclose(ret[0, 2], torch.tensor(3 + 0.5 * 10))


def test_when_lambda_zero_expect_one_step_td_targets():
    rew = torch.tensor([[0.0, 1.0, 2.0]])
    boot = torch.tensor([[5.0, 6.0, 7.0]])
    zeros = torch.zeros_like(rew)
    ret = lambda_return(zeros, zeros, rew, boot, disc=0.9, lam=0.0)
    assert torch.allclose(ret, torch.tensor([[1 + 0.9 * 6, 2 + 0.9 * 7]]))


def test_when_step_is_terminal_expect_no_value_flows_back_through_it():
    rew = torch.tensor([[0.0, 1.0, 5.0, 100.0]])
    term = torch.tensor([[0.0, 0.0, 1.0, 0.0]])
    boot = torch.full_like(rew, 50.0)
    ret = lambda_return(torch.zeros_like(rew), term, rew, boot, disc=0.99, lam=0.95)
    assert torch.allclose(ret[0, 1], torch.tensor(5.0))  # reward on arrival, nothing after
    assert torch.allclose(ret[0, 0], torch.tensor(1.0 + 0.99 * (0.05 * 50.0 + 0.95 * 5.0)))


def test_when_step_is_last_without_terminal_expect_bootstrap_from_its_value():
    rew = torch.tensor([[0.0, 1.0, 2.0, 1000.0]])
    last = torch.tensor([[0.0, 0.0, 1.0, 0.0]])
    boot = torch.tensor([[0.0, 3.0, 4.0, 7.0]])
    ret = lambda_return(last, torch.zeros_like(rew), rew, boot, disc=0.9, lam=0.95)
    assert torch.allclose(ret[0, 1], torch.tensor(2.0 + 0.9 * 4.0))


def test_when_random_inputs_expect_match_with_elementwise_recursion():
    g = torch.Generator().manual_seed(0)
    rew, boot = torch.randn(6, 9, generator=g), torch.randn(6, 9, generator=g)
    last = (torch.rand(6, 9, generator=g) < 0.2).float()
    term = (torch.rand(6, 9, generator=g) < 0.2).float()
    got = lambda_return(last, term, rew, boot, disc=0.97, lam=0.9)
    assert torch.allclose(got, _reference(last, term, rew, boot, 0.97, 0.9), atol=1e-6)


def test_when_returns_are_small_expect_scale_limited_to_one_else_ema_of_p95_minus_p5():
    norm = PercentileNorm(decay=0.99, limit=1.0, lo=5.0, hi=95.0)
    norm.update(torch.linspace(0.0, 0.5, 101))
    assert norm.scale().item() == 1.0
    for _ in range(2000):
        norm.update(torch.linspace(-100.0, 100.0, 1001))
    assert abs(norm.lo.item() + 90.0) < 0.1 and abs(norm.hi.item() - 90.0) < 0.1
    assert abs(norm.scale().item() - 180.0) < 0.2


def test_when_normaliser_updates_once_expect_one_percent_step_toward_percentiles():
    norm = PercentileNorm(decay=0.99, limit=1.0, lo=5.0, hi=95.0)
    norm.update(torch.linspace(0.0, 100.0, 101))
    assert torch.allclose(norm.lo, torch.tensor(0.05)) and torch.allclose(
        norm.hi, torch.tensor(0.95)
    )
