"""Within-cycle interpolation of a [q, qdot] command (the command is the state at the END of the
20 ms cycle; the low-level loop runs at 1 kHz).

`linear` is the paper's choice (docs/control.md, order -1: position and velocity each linear).
`JerkLimitedInterpolator` is the option that respects velocity, acceleration and jerk limits
(ruckig, online): where the command cannot be reached within the cycle under the limits, it
keeps going towards it and the next cycle continues from where it got to.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import ruckig
from airhockey_description.limits import IIWA14, N_JOINTS
from airhockey_description.types import ArmCommand

SUBSTEPS = 20
SUBSTEP_DT = 0.001


def linear(
    previous: ArmCommand, command: ArmCommand, substeps: int = SUBSTEPS
) -> tuple[np.ndarray, np.ndarray]:
    """(substeps, 7) positions and velocities at the end of each substep, both linear."""
    s = (np.arange(1, substeps + 1) / substeps)[:, None]
    q = previous.position + s * (command.position - previous.position)
    qd = previous.velocity + s * (command.velocity - previous.velocity)
    return q, qd


@dataclass
class JerkLimits:
    velocity: np.ndarray = field(default_factory=lambda: IIWA14.velocity_constraint.copy())
    acceleration: np.ndarray = field(default_factory=lambda: IIWA14.acceleration.copy())
    # The datasheet gives no jerk limit: full acceleration within one 20 ms cycle.
    jerk: np.ndarray = field(default_factory=lambda: IIWA14.acceleration / 0.02)


class JerkLimitedInterpolator:
    """Online jerk-limited trajectory through the commands; call `reset` then `cycle`."""

    def __init__(
        self,
        limits: JerkLimits | None = None,
        substeps: int = SUBSTEPS,
        substep_dt: float = SUBSTEP_DT,
    ) -> None:
        self.limits = limits or JerkLimits()
        self.substeps = substeps
        self._otg = ruckig.Ruckig(N_JOINTS, substep_dt)
        self._in = ruckig.InputParameter(N_JOINTS)
        self._out = ruckig.OutputParameter(N_JOINTS)
        self._in.max_velocity = self.limits.velocity.tolist()
        self._in.max_acceleration = self.limits.acceleration.tolist()
        self._in.max_jerk = self.limits.jerk.tolist()
        self._ready = False

    def reset(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Start at rest (or at qd) at q, zero acceleration."""
        self._in.current_position = np.asarray(q, dtype=float).tolist()
        velocity = np.zeros(N_JOINTS) if qd is None else np.asarray(qd, dtype=float)
        self._in.current_velocity = velocity.tolist()
        self._in.current_acceleration = [0.0] * N_JOINTS
        self._ready = True

    def cycle(self, command: ArmCommand) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(substeps, 7) positions, velocities and accelerations towards the command."""
        if not self._ready:
            raise RuntimeError("JerkLimitedInterpolator.reset(q) must be called first")
        position = np.asarray(command.position, dtype=float)
        velocity = np.clip(command.velocity, -self.limits.velocity, self.limits.velocity)
        if not (np.isfinite(position).all() and np.isfinite(velocity).all()):
            raise ValueError("command must be finite")
        self._in.target_position = position.tolist()
        self._in.target_velocity = velocity.tolist()
        self._in.target_acceleration = [0.0] * N_JOINTS
        out = np.empty((3, self.substeps, N_JOINTS))
        for i in range(self.substeps):
            result = self._otg.update(self._in, self._out)
            if result not in (ruckig.Result.Working, ruckig.Result.Finished):
                raise RuntimeError(f"ruckig failed: {result}")
            out[0, i] = self._out.new_position
            out[1, i] = self._out.new_velocity
            out[2, i] = self._out.new_acceleration
            self._out.pass_to_input(self._in)
        return out[0], out[1], out[2]
