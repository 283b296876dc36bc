"""Cartesian mallet paths for the baseline's tactics, robot frame.

A path is a polyline with a time stamp per vertex; the policy samples it one control step ahead
and hands that point to the IK and command guard as the mallet target, so the path's timing sets
the mallet speed (the guard only ever slows it down). Paths are rebuilt every few steps from the
newest puck estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.geometry import TABLE
from airhockey_description.types import Strategy
from airhockey_ik.ik import WORKSPACES

from .predictor import PuckModel, PuckPredictor, PuckState

CONTACT_DISTANCE = TABLE.mallet_radius + TABLE.puck_radius


@dataclass(frozen=True)
class PlannerConfig:
    """Speeds and distances of the tactic paths (SPEC 8 gives hit 1.2 m/s, push 0.2 m/s)."""

    ready_position: tuple[float, float] = (0.65, 0.0)
    x_min: float = WORKSPACES[Strategy.BASELINE].x_min + 0.02  # clear of the ee constraint
    x_max: float = WORKSPACES[Strategy.BASELINE].x_max
    y_abs_max: float = WORKSPACES[Strategy.BASELINE].y_max - 0.015
    travel_speed: float = 1.5  # m/s, repositioning
    ready_speed: float = 0.8
    hit_speed: float = 1.2
    push_speed: float = 0.2
    run_up: float = 0.12  # m behind the contact point where a hit starts
    follow_through: float = 0.12  # m past the puck centre
    push_distance: float = 0.15
    clearance: float = 0.02  # m kept between mallet and puck while going around it
    line_up_tolerance: float = 0.02  # m from the run-up point before a hit is committed
    defend_push: float = 0.06  # m the mallet steps towards the puck when it arrives
    defend_push_time: float = 0.12  # s before the predicted arrival the step starts
    prepare_goal: tuple[float, float] = (1.05, 0.0)  # where PREPARE pushes the puck to
    goal_aim_y: tuple[float, ...] = (-0.07, 0.0, 0.07)
    bank_shots: bool = True


@dataclass(frozen=True)
class Path:
    """Time-stamped polyline; sampling clamps to its ends."""

    points: np.ndarray  # (n, 2)
    times: np.ndarray  # (n,) non-decreasing, times[0] = 0

    @staticmethod
    def hold(point: np.ndarray) -> Path:
        return Path(np.asarray(point, dtype=float).reshape(1, 2), np.zeros(1))

    @staticmethod
    def through(start: np.ndarray, legs: list[tuple[np.ndarray, float]]) -> Path:
        """Start at `start`; each leg is (vertex, speed along the leg, m/s)."""
        points = [np.asarray(start, dtype=float)]
        times = [0.0]
        for vertex, speed in legs:
            v = np.asarray(vertex, dtype=float)
            dist = float(np.hypot(*(v - points[-1])))
            times.append(times[-1] + dist / max(speed, 1e-6))
            points.append(v)
        return Path(np.array(points), np.array(times))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def sample(self, t: float) -> np.ndarray:
        if t <= 0.0 or len(self.times) == 1:
            return self.points[0].copy()
        if t >= self.times[-1]:
            return self.points[-1].copy()
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        span = self.times[i + 1] - self.times[i]
        frac = 0.0 if span <= 0.0 else (t - self.times[i]) / span
        return self.points[i] + frac * (self.points[i + 1] - self.points[i])


@dataclass(frozen=True)
class ShotPlan:
    """A hit: run-up point, contact direction and the path through the puck."""

    run_up: np.ndarray  # (2,)
    direction: np.ndarray  # (2,) unit
    strike: Path  # from the run-up point through the puck
    aim: np.ndarray  # (2,) the point aimed at (goal or rim point of a bank shot)


class Planner:
    """Builds the path of each tactic."""

    def __init__(self, config: PlannerConfig | None = None, model: PuckModel | None = None):
        self.config = config or PlannerConfig()
        self.model = model or PuckModel()
        self.predictor = PuckPredictor(self.model)

    def clip(self, point: np.ndarray) -> np.ndarray:
        c = self.config
        return np.array(
            [np.clip(point[0], c.x_min, c.x_max), np.clip(point[1], -c.y_abs_max, c.y_abs_max)]
        )

    def in_workspace(self, point: np.ndarray, tol: float = 1e-9) -> bool:
        c = self.config
        return c.x_min - tol <= point[0] <= c.x_max + tol and abs(point[1]) <= c.y_abs_max + tol

    # READY ---------------------------------------------------------------------------------
    def ready(self, mallet: np.ndarray, puck: PuckState) -> Path:
        home = np.array(self.config.ready_position)
        return self._go_to(mallet, home, puck.position, self.config.ready_speed)

    # DEFEND --------------------------------------------------------------------------------
    def defend(self, mallet: np.ndarray, intercept: np.ndarray, arrival: float) -> Path:
        """Get onto the puck's path fast, then step towards it as it arrives (repels it)."""
        c = self.config
        block = self.clip(intercept)
        poke = self.clip(block + np.array([c.defend_push, 0.0]))
        reach = Path.through(mallet, [(block, c.travel_speed)])
        wait = max(arrival - c.defend_push_time - reach.duration, 0.0)
        times = np.concatenate([reach.times, [reach.duration + wait, arrival + 0.1]])
        points = np.vstack([reach.points, block, poke])
        times = np.maximum.accumulate(times)
        return Path(points, times)

    # SMASH / PREPARE -----------------------------------------------------------------------
    def aim_points(self, puck: np.ndarray) -> list[np.ndarray]:
        """Direct shots at the goal mouth plus bank shots off either side rim."""
        m = self.model
        goal_x = BASE_OFFSET_X + TABLE.half_length
        aims = [np.array([goal_x, gy]) for gy in self.config.goal_aim_y]
        if self.config.bank_shots:
            ratio = m.restitution_normal / m.restitution_tangent
            for wall in (m.half_width, -m.half_width):
                a = wall - puck[1]
                b = wall - 0.0
                x_wall = (ratio * a * goal_x + b * puck[0]) / (b + ratio * a)
                if puck[0] < x_wall < goal_x:
                    aims.append(np.array([x_wall, wall]))
        return aims

    def shot(
        self, puck: np.ndarray, aim: np.ndarray, speed: float, push: float | None = None
    ) -> ShotPlan | None:
        """Line up behind `puck` on the line to `aim`; None if the contact point is unreachable."""
        c = self.config
        direction = aim - puck
        norm = float(np.hypot(*direction))
        if norm < 1e-6:
            return None
        u = direction / norm
        contact = puck - u * CONTACT_DISTANCE
        if not self.in_workspace(contact):
            return None
        run_up = contact - u * c.run_up
        run_up_ws = self.clip(run_up)
        if np.hypot(*(run_up_ws - run_up)) > 0.5 * c.run_up:
            return None
        end = puck + u * (c.follow_through if push is None else push)
        end = self._last_inside(contact, end)
        strike = Path.through(run_up_ws, [(contact, speed), (end, speed)])
        return ShotPlan(run_up_ws, u, strike, aim)

    def best_shot(self, puck: np.ndarray, opponent: np.ndarray) -> ShotPlan | None:
        """The feasible shot whose path to the goal passes the opponent mallet widest."""
        best, best_score = None, -math.inf
        for aim in self.aim_points(puck):
            plan = self.shot(puck, aim, self.config.hit_speed)
            if plan is None:
                continue
            score = self._clearance(puck, aim, opponent)
            if aim[1] in (self.model.half_width, -self.model.half_width):
                score -= 0.02  # a bank shot scatters more (rim restitution varies)
            if score > best_score:
                best, best_score = plan, score
        return best

    def prepare(self, puck: np.ndarray) -> ShotPlan | None:
        """A slow push towards the middle of the SMASH area; the run-up is clipped to reach."""
        c = self.config
        target = np.array(c.prepare_goal)
        plan = self.shot(puck, target, c.push_speed, push=c.push_distance)
        if plan is not None:
            return plan
        # Against a rim the mallet cannot get behind the puck: push from the reachable side.
        run_up = self.clip(puck - (target - puck) / max(np.hypot(*(target - puck)), 1e-6) * 0.2)
        direction = puck - run_up
        norm = float(np.hypot(*direction))
        if norm < 1e-6:
            return None
        u = direction / norm
        end = self._last_inside(run_up, puck + u * c.push_distance)
        strike = Path.through(run_up, [(end, c.push_speed)])
        return ShotPlan(run_up, u, strike, target)

    def approach(self, mallet: np.ndarray, plan: ShotPlan, puck: np.ndarray) -> Path:
        """To the run-up point without touching the puck on the way."""
        return self._go_to(mallet, plan.run_up, puck, self.config.travel_speed)

    # helpers -------------------------------------------------------------------------------
    def _go_to(self, start: np.ndarray, goal: np.ndarray, puck: np.ndarray, speed: float) -> Path:
        """Straight to `goal`, or via one detour vertex beside the puck if the line hits it."""
        start = np.asarray(start, dtype=float)
        goal = self.clip(goal)
        keep_out = CONTACT_DISTANCE + self.config.clearance
        seg = goal - start
        length = float(np.hypot(*seg))
        if length < 1e-6:
            return Path.hold(goal)
        s = float(np.clip(np.dot(puck - start, seg) / length**2, 0.0, 1.0))
        closest = start + s * seg
        gap = float(np.hypot(*(puck - closest)))
        if gap >= keep_out or s in (0.0, 1.0):
            return Path.through(start, [(goal, speed)])
        normal = np.array([-seg[1], seg[0]]) / length
        side = 1.0 if np.dot(closest - puck, normal) >= 0.0 else -1.0
        offset = normal * (keep_out + 0.01)
        detour = puck + side * offset
        if not self.in_workspace(detour):  # no room on that side (rim): go round the other
            detour = puck - side * offset
        return Path.through(start, [(self.clip(detour), speed), (goal, speed)])

    def _last_inside(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """The last point of the segment start -> end inside the workspace (start is inside)."""
        if self.in_workspace(end):
            return end
        lo, hi = 0.0, 1.0
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            if self.in_workspace(start + mid * (end - start)):
                lo = mid
            else:
                hi = mid
        return start + lo * (end - start)

    def _clearance(self, puck: np.ndarray, aim: np.ndarray, opponent: np.ndarray) -> float:
        """Distance from the opponent mallet to the puck's path, minus the contact distance."""
        goal_x = BASE_OFFSET_X + TABLE.half_length
        legs = [(puck, aim)]
        if abs(aim[0] - goal_x) > 1e-9:  # bank shot: rim point, then on to the goal centre
            legs = [(puck, aim), (aim, np.array([goal_x, 0.0]))]
        gap = math.inf
        for a, b in legs:
            seg = b - a
            s = float(np.clip(np.dot(opponent - a, seg) / max(np.dot(seg, seg), 1e-12), 0, 1))
            gap = min(gap, float(np.hypot(*(opponent - (a + s * seg)))))
        return gap - CONTACT_DISTANCE
