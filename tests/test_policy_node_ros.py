"""policy_node over ROS: targets for baseline/hold, malformed input rejected, load failures."""

import json

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import JOINT_NAMES, Q0
from builtin_interfaces.msg import Time
from ensemble_fakes import write_untrained_policies
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState

from airhockey_bringup import interfaces
from airhockey_msgs.msg import MalletTarget, PuckState

pytestmark = pytest.mark.ros

ARM = "left"
FRAME = interfaces.base_frame(ARM)


class Inputs:
    """Probe-side publishers of the three inputs of the node."""

    def __init__(self, probe, timeout: float = 30.0) -> None:
        """`timeout`: s to wait for the node's subscriptions (it loads its policy first)."""
        self.probe = probe
        self.joints = probe.publisher(interfaces.joint_states(ARM), JointState)
        self.puck = probe.publisher(interfaces.puck(ARM), PuckState)
        self.opponent = probe.publisher(interfaces.opponent_mallet(ARM), PointStamped)
        self.targets = probe.subscribe(interfaces.mallet_target(ARM), MalletTarget)
        for pub in (self.joints, self.puck, self.opponent):
            probe.wait_for_subscribers(pub, timeout=timeout)
        probe.wait_for_publishers(interfaces.mallet_target(ARM), timeout=timeout)

    @staticmethod
    def stamp(step: int) -> Time:
        ns = step * 20_000_000
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def joint_state(self, step: int, q=Q0, names=JOINT_NAMES) -> JointState:
        msg = JointState()
        msg.header.stamp = self.stamp(step)
        msg.name = list(names)
        msg.position = [float(v) for v in q][: len(names)]
        msg.velocity = [0.0] * len(msg.position)
        return msg

    def puck_state(self, step: int, x=1.9, y=0.1, vx=-0.3) -> PuckState:
        msg = PuckState()
        msg.header.stamp = self.stamp(step)
        msg.header.frame_id = FRAME
        msg.position.x, msg.position.y, msg.position.z = x, y, 0.1
        msg.velocity.x = vx
        msg.tracked = True
        return msg

    def opponent_point(self, step: int) -> PointStamped:
        msg = PointStamped()
        msg.header.stamp = self.stamp(step)
        msg.header.frame_id = FRAME
        msg.point.x, msg.point.y, msg.point.z = 2.37, 0.0, 0.1645
        return msg

    def send(self, step: int, joints_first: bool = False, **puck: float) -> None:
        msgs = [
            (self.puck, self.puck_state(step, **puck)),
            (self.opponent, self.opponent_point(step)),
        ]
        joints = (self.joints, self.joint_state(step))
        for pub, msg in [joints, *msgs] if joints_first else [*msgs, joints]:
            pub.publish(msg)

    def target_for(self, step: int, timeout: float = 20.0) -> MalletTarget:
        stamp = self.stamp(step)
        self.probe.spin_until(
            lambda: any(m.header.stamp == stamp for m in self.targets.messages),
            timeout,
            f"a mallet target stamped {stamp}",
        )
        return next(m for m in self.targets.messages if m.header.stamp == stamp)


def _start(ros_processes, policy: str, **params):
    return ros_processes.start_node(
        "airhockey_policy",
        "policy_node",
        name="policy_node",
        namespace=f"/{ARM}",
        params={"policy": policy, "stats_period": 1.0, **params},
    )


def test_when_hold_policy_gets_inputs_expect_target_at_fk_stamped_with_joint_state(
    ros_processes, ros_probe
):
    _start(ros_processes, "hold")
    inputs = Inputs(ros_probe)
    inputs.send(1)
    target = inputs.target_for(1)
    assert target.header.frame_id == FRAME
    assert target.strategy == MalletTarget.STRATEGY_HOLD
    expected = ArmKinematics().fk(Q0)[:2]
    np.testing.assert_allclose([target.position.x, target.position.y], expected, atol=1e-9)
    inputs.send(2, joints_first=True)  # joint state before its puck/opponent: still one step
    assert inputs.target_for(2).strategy == MalletTarget.STRATEGY_HOLD
    ros_processes.assert_alive()


def test_when_baseline_plays_a_puck_track_expect_one_target_per_joint_state(
    ros_processes, ros_probe
):
    _start(ros_processes, "baseline")
    inputs = Inputs(ros_probe)
    for step in range(1, 16):
        inputs.send(step, x=2.1 - 0.02 * step, vx=-1.0)
        target = inputs.target_for(step)
        assert target.strategy == MalletTarget.STRATEGY_BASELINE
        assert np.isfinite([target.position.x, target.position.y]).all()
    stamps = [m.header.stamp for m in inputs.targets.messages]
    assert stamps == [inputs.stamp(s) for s in range(1, 16)]
    ros_processes.assert_alive()


def _wait_log(probe, child, text: str) -> None:
    probe.spin_until(lambda: text in child.log_tail(20000), 20.0, f"log line {text!r}")


