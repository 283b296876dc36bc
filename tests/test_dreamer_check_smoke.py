"""Smoke version of experiments/tools/dreamer_check.py: a few hundred pendulum steps end to end."""

from __future__ import annotations

import dreamer_check
import numpy as np
import pendulum_task
import pytest
from dreamer_fixtures import one_torch_thread  # noqa: F401 (autouse fixture)


def test_when_pendulum_hangs_still_at_bottom_expect_known_cost_and_no_motion():
    env = pendulum_task.PendulumBatch(1, seed=0)
    env.reset()
    env.theta[:], env.thdot[:] = np.pi, 0.0
    _, reward, first, last, _ = env.step(np.zeros((1, 1)))
    assert np.isclose(reward[0], -(np.pi**2)) and not first[0] and not last[0]
    assert np.isclose(env.theta[0], np.pi, atol=1e-9)


def test_when_episode_ends_expect_is_last_then_a_fresh_is_first_step_with_zero_reward():
    env = pendulum_task.PendulumBatch(2, seed=0)
    env.reset()
    flags = [env.step(np.zeros((2, 1)))[2:4] for _ in range(201)]
    assert flags[199][1].all() and not flags[198][1].any()
    first, last = flags[200]
    assert first.all() and not last.any()


@pytest.mark.slow
def test_when_training_a_few_hundred_steps_expect_finite_learning_and_logged_returns(tmp_path):
    cfg = dreamer_check.CheckConfig(
        steps=300,
        envs=2,
        random_steps=100,
        eval_every=300,
        eval_episodes=2,
        episode_steps=50,
        dreamer={
            "deter": 64,
            "hidden": 32,
            "units": 32,
            "classes": 4,
            "stoch": 8,
            "blocks": 4,
            "batch_size": 8,
            "batch_length": 16,
            "imag_horizon": 5,
            "train_ratio": 40.0,
            "lr": 3e-4,
            "warmup": 10,
            "replay_capacity": 10_000,
        },
    )
    agent, rows, metrics = dreamer_check.train(cfg)
    assert agent.updates == len(metrics) >= 55
    assert all(np.isfinite(m["loss_total"]) for m in metrics)
    assert np.mean([m["loss_wm"] for m in metrics[-10:]]) < np.mean(
        [m["loss_wm"] for m in metrics[:10]]
    )
    kinds = [r.kind for r in rows]
    assert kinds.count("train") == 4 and kinds.count("eval") == 1
    assert all(-1000 < r.episode_return <= 0 for r in rows)  # 50 steps, cost <= 16.3 each
    dreamer_check.write_csv(rows, tmp_path / "curve.csv")
    dreamer_check.plot(rows, tmp_path / "curve.png", "smoke")
    assert (tmp_path / "curve.png").stat().st_size > 1000
    assert len((tmp_path / "curve.csv").read_text().splitlines()) == len(rows) + 1
