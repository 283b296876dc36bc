"""The compiled learner update (dreamer.compile) computes what the eager reference computes.

Both agents start from the same seed, see the same replayed batch and draw the same noise, so
losses, metrics and every parameter's gradient must agree to float tolerance; a compiled update
that fused or reordered something wrongly shows up here, not as a slower learning curve.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from airhockey_policy.dreamer.agent import DreamerAgent
from dreamer_fixtures import ACT, OBS, filled_replay, one_torch_thread, tiny_config  # noqa: F401


def _loss_and_grads(agent: DreamerAgent, batch: dict[str, np.ndarray]):
    total, metrics, post = agent.loss(batch)
    agent.opt.zero_grad(set_to_none=True)
    total.backward()
    grads = [p.grad.clone() if p.grad is not None else None for p in agent.parameters()]
    return total.detach(), {k: v.detach() for k, v in metrics.items()}, post, grads


@pytest.mark.slow
def test_when_update_is_compiled_expect_the_eager_losses_and_gradients():
    # imagination from the last 3 steps and the cloning term on: the cpu preset's code paths
    cfg = tiny_config(imag_last=3, bc_scale=1.0)
    eager = DreamerAgent(cfg, OBS, ACT, seed=7)
    compiled = DreamerAgent(tiny_config(imag_last=3, bc_scale=1.0, compile=True), OBS, ACT, seed=7)
    batch = filled_replay(cfg).sample(cfg.batch_size)
    batch["demo"][:, ::2] = True  # every other step labelled with a fixed action
    batch["demo_action"][:, ::2] = 0.3
    e_total, e_metrics, e_post, e_grads = _loss_and_grads(eager, batch)
    c_total, c_metrics, c_post, c_grads = _loss_and_grads(compiled, batch)
    torch.testing.assert_close(c_total, e_total, rtol=1e-5, atol=1e-6)
    assert set(c_metrics) == set(e_metrics)
    for key, value in e_metrics.items():
        torch.testing.assert_close(c_metrics[key], value, rtol=1e-4, atol=1e-5, msg=key)
    torch.testing.assert_close(c_post.deter, e_post.deter, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(c_post.stoch, e_post.stoch)
    assert sum(g is not None for g in e_grads) > 0
    for i, (c, e) in enumerate(zip(c_grads, e_grads, strict=True)):
        assert (c is None) == (e is None), f"parameter {i}: gradient presence differs"
        if e is not None:
            torch.testing.assert_close(c, e, rtol=1e-4, atol=1e-6, msg=f"parameter {i}")
    # the return normaliser's running percentiles are updated inside the compiled graph too
    torch.testing.assert_close(compiled.retnorm.lo, eager.retnorm.lo)
    torch.testing.assert_close(compiled.retnorm.hi, eager.retnorm.hi)


def test_when_update_noise_is_redrawn_expect_a_different_but_finite_loss():
    # the update is a pure function of its noise: the same generator state repeats the loss,
    # another draw changes it (the noise really feeds the posterior and the imagination)
    cfg = tiny_config()
    agent = DreamerAgent(cfg, OBS, ACT, seed=3)
    batch = filled_replay(cfg).sample(cfg.batch_size)
    state = agent.generator.get_state()
    retnorm = {k: v.clone() for k, v in agent.retnorm.state_dict().items()}
    first = agent.loss(batch)[0].detach()
    agent.generator.set_state(state)
    agent.retnorm.load_state_dict(retnorm)
    again = agent.loss(batch)[0].detach()
    other = agent.loss(batch)[0].detach()
    assert torch.equal(first, again)
    assert torch.isfinite(other) and not torch.equal(first, other)