def test_when_inputs_are_malformed_expect_reasons_logged_and_no_target_from_them(
    ros_processes, ros_probe
):
    node = _start(ros_processes, "hold")
    inputs = Inputs(ros_probe)
    inputs.send(1)
    inputs.target_for(1)
    inputs.joints.publish(inputs.joint_state(1))  # the same step again: must not step twice
    _wait_log(ros_probe, node, "joint_states stamp 0.020 already stepped")
    inputs.puck.publish(inputs.puck_state(2))
    inputs.opponent.publish(inputs.opponent_point(2))
    inputs.joints.publish(inputs.joint_state(2, names=JOINT_NAMES[:6]))
    _wait_log(ros_probe, node, "joint_states lacks joints ['joint7']")
    bad_q = Q0.copy()
    bad_q[3] = np.nan
    inputs.joints.publish(inputs.joint_state(3, q=bad_q))
    _wait_log(ros_probe, node, "joint_states.position has non-finite values")
    inputs.puck.publish(inputs.puck_state(4, x=float("inf")))
    _wait_log(ros_probe, node, "puck.position has non-finite values")
    inputs.send(5)
    inputs.target_for(5)
    stamps = [m.header.stamp for m in inputs.targets.messages]
    assert stamps == [inputs.stamp(1), inputs.stamp(5)]
    ros_processes.assert_alive()


def _exit_line(ros_processes, policy: str) -> str:
    child = _start(ros_processes, policy)
    assert child.popen.wait(timeout=60) == 2
    lines = [line for line in child.log_tail(20000).splitlines() if "policy_node:" in line]
    assert len(lines) == 1, child.log_tail()
    return lines[0]


def test_when_a_parameter_has_the_wrong_type_expect_exit_2_with_one_clear_line(ros_processes):
    child = _start(ros_processes, "hold", seed="abc")
    assert child.popen.wait(timeout=60) == 2
    lines = [line for line in child.log_tail(20000).splitlines() if "policy_node:" in line]
    assert len(lines) == 1 and "'seed'" in lines[0] and "INTEGER" in lines[0], child.log_tail()
    assert "Traceback" not in child.log_tail(20000)


def test_when_checkpoint_is_missing_expect_exit_2_with_one_clear_line(ros_processes, tmp_path):
    missing = tmp_path / "no_such_policy"
    line = _exit_line(ros_processes, str(missing))
    assert "cannot load policy" in line and str(missing) in line


def test_when_inference_backend_is_unknown_expect_exit_2_naming_the_choices(ros_processes):
    child = _start(ros_processes, "hold", inference_backend="tensorrt")
    assert child.popen.wait(timeout=60) == 2
    lines = [line for line in child.log_tail(20000).splitlines() if "policy_node:" in line]
    assert len(lines) == 1 and "inference_backend must be one of" in lines[0], child.log_tail()


def test_when_checkpoint_is_corrupt_expect_exit_2_with_one_clear_line(ros_processes, tmp_path):
    policy_dir = tmp_path / "corrupt"
    policy_dir.mkdir()
    (policy_dir / "agent.json").write_text(
        json.dumps({"format": "airhockey-policy/1", "strategy": "balanced"})
    )
    (policy_dir / "agent.pt").write_bytes(b"\x00 not a torch file")
    line = _exit_line(ros_processes, str(policy_dir))
    assert "cannot load policy" in line and "agent.pt" in line


@pytest.mark.slow
def test_when_checkpoint_is_for_another_observation_size_expect_exit_2(ros_processes, tmp_path):
    root = write_untrained_policies(tmp_path, obs_dim=30)
    line = _exit_line(ros_processes, str(root / "balanced"))
    assert "failed its warm-up step" in line and "30" in line


@pytest.mark.slow
def test_when_ensemble_concedes_over_ros_expect_targets_switch_to_aggressive(
    ros_processes, ros_env, ros_probe, tmp_path
):
    ros_env["AIRHOCKEY_CHECKPOINTS"] = str(write_untrained_policies(tmp_path))
    _start(ros_processes, "ensemble", match_steps=3000)
    inputs = Inputs(ros_probe, timeout=180.0)  # three models to load on a shared machine
    centre = 1.51  # robot-frame x of the centre line
    track = [(centre - 0.3, 0.0), (centre - 0.6, -2.0), (centre - 0.95, -2.0), (centre - 0.4, 0.0)]
    for step, (x, vx) in enumerate(track, start=1):
        inputs.send(step, x=x, y=0.0, vx=vx)
        target = inputs.target_for(step, timeout=60.0)
        assert np.isfinite([target.position.x, target.position.y]).all()
    strategies = [m.strategy for m in inputs.targets.messages]
    assert strategies[0] == MalletTarget.STRATEGY_BALANCED
    assert strategies[-1] == MalletTarget.STRATEGY_AGGRESSIVE  # the goal against was seen
    ros_processes.assert_alive()
