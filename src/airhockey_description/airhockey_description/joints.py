"""Matching received joint arrays to the arm's joints by name (never by index).

The IK node and the policy node both read sensor_msgs/JointState; one function decides what a
usable message is, so the two cannot drift apart. (The bridge's command check is stricter, it
rejects unknown names, and reports faults instead of raising, so it keeps its own.)
"""

from collections.abc import Sequence

import numpy as np

from airhockey_description.limits import JOINT_NAMES, N_JOINTS


class JointMismatch(ValueError):
    """Names, positions and velocities do not describe the arm's joints; the text says why."""


def match_by_name(
    names: Sequence[str],
    position: Sequence[float],
    velocity: Sequence[float],
    *,
    what: str = "joint state",
    velocity_optional: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """(position, velocity) in JOINT_NAMES order; extra joints are ignored.

    ``velocity_optional``: an empty velocity list means zeros. Values are not checked for
    finiteness here: callers word that check for their own topic.
    """
    names = list(names)
    if len(position) != len(names):
        raise JointMismatch(f"{what} has {len(names)} names but {len(position)} positions")
    allowed = (0, len(names)) if velocity_optional else (len(names),)
    if len(velocity) not in allowed:
        raise JointMismatch(f"{what} has {len(names)} names but {len(velocity)} velocities")
    if len(set(names)) != len(names):
        raise JointMismatch(f"{what} has duplicate joint names {names}")
    missing = [n for n in JOINT_NAMES if n not in names]
    if missing:
        raise JointMismatch(f"{what} lacks joints {missing}")
    index = [names.index(n) for n in JOINT_NAMES]
    q = np.asarray(position, dtype=np.float64)[index]
    qd = np.asarray(velocity, dtype=np.float64)[index] if len(velocity) else np.zeros(N_JOINTS)
    return q, qd
