"""Topic and service names, frame names and QoS profiles: defined once, shared by every node.

Per arm (namespace ``/<arm>``, arms ``left`` and ``right``):

=============================  =================================  ==================
name                           type                               direction
=============================  =================================  ==================
/<arm>/joint_states            sensor_msgs/JointState             bridge -> IK, policy
/<arm>/joint_command           airhockey_msgs/JointCommand        IK -> bridge
/<arm>/mallet_target           airhockey_msgs/MalletTarget        policy -> IK
/<arm>/puck                    airhockey_msgs/PuckState           bridge -> policy (robot frame)
/<arm>/opponent_mallet         geometry_msgs/PointStamped         bridge -> policy (robot frame)
/<arm>/safety_status           airhockey_msgs/SafetyStatus        IK node (latched)
/<arm>/bridge_status           airhockey_msgs/SafetyStatus        bridge (latched)
/<arm>/ik/reset_fault          std_srvs/Trigger                   service of the IK node
/<arm>/ik/go_home              std_srvs/Trigger                   service of the IK node
=============================  =================================  ==================

Global: ``/game_state`` (GameState, latched), ``/match_report`` (MatchReport, latched),
``/clock`` (rosgraph_msgs/Clock); services ``/sim/reset`` (ResetMatch), ``/sim/pause``
(std_srvs/SetBool, true = pause) and ``/sim/step`` (StepSim).

State and commands use ``STATE_QOS`` (RELIABLE, KEEP_LAST 1, VOLATILE): only the newest sample
matters, and a stale queued one would be worse than none. Status topics use ``LATCHED_QOS``
(RELIABLE, KEEP_LAST 1, TRANSIENT_LOCAL) so a late subscriber still gets the last value.
"""

from __future__ import annotations

from dataclasses import dataclass

from geometry_msgs.msg import PointStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from airhockey_msgs.msg import (
    GameState,
    JointCommand,
    MalletTarget,
    MatchReport,
    PuckState,
    SafetyStatus,
)
from airhockey_msgs.srv import ResetMatch, StepSim

ARMS: tuple[str, ...] = ("left", "right")
WORLD_FRAME = "world"

STATE_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

CLOCK = "/clock"
GAME_STATE = "/game_state"
MATCH_REPORT = "/match_report"
SIM_RESET = "/sim/reset"
SIM_PAUSE = "/sim/pause"
SIM_STEP = "/sim/step"


def _arm(arm: object) -> str:
    """Accept "left"/"right" or an object with that ``.value`` (airhockey_description Side)."""
    name = getattr(arm, "value", arm)
    if name not in ARMS:
        raise ValueError(f"unknown arm {arm!r}; expected one of {ARMS}")
    return str(name)


def namespace(arm: object) -> str:
    """ROS namespace of an arm's nodes, e.g. "/left"."""
    return f"/{_arm(arm)}"


def base_frame(arm: object) -> str:
    """frame_id of an arm's robot (base) frame, e.g. "left/base"."""
    return f"{_arm(arm)}/base"


def joint_states(arm: object) -> str:
    return f"/{_arm(arm)}/joint_states"


def joint_command(arm: object) -> str:
    return f"/{_arm(arm)}/joint_command"


def mallet_target(arm: object) -> str:
    return f"/{_arm(arm)}/mallet_target"


def puck(arm: object) -> str:
    return f"/{_arm(arm)}/puck"


def opponent_mallet(arm: object) -> str:
    return f"/{_arm(arm)}/opponent_mallet"


def safety_status(arm: object) -> str:
    return f"/{_arm(arm)}/safety_status"


def bridge_status(arm: object) -> str:
    return f"/{_arm(arm)}/bridge_status"  # SafetyStatus of the sim bridge's command check


def ik_reset_fault(arm: object) -> str:
    return f"/{_arm(arm)}/ik/reset_fault"


def ik_go_home(arm: object) -> str:
    return f"/{_arm(arm)}/ik/go_home"


@dataclass(frozen=True)
class Topic:
    """A topic with its message type and QoS, so publisher and subscriber cannot disagree."""

    name: str
    type: type
    qos: QoSProfile


@dataclass(frozen=True)
class Service:
    name: str
    type: type


def arm_topics(arm: object) -> tuple[Topic, ...]:
    """Every topic of one arm."""
    return (
        Topic(joint_states(arm), JointState, STATE_QOS),
        Topic(joint_command(arm), JointCommand, STATE_QOS),
        Topic(mallet_target(arm), MalletTarget, STATE_QOS),
        Topic(puck(arm), PuckState, STATE_QOS),
        Topic(opponent_mallet(arm), PointStamped, STATE_QOS),
        Topic(safety_status(arm), SafetyStatus, LATCHED_QOS),
        Topic(bridge_status(arm), SafetyStatus, LATCHED_QOS),
    )


def global_topics() -> tuple[Topic, ...]:
    return (
        Topic(CLOCK, Clock, STATE_QOS),
        Topic(GAME_STATE, GameState, LATCHED_QOS),
        Topic(MATCH_REPORT, MatchReport, LATCHED_QOS),
    )


def services(arms: tuple[str, ...] = ARMS) -> tuple[Service, ...]:
    """Every service: the sim-control ones and each arm's IK fault reset and return home."""
    return (
        Service(SIM_RESET, ResetMatch),
        Service(SIM_PAUSE, SetBool),
        Service(SIM_STEP, StepSim),
        *(Service(ik_reset_fault(a), Trigger) for a in arms),
        *(Service(ik_go_home(a), Trigger) for a in arms),
    )
