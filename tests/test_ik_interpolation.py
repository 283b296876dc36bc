"""Within-cycle interpolation: the paper's linear one and the ruckig jerk-limited option."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.limits import Q0
from airhockey_description.types import ArmCommand
from airhockey_ik.interpolation import JerkLimitedInterpolator, JerkLimits, linear


def test_when_interpolating_linearly_expect_both_ends_and_equal_increments() -> None:
    prev = ArmCommand(Q0, np.zeros(7))
    cmd = ArmCommand(Q0 + 0.02, np.full(7, 1.0))
    q, qd = linear(prev, cmd)
    assert q.shape == qd.shape == (20, 7)
    np.testing.assert_allclose(q[-1], cmd.position)
    np.testing.assert_allclose(qd[-1], cmd.velocity)
    np.testing.assert_allclose(np.diff(q, axis=0), 0.001, atol=1e-15)
    np.testing.assert_allclose(qd[0], 0.05)


def test_when_command_is_a_small_step_expect_jerk_limited_trajectory_reaches_it() -> None:
    interp = JerkLimitedInterpolator()
    interp.reset(Q0)
    target = ArmCommand(Q0 + 0.002, np.zeros(7))
    q = None
    for _ in range(3):
        q, qd, _ = interp.cycle(target)
    np.testing.assert_allclose(q[-1], target.position, atol=1e-9)
    np.testing.assert_allclose(qd[-1], 0.0, atol=1e-9)


def test_when_command_jumps_far_expect_velocity_and_acceleration_limits_respected() -> None:
    limits = JerkLimits()
    interp = JerkLimitedInterpolator(limits)
    interp.reset(Q0)
    far = ArmCommand(Q0 + np.array([1.0, -0.8, 0.5, 0.7, -1.0, 0.4, 2.0]), np.zeros(7))
    cycles = [interp.cycle(far) for _ in range(150)]
    q, qd, qdd = (np.concatenate([c[i] for c in cycles]) for i in range(3))
    assert np.all(np.abs(qd) <= limits.velocity + 1e-9)
    assert np.all(np.abs(qdd) <= limits.acceleration + 1e-9)
    assert np.max(np.abs(np.diff(q, axis=0))) <= np.max(limits.velocity) * 0.001 + 1e-9
    np.testing.assert_allclose(q[-1], far.position, atol=1e-6)  # got there in the end
    assert not np.allclose(cycles[0][0][-1], far.position)  # but not within the first cycle


def test_when_cycle_before_reset_or_with_nan_expect_clear_errors() -> None:
    interp = JerkLimitedInterpolator()
    with pytest.raises(RuntimeError, match="reset"):
        interp.cycle(ArmCommand(Q0, np.zeros(7)))
    interp.reset(Q0)
    with pytest.raises(ValueError, match="finite"):
        interp.cycle(ArmCommand(np.full(7, np.nan), np.zeros(7)))
