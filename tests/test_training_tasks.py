"""Training tasks (tasks.py): hit, defend and prepare episodes, their rewards, task changes."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_policy.agent.observation import X_HALF_RANGE, Y_HALF_RANGE
from airhockey_policy.agent.policy_files import recorded_ik_mode
from airhockey_policy.hold import HoldPolicy
from airhockey_training.aim import MISS, shot_margin
from airhockey_training.config import apply_overrides
from airhockey_training.env import EnvConfig, TrainingEnv
from airhockey_training.presets import make_preset
from airhockey_training.task_trials import ScriptedLearner, TrialSpec, run_trial, summarise
from airhockey_training.tasks import (
    GOAL_LINE_X,
    HITTABLE_Y,
    Defend,
    EpisodeState,
    Hit,
    Prepare,
    PuckStart,
    make_task,
    with_task,
)


@dataclass(frozen=True)
class ShotAtOpponentGoal(Hit):
    """A hit episode whose puck already flies into the opponent's goal."""

    def start(self, rng: np.random.Generator) -> PuckStart:
        return PuckStart(np.array([2.3, 0.1]), np.array([3.0, 0.0]))  # beside its mallet


def play(env: TrainingEnv, steps: int):
    """The learner's arm holds still; returns the last step (or the one that ended it)."""
    actor = ScriptedLearner(env, HoldPolicy(env.kin))
    obs, first, out = env.reset(), True, None
    for _ in range(steps):
        out = env.step(actor.act(obs[None], np.array([first]))[0])
        obs, first = out.obs, False
        if out.is_last:
            break
    return out


def hold_env(task, seed: int = 0) -> TrainingEnv:
    return TrainingEnv(EnvConfig(task=task), lambda: ("hold", HoldPolicy()), seed=seed)


def world_puck(x: float, y: float, speed: float = 0.0):
    """A true puck state in the world frame: at (x, y), moving along x at `speed` m/s."""
    from airhockey_sim_bridge.sim.match import PuckWorldState

    return PuckWorldState(np.array([x, y, 0.0]), 0.0, np.array([speed, 0.0, 0.0]))


def test_when_hit_puck_enters_goal_expect_success_and_episode_end():
    env = hold_env(ShotAtOpponentGoal())
    out = play(env, 50)
    assert out.is_last and out.is_terminal and out.success
    assert out.episode_length < 10 and out.episode_reward == 1.0
    assert env.report()["arms"][env.side.value]["goals"] == 1


def test_when_hit_serve_is_left_alone_expect_truncation_at_500_steps_without_success():
    env = hold_env(Hit(), seed=3)
    first = env.reset()
    assert first[26] < 0.0  # the serve rests on the learner's half (normalised x < 0)
    out = play(env, 600)
    assert out.is_last and not out.is_terminal and not out.success
    assert out.episode_length == 500 and out.episode_reward == 0.0


def obs_with(
    puck: tuple[float, float],
    mallet: tuple[float, float],
    vx: float = 0.0,
    opponent: tuple[float, float] = (BASE_OFFSET_X, 0.0),
):
    """A 40-value observation: the puck (robot xy, moving at vx m/s), the own mallet and the
    opponent's mallet."""

    def norm(x: float, y: float) -> list[float]:
        return [(x - BASE_OFFSET_X) / X_HALF_RANGE, y / Y_HALF_RANGE]

    obs = np.zeros(40)
    track = [norm(puck[0] - vx * 0.02 * (9 - k), puck[1]) for k in range(10)]
    obs[8:28] = np.ravel(track)
    obs[32:36] = norm(*mallet) * 2
    obs[36:40] = norm(*opponent) * 2
    return obs


def test_hit_shaping_pays_for_reaching_the_puck_and_for_hitting_it_forwards():
    task = Hit(discount=1.0)
    far = obs_with((1.2, 0.1), (0.65, 0.0))
    near = obs_with((1.2, 0.1), (1.12, 0.08))
    gained = task.approach * (np.hypot(0.55, 0.1) - 0.0825)
    assert task.reward(far, near, False) == pytest.approx(gained, abs=0.01)
    struck = obs_with((1.25, 0.1), (1.15, 0.08), vx=2.0)  # moving: no distance term any more
    assert task.reward(near, struck, False) > 0.3
    parked = task.reward(near, near, False)
    assert parked == 0.0  # staying at the puck earns nothing
    assert task.reward(struck, struck, True) == pytest.approx(-task.potential(struck))


