"""Validation of incoming joint commands: the bridge applies only well-formed, in-limit commands.

A command is matched to the arm's joints by name (any order), never by index. Anything else is
a `Rejection` carrying the SafetyStatus code, the offending joint and value and a readable
reason; the bridge then holds that arm for the cycle. Position and velocity are checked against
the hard limits of `airhockey_description.limits` (the 95 % constraint bounds are the monitor's
business: a command there is legal, only penalised).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from airhockey_description.limits import IIWA14, JOINT_NAMES, N_JOINTS
from airhockey_description.types import ArmCommand


class Fault(IntEnum):
    """Values equal airhockey_msgs/SafetyStatus constants."""

    OK = 0
    NONFINITE_INPUT = 1
    JOINT_POSITION = 2
    JOINT_VELOCITY = 3
    MALFORMED_COMMAND = 8


@dataclass(frozen=True)
class Rejection:
    """Why a command was refused (the fields of a SafetyStatus)."""

    fault: Fault
    reason: str
    joint: str = ""
    value: float = math.nan
    bound: float = math.nan


_INDEX = {name: i for i, name in enumerate(JOINT_NAMES)}
_POSITION_LIMIT = IIWA14.position.tolist()
_VELOCITY_LIMIT = IIWA14.velocity.tolist()


def _order(names: Sequence[str]) -> list[int] | Rejection:
    """Index into JOINT_NAMES of each received name, or why the names are unusable."""
    unknown = [n for n in names if n not in _INDEX]
    if unknown:
        return Rejection(Fault.MALFORMED_COMMAND, f"unknown joint name(s) {unknown}", unknown[0])
    order = [_INDEX[n] for n in names]
    if len(set(order)) != len(order):
        dup = next(n for i, n in enumerate(names) if n in names[:i])
        return Rejection(Fault.MALFORMED_COMMAND, f"duplicate joint name {dup!r}", dup)
    if len(order) != N_JOINTS:
        missing = [n for n in JOINT_NAMES if n not in names]
        return Rejection(Fault.MALFORMED_COMMAND, f"missing joint(s) {missing}", missing[0])
    return order


def _check_values(
    label: str, values: Sequence[float], limits: list[float], fault: Fault
) -> Rejection | None:
    for name, value, limit in zip(JOINT_NAMES, values, limits, strict=True):
        if not math.isfinite(value):
            return Rejection(
                Fault.NONFINITE_INPUT, f"{label} of {name} is {value}", name, value, limit
            )
        if abs(value) > limit:
            unit = "rad" if fault is Fault.JOINT_POSITION else "rad/s"
            return Rejection(
                fault,
                f"{label} of {name} is {value:.4f} {unit}, beyond the limit +-{limit:.4f}",
                name,
                value,
                limit,
            )
    return None


def check_command(
    names: Sequence[str], position: Sequence[float], velocity: Sequence[float]
) -> ArmCommand | Rejection:
    """The command in JOINT_NAMES order, or the first reason to refuse it."""
    names = list(names)
    if len(position) != len(names) or len(velocity) != len(names):
        return Rejection(
            Fault.MALFORMED_COMMAND,
            f"wrong lengths: {len(names)} names, {len(position)} positions, "
            f"{len(velocity)} velocities (need {N_JOINTS} of each)",
        )
    order = _order(names)
    if isinstance(order, Rejection):
        return order
    q = [0.0] * N_JOINTS
    qd = [0.0] * N_JOINTS
    for src, dst in enumerate(order):
        q[dst] = float(position[src])
        qd[dst] = float(velocity[src])
    rejection = _check_values("position", q, _POSITION_LIMIT, Fault.JOINT_POSITION)
    rejection = rejection or _check_values("velocity", qd, _VELOCITY_LIMIT, Fault.JOINT_VELOCITY)
    if rejection is not None:
        return rejection
    return ArmCommand(position=np.array(q), velocity=np.array(qd))
