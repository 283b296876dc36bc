"""End-to-end training: a 2-worker smoke run, and resume after an interruption."""

from __future__ import annotations

import json

import numpy as np
import pytest
from airhockey_training.checkpoints import current
from airhockey_training.config import apply_overrides
from airhockey_training.curves import read_csv
from airhockey_training.presets import make_preset
from airhockey_training.selfplay import OpponentPool
from airhockey_training.trainer import Trainer


def smoke(steps: int, *extra: str):
    return apply_overrides(make_preset("smoke"), [f"total_steps={steps}", *extra])


def observation():
    from airhockey_description.limits import Q0
    from airhockey_description.types import ArmObservation

    return ArmObservation(
        puck_position=np.array([1.0, 0.1]),
        puck_yaw=0.0,
        puck_velocity=np.zeros(3),
        puck_tracked=True,
        joint_positions=Q0.copy(),
        joint_velocities=np.zeros(7),
        opponent_mallet=np.array([2.4, 0.0, 0.1645]),
        time=0.0,
        step=0,
    )


@pytest.mark.slow
def test_when_two_workers_train_a_few_hundred_steps_expect_checkpoint_curve_and_pool(tmp_path):
    from airhockey_policy.agent.dreamer_policy import DreamerPolicy

    run = tmp_path / "run"
    progress = Trainer(smoke(400, "workers=2", "backend=mp"), run, progress_bar=False).run()
    assert progress.env_steps >= 400 and progress.updates > 0 and progress.episodes >= 4
    assert current(run).learner.stat().st_size > 0
    assert (run / "curve.png").stat().st_size > 1000
    records = read_csv(run / "episodes.csv")
    assert len(records) == progress.episodes
    # The smoke preset's first 100 steps are demonstrations, the rest the learner's. Two workers
    # return their chunks in either order, so a demonstration episode may be recorded late.
    demo = [r.opponent.endswith("[demo]") for r in records]
    assert demo[0] and not all(demo)
    # Demonstration chunks are those requested before step 100 (two of 64 steps); an episode
    # begun in one may run on for up to max_episode_steps (50) in each worker.
    demo_steps = sum(r.length for r, d in zip(records, demo, strict=True) if d)
    assert demo_steps <= 2 * 64 + 2 * 50
    saved = json.loads((run / "progress.json").read_text())
    assert saved["env_steps"] == progress.env_steps
    pool = OpponentPool.open(run / "pool", capacity=25)
    assert len(pool) >= 2 and pool.entries[0].is_baseline
    for entry in pool.entries[1:]:
        policy = DreamerPolicy(pool.policy_path(entry))
        obs = observation()
        policy.reset(obs)
        target = policy.act(obs)
        assert np.all(np.isfinite(target.position))


@pytest.mark.slow
def test_when_run_is_resumed_expect_step_counters_and_pool_restored(tmp_path):
    run = tmp_path / "run"
    first = Trainer(smoke(200, "backend=inline", "workers=0"), run, progress_bar=False)
    done = first.run()
    pool_before = OpponentPool.open(run / "pool").names()
    again = Trainer(smoke(400, "backend=inline", "workers=0"), run, progress_bar=False)
    assert again.resumed
    assert (again.progress.env_steps, again.progress.updates) == (done.env_steps, done.updates)
    assert again.progress.episodes == done.episodes
    assert again.pool.names() == pool_before
    assert again.agent.updates == done.updates
    assert len(again.replay) == len(first.replay)
    final = again.run()
    assert final.env_steps >= 400 and final.updates > done.updates
    episodes = [r.episode for r in read_csv(run / "episodes.csv")]
    assert episodes == list(range(1, final.episodes + 1))  # no duplicates across the resume


def test_when_opponent_is_fixed_expect_every_episode_against_it_and_bad_spec_refused(tmp_path):
    from airhockey_training.env_worker import EnvWorker

    config = smoke(100, "fixed_opponent=hold")
    config.validate()
    chunk = EnvWorker(config, tmp_path, 0).collect(120, -1)
    assert len(chunk.episodes) >= 2  # the smoke preset truncates episodes at 50 steps
    assert {end.opponent for end in chunk.episodes} == {"hold"}
    with pytest.raises(ValueError, match="fixed_opponent"):
        smoke(100, "fixed_opponent=no_such_agent").validate()


def test_when_pool_pins_the_challenge_baseline_expect_it_to_play_entry_0(tmp_path):
    from airhockey_policy.challenge_baseline.agent import ChallengeBaselinePolicy
    from airhockey_training.env_worker import EnvWorker

    config = smoke(100, "selfplay.pinned=challenge_baseline")
    config.validate()
    OpponentPool.open(tmp_path / "pool")  # entry 0 only: every draw is the pinned one
    chunk = EnvWorker(config, tmp_path, 0).collect(120, -1)
    assert {end.opponent for end in chunk.episodes} == {"challenge_baseline"}
    worker = EnvWorker(smoke(100), tmp_path, 0)
    assert worker._draw_opponent()[0] == "baseline"  # the default pins the strong baseline
    assert isinstance(EnvWorker(config, tmp_path, 0)._draw_opponent()[1], ChallengeBaselinePolicy)
    with pytest.raises(ValueError, match=r"selfplay\.pinned"):
        smoke(100, "selfplay.pinned=hold").validate()


def test_when_demo_action_is_unknown_expect_clear_error():
    with pytest.raises(ValueError, match="demo_action"):
        smoke(100, "demo_action=raw").validate()


def test_when_demo_planner_is_set_expect_only_the_demonstrator_replanned(tmp_path):
    from airhockey_policy.baseline.planner import PlannerConfig
    from airhockey_training.env_worker import EnvWorker

    worker = EnvWorker(smoke(100, "demo_planner.line_up_tolerance=0.05"), tmp_path, 0)
    assert worker._demonstrator.policy.config.planner.line_up_tolerance == 0.05
    opponent = worker._opponent("baseline", "baseline")  # the opponent keeps its own planner
    assert opponent.config.planner.line_up_tolerance == PlannerConfig().line_up_tolerance


@pytest.mark.parametrize("expert_labels", [False, True])
def test_when_expert_labels_are_on_expect_learner_steps_labelled_by_demonstrator(
    tmp_path, expert_labels
):
    from airhockey_training.env_worker import EnvWorker

    config = smoke(100, f"expert_labels={str(expert_labels).lower()}")
    worker = EnvWorker(config, tmp_path, 0)
    demo = worker.collect(60, -1, demo=True)  # demonstrator episodes: always labelled
    played = ~demo.is_last
    assert demo.demo[played].all() and not demo.demo[~played].any()
    assert np.array_equal(demo.demo_action[played], demo.action[played])
    while not demo.is_last[-1]:  # finish the demonstrator's episode
        demo = worker.collect(1, -1, demo=True)
    own = worker.collect(60, -1)  # the learner's (random) policy plays
    played = ~own.is_last
    assert own.demo[played].all() == expert_labels and not own.demo[~played].any()
    if expert_labels:  # labels are the demonstrator's choice, not the random action played
        assert np.abs(own.demo_action[played] - own.action[played]).mean() > 0.1
        assert np.abs(own.demo_action).max() <= 1.0