def test_hit_shaping_pays_a_strike_at_the_goal_more_than_one_as_fast_into_a_corner():
    task = Hit(discount=1.0)
    puck = (1.25, 0.2)
    near = obs_with(puck, (1.17, 0.2))
    run = BASE_OFFSET_X + X_HALF_RANGE - puck[0]  # to the opponent's goal line

    def struck(vy: float) -> np.ndarray:
        """The puck just left the mallet at vx = 2 m/s and `vy`."""
        obs = obs_with(puck, (1.17, 0.2), vx=2.0)
        ys = [puck[1] - vy * 0.02 * (9 - k) for k in range(10)]
        obs[9:28:2] = np.asarray(ys) / Y_HALF_RANGE
        return obs

    at_goal = struck(-2.0 * puck[1] / run)
    at_corner = struck(2.0 * 0.25 / run)
    assert task.reward(near, at_goal, False) > task.reward(near, at_corner, False) + 0.5
    forward_only = Hit(discount=1.0, aim_width=0.0)  # vx alone: the same for both
    assert forward_only.reward(near, at_goal, False) == pytest.approx(
        forward_only.reward(near, at_corner, False), abs=1e-9
    )


HOLD_MALLET = np.array([2.383, -0.012])  # where hold's mallet rests, the learner's robot frame


@dataclass(frozen=True)
class Shot(Hit):
    """A hit episode whose puck starts at `origin` moving at `speed` m/s, `angle` deg off x."""

    origin: tuple[float, float] = (1.05, 0.0)
    speed: float = 2.5
    angle: float = 0.0

    def start(self, rng: np.random.Generator) -> PuckStart:
        a = np.deg2rad(self.angle)
        return PuckStart(np.array(self.origin), self.speed * np.array([np.cos(a), np.sin(a)]))


def shot_velocity(angle: float, speed: float = 2.5) -> np.ndarray:
    return speed * np.array([np.cos(np.deg2rad(angle)), np.sin(np.deg2rad(angle))])


def test_when_a_shot_heads_for_holds_mallet_expect_a_negative_margin_and_beside_it_positive():
    origin = np.array([1.05, 0.0])
    assert shot_margin(origin, shot_velocity(0.0), HOLD_MALLET) < -0.05  # into the mallet
    assert shot_margin(origin, shot_velocity(4.0), HOLD_MALLET) > 0.0  # past it, in the mouth
    assert shot_margin(origin, shot_velocity(20.0), HOLD_MALLET) < -0.1  # wide of the goal
    assert shot_margin(origin, shot_velocity(34.0), HOLD_MALLET) > 0.0  # off the left rim, in
    assert shot_margin(origin, shot_velocity(120.0), HOLD_MALLET) == MISS  # backwards


def test_when_the_margin_says_goal_expect_the_simulated_shot_to_score_against_hold():
    env = hold_env(Shot())
    env.reset()
    assert np.allclose(env.learner_view.opponent_mallet[:2], HOLD_MALLET, atol=0.03)
    outcomes = {a: play(hold_env(Shot(angle=a)), 150).success for a in (0.0, 4.0, 20.0)}
    assert outcomes == {0.0: False, 4.0: True, 20.0: False}  # banks scatter: not pinned here


def test_hit_shaping_pays_a_strike_past_holds_mallet_more_than_one_into_it():
    task = Hit(discount=1.0)
    puck, mallet = (1.25, 0.0), (1.17, 0.0)
    near = obs_with(puck, mallet, opponent=tuple(HOLD_MALLET))

    def struck(angle: float) -> np.ndarray:
        """The puck just left the mallet at 2 m/s, `angle` deg off the table's axis."""
        obs = obs_with(puck, mallet, vx=2.0, opponent=tuple(HOLD_MALLET))
        vy = 2.0 * np.tan(np.deg2rad(angle))
        obs[9:28:2] = np.asarray([puck[1] - vy * 0.02 * (9 - k) for k in range(10)]) / Y_HALF_RANGE
        return obs

    past, into = task.reward(near, struck(4.5), False), task.reward(near, struck(0.0), False)
    assert past > into + 0.3
    assert task.reward(near, struck(-25.0), False) < past - 0.3  # wide of the mouth


