"""Pinocchio kinematics of one iiwa14 arm, built from the same MJCF file that MuJoCo loads.

Everything here is in the arm's robot frame (base at the origin); use
`airhockey_description.frames.BASE_FRAMES[side]` or `ArmKinematics.ee_world` for the world frame.
The two passive mallet joints are reduced away (locked flat): the end-effector point is the
universal-joint point, so its position does not depend on them. `pinv_apply` and `pinv_matrix`
are the pseudo-inverse of the 3 x 7 position Jacobian, shared by the IK and the planners that
replay Cartesian paths in joint space.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_description.limits import JOINT_NAMES, N_JOINTS
from airhockey_description.paths import ARM_MJCF

EE_FRAME = "ee"
ELBOW_JOINT = "joint4"  # link4's origin is the joint4 placement (joints sit at their body origin)
WRIST_JOINT = "joint7"
_SINGULAR_DET = 1e-12  # det(J J^T) below this: near a singularity, use a truncated pseudo-inverse


@dataclass(frozen=True)
class KinematicState:
    """One forward pass: what the IK and the guard need at a configuration."""

    ee: np.ndarray  # (3,) mallet point, robot frame [m]
    jacobian: np.ndarray  # (3, 7) position Jacobian of the mallet point
    elbow_z: float  # link4 origin height [m]
    wrist_z: float  # link7 origin height [m]


@cache
def _reduced_model(mjcf_path: str) -> pin.Model:
    """Arm model without the passive mallet joints; parsed once per process (it is immutable)."""
    full = pin.buildModelFromMJCF(mjcf_path)
    passive = [
        full.getJointId(name)
        for name in full.names
        if name not in JOINT_NAMES and name != "universe"
    ]
    model = pin.buildReducedModel(full, passive, pin.neutral(full))
    arm = tuple(model.names[1:])
    if arm != JOINT_NAMES:
        raise ValueError(f"{mjcf_path}: expected arm joints {JOINT_NAMES}, found {arm}")
    return model


class ArmKinematics:
    """Forward kinematics and the ee position Jacobian of one arm.

    Holds its own pinocchio Data, so it is not thread-safe; building one is cheap (the model is
    parsed once per process and shared).
    """

    def __init__(self, mjcf_path: Path | str = ARM_MJCF) -> None:
        self.model = _reduced_model(str(mjcf_path))
        self.data = self.model.createData()
        self._ee = self.model.getFrameId(EE_FRAME)
        self._elbow = self.model.getJointId(ELBOW_JOINT)
        self._wrist = self.model.getJointId(WRIST_JOINT)
        self._oMi = self.data.oMi  # joint placements (a view of the data, held: lookups are slow)

    @staticmethod
    def _config(q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (N_JOINTS,):
            raise ValueError(f"expected {N_JOINTS} joint positions, got shape {q.shape}")
        return q

    def fk(self, q: np.ndarray) -> np.ndarray:
        """(3,) mallet (ee) point in the robot frame."""
        pin.forwardKinematics(self.model, self.data, self._config(q))
        return pin.updateFramePlacement(self.model, self.data, self._ee).translation.copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(3, 7) position Jacobian of the ee point (robot-frame axes)."""
        return self.ee_jacobian(q)[1]

    def elbow_wrist_z(self, q: np.ndarray) -> tuple[float, float]:
        """Heights of the link4 (elbow) and link7 (wrist) origins in the robot frame."""
        pin.forwardKinematics(self.model, self.data, self._config(q))
        return self._heights()

    def state(self, q: np.ndarray) -> KinematicState:
        """ee point, its Jacobian and the elbow/wrist heights from one forward pass."""
        ee, jac = self.ee_jacobian(q)
        elbow_z, wrist_z = self._heights()
        return KinematicState(ee=ee, jacobian=jac, elbow_z=elbow_z, wrist_z=wrist_z)

    def ee_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """ee point and its (3, 7) position Jacobian from one pass (the IK's hot path)."""
        jac = pin.computeFrameJacobian(
            self.model, self.data, self._config(q), self._ee, pin.LOCAL_WORLD_ALIGNED
        )
        ee = pin.updateFramePlacement(self.model, self.data, self._ee).translation.copy()
        return ee, jac[:3]

    def ee_and_heights(self, q: np.ndarray) -> tuple[np.ndarray, float, float]:
        """ee point and elbow/wrist heights without the Jacobian (the guard's final check)."""
        pin.forwardKinematics(self.model, self.data, self._config(q))
        ee = pin.updateFramePlacement(self.model, self.data, self._ee).translation.copy()
        return ee, *self._heights()

    def ee_world(self, q: np.ndarray, side: Side) -> np.ndarray:
        """(3,) mallet point in the world frame for the arm on `side`."""
        return BASE_FRAMES[side].to_world(self.fk(q))

    def _heights(self) -> tuple[float, float]:
        placements = self._oMi
        return (
            float(placements[self._elbow].translation[2]),
            float(placements[self._wrist].translation[2]),
        )


def pinv_apply(jacobian: np.ndarray, v: np.ndarray) -> np.ndarray:
    """J+ v for a full-row-rank 3 x 7 J via the 3 x 3 normal equations (far cheaper than SVD)."""
    a = np.dot(jacobian, jacobian.T).tolist()  # np.dot: the same BLAS call as @, less overhead
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = a
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    det = a00 * c00 + a01 * c01 + a02 * c02
    if not abs(det) > _SINGULAR_DET:
        return np.linalg.pinv(jacobian, rcond=1e-6) @ v
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    x0, x1, x2 = v.tolist()
    y = np.array(
        [
            c00 * x0 + c01 * x1 + c02 * x2,
            c01 * x0 + c11 * x1 + c12 * x2,
            c02 * x0 + c12 * x1 + c22 * x2,
        ]
    )
    return np.dot(y / det, jacobian)


def pinv_matrix(jacobian: np.ndarray) -> np.ndarray:
    """(7, 3) J+ = J^T (J J^T)^-1 of a full-row-rank J (truncated pseudo-inverse near singular)."""
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = np.dot(jacobian, jacobian.T).tolist()
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    det = a00 * c00 + a01 * c01 + a02 * c02
    if not abs(det) > _SINGULAR_DET:
        return np.linalg.pinv(jacobian, rcond=1e-6)
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    inv = np.array([[c00, c01, c02], [c01, c11, c12], [c02, c12, c22]])
    return np.dot(jacobian.T, inv / det)  # cofactors: no LAPACK call (see pinv_apply)
