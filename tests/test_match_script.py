"""`make run`'s script (scripts/airhockey_match.py): options, fallbacks, summary helpers."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
from ros_harness import REPO

SCRIPT = REPO / "scripts" / "airhockey_match.py"


def load_script():
    spec = importlib.util.spec_from_file_location("airhockey_match", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["airhockey_match"] = module  # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


match = load_script()


def run(*args: str, env: dict | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


@pytest.mark.parametrize(
    ("args", "why"),
    [
        (["--steps", "0"], "--steps must be positive"),
        (["--rtf", "2"], "--rtf needs --realtime"),
        (["--realtime", "--rtf", "nan"], "--rtf must be a positive number"),
        (["--record", "match.bag"], "--record needs a .mcap path"),
        (["--video", "match.avi"], "--video needs a .gif or .mp4 path"),
    ],
)
def test_when_options_are_bad_expect_usage_error_and_exit_2(args, why) -> None:
    result = run(*args)
    assert result.returncode == 2
    assert why in result.stderr


def test_when_opponent_policy_does_not_exist_expect_one_line_and_exit_2(tmp_path) -> None:
    result = run("--opponent", str(tmp_path / "no_such_agent"), "--left", "baseline")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "--opponent" in lines[0] and "no such path" in lines[0]


def test_when_profile_is_built_expect_lockstep_bridge_ik_and_policies_per_arm() -> None:
    opts = match.MatchOptions(steps=400, left="hold", opponent="baseline", seed=7)
    profile = match.match_profile(opts, match.default_config_dir())
    nodes = {n.label: n for n in profile.nodes}
    bridge = nodes["sim_bridge"]
    assert bridge.on_exit == "shutdown"
    assert bridge.params["mode"] == "lockstep" and bridge.params["match_steps"] == 400
    assert bridge.params["seed"] == 7 and bridge.params["start_paused"] is True
    assert nodes["left/ik_node"].params["lockstep"] is True
    assert nodes["left/ik_node"].params["ik_mode"] == "paper"
    assert nodes["left/policy_node"].params["policy"] == "hold"
    assert nodes["right/policy_node"].params["policy"] == "baseline"
    assert nodes["right/policy_node"].params["match_steps"] == 400


def test_when_ik_mode_is_chosen_expect_both_ik_nodes_on_it() -> None:
    opts = match.MatchOptions(ik_mode="posture")
    nodes = {n.label: n for n in match.match_profile(opts, match.default_config_dir()).nodes}
    assert nodes["left/ik_node"].params["ik_mode"] == nodes["right/ik_node"].params["ik_mode"]
    assert nodes["right/ik_node"].params["ik_mode"] == "posture"


def test_when_realtime_expect_paced_bridge_and_ik_without_lockstep_wait() -> None:
    opts = match.MatchOptions(realtime=True, rtf=2.5, record=Path("/tmp/x.mcap"))
    nodes = {n.label: n for n in match.match_profile(opts, match.default_config_dir()).nodes}
    assert nodes["sim_bridge"].params["mode"] == "realtime"
    assert nodes["sim_bridge"].params["real_time_factor"] == 2.5
    assert nodes["sim_bridge"].params["record_mcap"] == "/tmp/x.mcap"
    assert nodes["right/ik_node"].params["lockstep"] is False


def test_when_policy_logs_several_timing_reports_expect_them_combined() -> None:
    log = (
        "[INFO] [1.0] [left.policy_node]: inference over 100 steps: mean 1.00 ms, p50 0.90 ms, "
        "p99 3.00 ms, max 4.00 ms; dropped 0; rejected inputs 0\n"
        "[left.policy_node] final: inference over 300 steps: mean 2.00 ms, p50 1.90 ms, "
        "p99 5.00 ms, max 9.50 ms; dropped 2; rejected inputs 0\n"
    )
    stats = match.inference_stats(log)
    assert stats == {
        "count": 400,
        "mean_ms": 1.75,
        "worst_period_p99_ms": 5.0,
        "max_ms": 9.5,
        "dropped": 2,
    }
    assert match.inference_stats("no reports") == {"count": 0}


def test_when_latencies_are_summarised_expect_percentiles_in_ms() -> None:
    stats = match.percentiles_ms([0.001 * k for k in range(1, 101)])
    assert stats["count"] == 100
    assert stats["p50_ms"] == pytest.approx(50.5)
    assert stats["p99_ms"] == pytest.approx(99.01)
    assert stats["max_ms"] == pytest.approx(100.0)
    assert match.percentiles_ms([]) == {"count": 0}


def test_when_the_match_is_under_way_expect_a_progress_line_with_step_score_and_fouls() -> None:
    from airhockey_msgs.msg import GameState

    game = GameState(step=1200, score_left=2, score_right=1, faults_left=0, faults_right=1)
    game.penalty_points_left, game.penalty_points_right = 1.5, 0.0
    line = match.progress_line(game, 3000)
    assert line == "step 1200/3000, score 2 : 1, fouls 0 : 1, penalty points 1.5 : 0"


def test_when_final_observation_has_no_answer_expect_it_left_out_of_latency() -> None:
    trace = match.ArmTrace(observed={0: 1.0, 20_000_000: 2.0, 40_000_000: 3.0})
    arrivals = {0: 1.5, 20_000_000: 2.25, 40_000_000: 9.0}  # step 2 = the end of a 2-step match
    assert trace.latencies(arrivals, steps=2) == [0.5, 0.25]


@pytest.mark.ros
@pytest.mark.slow
def test_when_ensemble_is_not_shipped_expect_baseline_fallback_recording_and_video(
    tmp_path, ros_env
) -> None:
    """`make run` with the default agent: until trained checkpoints ship, it must still play."""
    env = {**ros_env, "AIRHOCKEY_CHECKPOINTS": str(tmp_path / "no_checkpoints")}
    mcap, gif = tmp_path / "match.mcap", tmp_path / "match.gif"
    result = run(
        *("--steps", "60", "--seed", "1", "--log-dir", str(tmp_path / "runs")),
        *("--record", str(mcap), "--video", str(gif)),
        env=env,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    fallback = [line for line in result.stdout.splitlines() if "not shipped yet" in line]
    assert len(fallback) == 1 and "left plays baseline" in fallback[0]
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["left"] == "baseline" and summary["right"] == "baseline"
    assert summary["match_over"] and summary["steps"] == 60
    assert any("fell back to baseline" in note for note in summary["notes"])
    assert summary["record"] == str(mcap) and mcap.stat().st_size > 0
    assert summary["video"] == str(gif) and gif.read_bytes()[:6] == b"GIF89a"
    assert summary["latency"]["left"]["observation_to_command"]["count"] == 60


@pytest.mark.ros
@pytest.mark.slow
def test_when_ensemble_checkpoints_exist_expect_the_ensemble_to_play_the_match(
    tmp_path, ros_env
) -> None:
    """The default agent once checkpoints ship (here: three tiny untrained models)."""
    from airhockey_policy.agent.policy_files import write_policy_dir
    from airhockey_policy.dreamer.agent import DreamerAgent
    from airhockey_policy.dreamer.checkpoint import save_checkpoint
    from airhockey_policy.dreamer.config import preset

    tiny = {"deter": 32, "hidden": 8, "classes": 4, "stoch": 4, "units": 16, "blocks": 4}
    root = tmp_path / "checkpoints"
    for seed, strategy in enumerate(("balanced", "aggressive", "defensive")):
        agent = DreamerAgent(preset("size1m", bins=15, **tiny), 40, 2, device="cpu", seed=seed)
        write_policy_dir(root / strategy, strategy, lambda p, a=agent: save_checkpoint(p, a))
    env = {**ros_env, "AIRHOCKEY_CHECKPOINTS": str(root)}
    result = run(*("--steps", "60", "--log-dir", str(tmp_path / "runs")), env=env, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "not shipped yet" not in result.stdout
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["left"] == "ensemble" and summary["match_over"] and summary["steps"] == 60
    # every step answered by the ensemble (its inference report may be cut by a slow stop)
    assert summary["latency"]["left"]["observation_to_target"]["count"] == 60
    (log,) = (tmp_path / "runs").glob("*/left.policy_node.log")
    assert "policy=ensemble (EnsemblePolicy)" in log.read_text()