def test_when_hit_curriculum_puts_the_mallet_behind_the_puck_expect_it_on_the_goal_line():
    task = Hit(behind_share=1.0)
    env = hold_env(task, seed=7)
    env.reset()
    puck = env.learner_view.puck_position[:2]
    mallet = env.mallet_position()
    goal = np.array([BASE_OFFSET_X + X_HALF_RANGE + 0.03165, 0.0])
    away = (puck - goal) / np.hypot(*(puck - goal))
    offset = mallet - puck
    assert 0.09 < offset @ away < 0.32  # behind the puck, seen from the opponent's goal
    assert abs(np.cross(away, offset)) < 0.03  # on the line through the goal centre
    assert np.hypot(*env.learner_view.puck_velocity[:2]) == 0.0  # the serve still at rest


def test_when_hit_curriculum_is_off_expect_the_serves_of_the_seeds_unchanged():
    task, plain, drawn = Hit(), np.random.default_rng(11), np.random.default_rng(11)
    for _ in range(5):
        serve = task.start(drawn)
        assert task.mallet_start(drawn, serve) is None  # no draw: the next serve is the same
        np.testing.assert_array_equal(serve.position, task.start(plain).position)


def test_defend_shots_start_on_the_far_half_and_head_for_the_goal_mouth():
    task = Defend()
    rng = np.random.default_rng(0)
    for _ in range(200):
        start = task.start(rng)
        (x, y), (vx, vy) = start.position, start.velocity
        assert BASE_OFFSET_X + 0.2 <= x <= BASE_OFFSET_X + 0.6 and abs(y) <= 0.35
        assert 1.5 <= np.hypot(vx, vy) <= 3.5 + 1e-9 and vx < 0.0
        y_goal = y + vy / vx * (GOAL_LINE_X - x)  # where the straight line meets the goal line
        assert abs(y_goal) <= 0.1 + 1e-9 or abs(y_goal) > 0.5  # in the mouth, or via a rim


def test_defend_shot_reaches_goal_when_learner_holds():
    trials = [run_trial(TrialSpec("defend", "hold", seed)) for seed in range(5000, 5020)]
    outcomes = [t.outcome for t in trials]
    assert outcomes.count("conceded") >= 10  # most shots beat a mallet that does not move
    assert outcomes.count("success") >= 3  # some hit it, or miss: stopped, or back over
    assert all(t.steps <= 150 for t in trials)


def test_when_defend_puck_goes_back_over_the_centre_line_expect_success():
    task = Defend()
    from airhockey_description.frames import Side
    from airhockey_sim_bridge.sim.match import StepEvents

    state = EpisodeState(Side.LEFT)  # the left arm's half is world x < 0
    assert task.judge(state, StepEvents(), world_puck(0.3, 0.0, -2.0)) == (0.0, False, False)
    assert task.judge(state, StepEvents(), world_puck(-0.4, 0.0, -2.0)) == (0.0, False, False)
    assert task.judge(state, StepEvents(), world_puck(0.05, 0.0, 1.0)) == (1.0, True, True)


def test_when_task_is_chosen_expect_pure_rl_against_hold_and_the_tournament_untouched():
    cpu = make_preset("cpu")
    hit = with_task(cpu, "hit")
    assert (hit.task, hit.demo_steps, hit.expert_labels) == ("hit", 0, False)
    assert hit.dreamer["bc_scale"] == 0.0 and hit.fixed_opponent == "hold"
    assert not hit.selfplay.enabled and hit.reward_shaping == 0.0 and hit.curriculum_starts == 0
    assert cpu.dreamer["bc_scale"] == 1.0  # the preset itself is not changed
    assert with_task(cpu, "tournament") == cpu
    hit.validate()
    with pytest.raises(ValueError, match="unknown hit fields"):
        apply_overrides(hit, ["task_rules.no_such_rule=1"]).validate()
    with pytest.raises(ValueError, match="own starts and shaping"):
        apply_overrides(hit, ["reward_shaping=0.5"]).validate()
    assert make_task("hit", {"max_steps": 300}).max_steps == 300


