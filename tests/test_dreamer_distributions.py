"""Numerical pieces: symlog/symexp, two-hot, unimix categoricals, KL and free bits, actor dist."""

from __future__ import annotations

import math

import torch
from airhockey_policy.dreamer.distributions import (
    BoundedNormal,
    categorical_kl,
    free_bits,
    sample_onehot,
    symexp,
    symlog,
    twohot_bins,
    twohot_encode,
    twohot_loss,
    twohot_mean,
    unimix_logprobs,
)
from dreamer_fixtures import one_torch_thread  # noqa: F401 (autouse fixture)


def test_when_symexp_of_symlog_expect_identity_over_many_magnitudes():
    x = torch.tensor([-1e6, -123.4, -1.0, -1e-3, 0.0, 1e-3, 0.5, 7.0, 1e6], dtype=torch.float64)
    assert torch.allclose(symexp(symlog(x)), x, rtol=1e-12, atol=1e-12)
    assert symlog(torch.tensor(math.e - 1.0)).item() == torch.tensor(1.0).item()


def test_when_bins_are_built_expect_symmetric_with_exact_zero_and_symexp_ends():
    bins = twohot_bins(255)
    assert bins.shape == (255,)
    assert bins[127].item() == 0.0
    assert torch.equal(bins, -bins.flip(0))
    assert torch.isclose(bins[-1], symexp(torch.tensor(20.0)), rtol=1e-5)
    assert bool((bins[1:] > bins[:-1]).all())


def test_when_value_is_twohot_encoded_expect_weights_sum_to_one_and_decode_back():
    bins = twohot_bins(255)
    x = torch.tensor([-300.0, -2.5, 0.0, 0.01, 1.0, 42.0, 1e4])
    code = twohot_encode(x, bins)
    assert torch.allclose(code.sum(-1), torch.ones(len(x)))
    assert int((code > 0).sum(-1).max()) <= 2
    assert torch.allclose((code * bins).sum(-1), x, rtol=1e-5, atol=1e-5)


def test_when_value_is_outside_bins_expect_clamped_to_edge_bin():
    bins = twohot_bins(31, limit=3.0)
    code = twohot_encode(torch.tensor([1e9, -1e9]), bins)
    assert code[0, -1] == 1.0 and code[1, 0] == 1.0


def test_when_logits_are_uniform_expect_mean_exactly_zero():
    bins = twohot_bins(255)
    assert twohot_mean(torch.zeros(3, 255), bins).abs().max().item() == 0.0


def test_when_twohot_loss_is_minimised_expect_prediction_reaches_target():
    torch.manual_seed(0)
    bins = twohot_bins(255)
    logits = torch.zeros(2, 255, requires_grad=True)
    target = torch.tensor([3.7, -120.0])
    opt = torch.optim.Adam([logits], lr=0.5)
    for _ in range(300):
        opt.zero_grad()
        twohot_loss(logits, target, bins).sum().backward()
        opt.step()
    assert torch.allclose(twohot_mean(logits, bins), target, rtol=2e-2)


def test_when_unimix_is_applied_expect_every_class_at_least_mix_over_classes():
    logits = torch.tensor([[50.0, -50.0, -50.0, -50.0] * 2])
    probs = unimix_logprobs(logits, classes=4, unimix=0.01).exp()
    assert probs.shape == (1, 2, 4)
    assert torch.allclose(probs.sum(-1), torch.ones(1, 2))
    assert float(probs.min()) >= 0.01 / 4 - 1e-7


def test_when_distributions_are_equal_expect_zero_kl_else_positive_sum_over_groups():
    logp = unimix_logprobs(
        torch.randn(5, 3 * 4, generator=torch.Generator().manual_seed(1)), 4, 0.01
    )
    logq = unimix_logprobs(
        torch.randn(5, 3 * 4, generator=torch.Generator().manual_seed(2)), 4, 0.01
    )
    assert categorical_kl(logp, logp).abs().max() < 1e-6
    kl = categorical_kl(logp, logq)
    assert kl.shape == (5,) and bool((kl > 0).all())


def test_when_kl_is_below_free_bits_expect_no_gradient_and_value_clamped():
    kl = torch.tensor([0.3, 2.0], requires_grad=True)
    loss = free_bits(kl, 1.0)
    loss.sum().backward()
    assert loss.tolist() == [1.0, 2.0]
    assert kl.grad.tolist() == [0.0, 1.0]


def test_when_sampling_onehot_expect_valid_onehot_with_straight_through_gradient():
    logits = torch.randn(64, 8 * 4, generator=torch.Generator().manual_seed(0), requires_grad=True)
    logp = unimix_logprobs(logits, 4, 0.01)
    sample = sample_onehot(logp, torch.Generator().manual_seed(3))
    assert torch.allclose(sample.detach().sum(-1), torch.ones(64, 8))
    assert set(sample.detach().round().unique().tolist()) <= {0.0, 1.0}
    assert torch.allclose(sample.detach(), sample.detach().round(), atol=1e-6)
    (sample * torch.arange(4.0)).sum().backward()
    assert logits.grad is not None and logits.grad.abs().sum() > 0


def test_when_sampling_many_onehots_expect_frequencies_match_probabilities():
    logp = torch.log(torch.tensor([[[0.1, 0.2, 0.3, 0.4]]])).expand(20000, 1, 4)
    freq = sample_onehot(logp, torch.Generator().manual_seed(0)).mean((0, 1))
    assert torch.allclose(freq, torch.tensor([0.1, 0.2, 0.3, 0.4]), atol=0.015)


def test_when_actor_raw_output_is_extreme_expect_mean_and_std_bounded():
    raw = torch.tensor([[1e3, -1e3, 1e3, -1e3]])
    dist = BoundedNormal(raw, minstd=0.1, maxstd=1.0)
    assert dist.mean.abs().max() <= 1.0
    assert torch.allclose(dist.std, torch.tensor([[1.0, 0.1]]))
    x = torch.tensor([[0.5, -0.2]])
    ref = torch.distributions.Normal(dist.mean, dist.std)
    assert torch.allclose(dist.log_prob(x), ref.log_prob(x).sum(-1))
    assert torch.allclose(dist.entropy(), ref.entropy().sum(-1))
