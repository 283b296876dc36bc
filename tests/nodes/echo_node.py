"""Test-only node: echoes every airhockey_msgs message type and serves every sim/IK service type.

Topics (relative, so they follow the namespace): ``in/<Type>`` -> ``out/<Type>`` for each message
type installed in airhockey_msgs. Services ``srv/<Type>`` answer from the request in a way the test
can check. ``latched/game_state`` carries one GameState (score_left=7) with the latched QoS.
"""

from __future__ import annotations

import contextlib
import importlib
import sys
from pathlib import Path

import rclpy
from airhockey_bringup.interfaces import LATCHED_QOS, STATE_QOS
from ament_index_python.packages import get_package_share_directory
from rclpy.executors import ExternalShutdownException
from std_srvs.srv import SetBool, Trigger

from airhockey_msgs.msg import GameState
from airhockey_msgs.srv import ResetMatch, StepSim


def message_types() -> list[type]:
    share = Path(get_package_share_directory("airhockey_msgs")) / "msg"
    module = importlib.import_module("airhockey_msgs.msg")
    return [getattr(module, p.stem) for p in sorted(share.glob("*.msg"))]


def on_reset(request: ResetMatch.Request, response: ResetMatch.Response) -> ResetMatch.Response:
    response.success = request.place_puck
    response.message = f"x={request.puck_position.x:g} side={request.start_side}"
    return response


def on_step(request: StepSim.Request, response: StepSim.Response) -> StepSim.Response:
    response.success = True
    response.step = 1000 + request.steps
    response.message = "stepped"
    return response


def on_pause(request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
    response.success = True
    response.message = "paused" if request.data else "running"
    return response


def on_trigger(_request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
    response.success = True
    response.message = "fault cleared"
    return response


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("echo_node")
    keep = []
    for msg_type in message_types():
        name = msg_type.__name__
        pub = node.create_publisher(msg_type, f"out/{name}", STATE_QOS)
        keep.append(node.create_subscription(msg_type, f"in/{name}", pub.publish, STATE_QOS))
    for srv_type, handler in (
        (ResetMatch, on_reset),
        (StepSim, on_step),
        (SetBool, on_pause),
        (Trigger, on_trigger),
    ):
        keep.append(node.create_service(srv_type, f"srv/{srv_type.__name__}", handler))
    latched = node.create_publisher(GameState, "latched/game_state", LATCHED_QOS)
    latched.publish(GameState(score_left=7))
    with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
        rclpy.spin(node)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