def test_when_a_task_run_moves_on_to_the_tournament_expect_pool_shaping_and_starts_back():
    cpu = make_preset("cpu")
    hit = apply_overrides(with_task(cpu, "hit"), ["selfplay.pinned=challenge_baseline"])
    match = with_task(hit, "tournament")
    assert match.task == "tournament" and match.fixed_opponent == ""
    assert match.selfplay.enabled and match.selfplay.pinned == "challenge_baseline"
    assert (match.reward_shaping, match.curriculum_starts) == (0.5, 0.25)
    # reinforcement learning goes on as it was: no demonstrations, labels or cloning
    assert (match.demo_steps, match.expert_labels, match.dreamer["bc_scale"]) == (0, False, 0.0)
    match.validate()


@pytest.mark.slow
def test_task_change_on_resume_keeps_learner(tmp_path, capsys):
    import torch
    from airhockey_training.checkpoints import current
    from airhockey_training.curves import read_csv
    from airhockey_training.trainer import Trainer
    from train import build_config, main, parse_args

    run = tmp_path / "run"
    args = ["--preset", "smoke", "--run-dir", str(run), "--no-progress", "--backend", "inline"]
    args += ["--workers", "0", "--set", "task_rules.max_steps=40"]
    assert main([*args, "--task", "hit", "--steps", "160"]) == 0
    before = torch.load(current(run).learner, weights_only=False)
    config = build_config(parse_args([*args, "--task", "defend", "--steps", "300"]))
    assert (config.task, config.dreamer["bc_scale"]) == ("defend", 0.0)
    assert config.task_rules == {"max_steps": 40}  # the old task's rules cleared, --set kept
    again = Trainer(config, run, progress_bar=False)
    assert again.agent.updates == before["updates"] > 0 and len(again.replay) == 0
    for name, module in again.agent.modules().items():  # the same weights carry over
        for key, value in module.state_dict().items():
            assert torch.equal(value.cpu(), before["modules"][name][key].cpu())
    change = again.progress.task_changes[-1]
    assert (change["from"], change["to"], change["updates"]) == ("hit", "defend", before["updates"])
    final = again.run()
    assert final.updates > before["updates"] and final.task == "defend"
    tasks = [r.task for r in read_csv(run / "episodes.csv")]
    assert tasks[0] == "hit" and tasks[-1] == "defend"
    assert json.loads((run / "progress.json").read_text())["task_changes"] == [change]
    # the exported policy names the IK step it learned with; task_check.py evaluates it so
    assert json.loads((run / "policy" / "agent.json").read_text())["ik_mode"] == "paper"
    assert recorded_ik_mode((str(run / "policy"),), "posture") == "paper"
    assert recorded_ik_mode(("hold",), "posture") == "posture"
    capsys.readouterr()


def test_task_check_prints_success_rate_and_json_for_a_scripted_agent(capsys):
    from task_check import main

    assert main(["--task", "hit", "--agent", "hold", "--episodes", "2", "--workers", "1"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    result = json.loads(lines[-1])
    assert "success 0%" in lines[0] and result["success_rate"] == 0.0
    assert result["outcomes"]["timeout"] == 2 and result["mean_steps"] == 500.0
    assert [t["seed"] for t in result["trials"]] == [5000, 5001]


def test_when_task_check_gets_a_damaged_policy_expect_one_line_and_exit_2(tmp_path, capsys):
    from airhockey_policy.agent.registry import CHECKPOINTS_DIR
    from task_check import main

    shipped = CHECKPOINTS_DIR / "aggressive"
    policy = tmp_path / "policy"
    policy.mkdir()
    (policy / "agent.json").write_text((shipped / "agent.json").read_text())
    (policy / "agent.pt").write_bytes(b"not a checkpoint" * 100)
    args = ["--task", "hit", "--agent", str(policy), "--episodes", "1", "--workers", "1"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "agent.pt" in err[0] and "damaged" in err[0]


def test_when_the_baseline_plays_hit_serves_expect_goals():
    trials = [run_trial(TrialSpec("hit", "baseline", seed)) for seed in range(5000, 5006)]
    assert any(t.success and t.goals == 1 for t in trials)
    assert all(t.success == (t.outcome == "success") for t in trials)


def test_when_hit_trials_are_played_expect_touches_and_strike_speeds_counted():
    # hold's mallet stays at home, short of every serve; the demonstrator strikes each puck.
    held = run_trial(TrialSpec("hit", "hold", 5000, rules=(("max_steps", 60),)))
    assert not held.touched and held.puck_peak == 0.0
    struck = [run_trial(TrialSpec("hit", "demonstrator", seed)) for seed in (5000, 5001)]
    assert all(t.touched and t.puck_peak > 0.5 for t in struck)
    summary = summarise([held, *struck])
    assert summary["touched"] == 2
    assert summary["touched_puck_peak_median"] == pytest.approx(
        float(np.median([t.puck_peak for t in struck])), abs=1e-3
    )


def test_when_exploration_noise_is_added_expect_the_demonstrators_goals_lost_reproducibly():
    # seeds the demonstrator scores from without noise; per-step noise of std 0.5 on its
    # normalised action (a learned actor's std is of that size) spoils both strikes
    for seed in (5004, 5007):
        clean = run_trial(TrialSpec("hit", "demonstrator", seed, ik_mode="posture"))
        noisy = TrialSpec("hit", "demonstrator", seed, ik_mode="posture", explore_std=0.5)
        assert clean.success and not run_trial(noisy).success
        assert run_trial(noisy) == run_trial(noisy)


def test_when_task_check_gets_a_negative_exploration_std_expect_exit_2(capsys):
    from task_check import main

    args = ["--task", "hit", "--agent", "hold", "--episodes", "1", "--explore-std", "-0.1"]
    assert main(args) == 2
    assert "--explore-std must be finite and >= 0" in capsys.readouterr().err


def test_prepare_starts_rest_against_a_side_rim_or_in_a_corner_never_where_a_hit_is_easy():
    task, rng = Prepare(), np.random.default_rng(0)
    kinds = set()
    for _ in range(500):
        start = task.start(rng)
        distance, y = BASE_OFFSET_X - start.position[0], start.position[1]
        assert not start.velocity.any() and 0.2 <= distance <= 0.94 and abs(y) < 0.4855
        side = distance <= 0.8 and abs(y) >= HITTABLE_Y
        corner = distance >= 0.8 and abs(y) >= 0.125  # beside the goal mouth
        assert side or corner
        kinds.add(("side" if side else "corner", np.sign(y)))
    assert len(kinds) == 4  # both kinds, on both sides


def test_when_prepared_puck_rests_in_the_hittable_region_expect_success_after_settling():
    from airhockey_description.frames import Side
    from airhockey_sim_bridge.sim.match import StepEvents

    task, state = Prepare(), EpisodeState(Side.LEFT)  # the left arm's half is world x < 0
    for _ in range(task.settle_steps - 1):
        assert task.judge(state, StepEvents(), world_puck(-0.5, 0.2)) == (0.0, False, False)
    assert task.judge(state, StepEvents(), world_puck(-0.5, 0.2)) == (1.0, True, True)
    moving = EpisodeState(Side.LEFT)
    for _ in range(2 * task.settle_steps):  # in the region but too fast to hit
        assert task.judge(moving, StepEvents(), world_puck(-0.5, 0.0, 1.0)) == (0.0, False, False)
    rim = EpisodeState(Side.LEFT)
    for _ in range(2 * task.settle_steps):  # resting, but still against the rim
        assert task.judge(rim, StepEvents(), world_puck(-0.5, 0.45)) == (0.0, False, False)
    assert task.judge(rim, StepEvents(), world_puck(0.01, 0.2, 0.5)) == (-1.0, True, False)


def test_prepare_shaping_pays_for_moving_the_puck_off_the_rim_into_the_region():
    task = Prepare(discount=1.0, approach=0.0)
    at_rim = obs_with((BASE_OFFSET_X - 0.5, 0.47), (0.65, 0.0))
    inside = obs_with((BASE_OFFSET_X - 0.5, 0.2), (0.65, 0.0))
    assert task.reward(at_rim, inside, False) == pytest.approx(0.47 - HITTABLE_Y, abs=1e-6)
    assert task.potential(inside) == 0.0


def test_when_hold_plays_prepare_expect_the_puck_left_at_the_rim_until_time_out():
    trials = [run_trial(TrialSpec("prepare", "hold", seed)) for seed in (5000, 5001)]
    assert all(t.outcome == "timeout" and t.steps == 500 and not t.success for t in trials)
