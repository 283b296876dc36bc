"""Training tasks: the 2023 challenge's qualifying tasks as short episodes of pure RL.

The tournament (one episode = one puck of a full match against pool opponents, sparse strategy
rewards) never let a learned agent score: a goal is too rare a reward for a policy that does not
yet touch the puck. A task is a smaller game on the same simulation, arm pipeline and
observation, with its own episode start, end, success measure and reward:

- `hit`: the puck at rest on a spot of the rules' start area of the learner's half; success =
  the learner scores. Ends at the goal, at any puck reset (foul, out of bounds, stuck) or after
  `max_steps` (a truncation).
- `defend`: a shot from the opponent's half into the learner's goal mouth, straight or off one
  side rim, at 1.5-3.5 m/s; success = no goal conceded and the puck either slowed below
  `slow_puck` m/s on the learner's half for `settle_steps` steps, or sent back over the centre
  line. Ends at success, at any puck reset, or after `max_steps`.
- `prepare`: the puck at rest against a side rim or in a corner beside the learner's goal;
  success = it rests (slower than `slow_puck` for `settle_steps` steps) in the hittable region
  0.2-0.8 m from the centre line, |y| < 0.391 m; -1 when it leaves the learner's half. Ends at
  success, at leaving the half, at any puck reset, or after `max_steps`.

All play against `hold` (a mallet that never moves) and start each episode in a fresh match
(arms at their initial posture). Rewards: +1 for success (in `hit`, the goal), -1 for a
conceded goal or an own foul (and in `prepare` for leaving the half), 0 for other resets,
plus potential-based shaping F = discount * phi(s') - phi(s), phi = 0 at terminals (Ng,
Harada, Russell 1999: the optimal policy stays that of the sparse rewards). phi is read from
the 40-value observation, what the world model sees, so the learned reward is a function of
its inputs:

    phi = -approach * |mallet - puck| (m; while the puck rests, slower than `slow_puck`, on the
          learner's half)  +  progress * puck x (normalised: -1 own end, +1 the opponent's)
          +  speed * clip(puck vx / speed_cap, -1, 1) (vx towards the opponent, from the stack)
          -  region * the puck's distance (m) from the hittable region (`prepare` only)

With `aim_width` > 0 (hit), a puck moving forwards earns the speed term only as far as its
path scores: in full where the puck model's path (aim.py: straight or off up to two side rims)
enters the goal mouth past the opponent's mallet, falling linearly to nothing `aim_width` m
short of that (a puck moving backwards is charged in full). A strike is then paid at contact
for its aim: a forward-only term pays a shot into the far corner as much as one into the goal,
and one paid for heading at the goal's centre pays most for the shot `hold`'s mallet blocks.

The approach term pays for what must come first, touching the resting puck, and lifts to 0 the
moment the puck moves: a hit is rewarded at once, parking at the puck is not. It also charges
the wind-up a strike needs (backing off the puck), so hit keeps it at half the weight of the
speed term. Success and termination are judged on the true puck state, as the referee judges
goals and fouls.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X, Side
from airhockey_description.geometry import TABLE
from airhockey_policy.agent.observation import SLICES, X_HALF_RANGE, Y_HALF_RANGE
from airhockey_policy.dreamer.config import DreamerConfig
from airhockey_sim_bridge.sim.match import PuckWorldState, StepEvents

from airhockey_training.aim import shot_margin
from airhockey_training.starts import serve_spot

TOURNAMENT = "tournament"
CONTROL_DT = 0.02  # s per control step
VELOCITY_FRAMES = 4  # puck velocity from the stack: newest minus 4 frames before (noise / 4)
PUCK_STACK = SLICES["puck_xy"]
MALLET_X = SLICES["own_mallet_xy"].stop - 2  # the newest own mallet x (oldest first)
OPPONENT_XY = slice(SLICES["opponent_mallet_xy"].stop - 2, SLICES["opponent_mallet_xy"].stop)
GOAL_LINE_X = BASE_OFFSET_X - TABLE.half_length  # the learner's goal line, robot frame
RIM_Y = TABLE.half_width - TABLE.puck_radius  # the puck centre's y at a side-rim bounce

# Settings a task run starts from, whatever the preset: pure reinforcement learning against a
# mallet that never moves (no demonstrations, labels or cloning, no self-play pool), with the
# task's own starts and shaping in place of the tournament's.
PURE_RL: dict[str, Any] = {
    "demo_steps": 0,
    "expert_labels": False,
    "fixed_opponent": "hold",
    "reward_shaping": 0.0,
    "curriculum_starts": 0.0,
}


class PuckStart(NamedTuple):
    position: np.ndarray  # (x, y) robot frame of the learner
    velocity: np.ndarray  # (vx, vy) robot frame


class Verdict(NamedTuple):
    reward: float  # the sparse task reward of the step
    terminal: bool  # the task's episode ended (a true end: no bootstrapping past it)
    success: bool


@dataclass
class EpisodeState:
    """What a task's referee remembers within one episode."""

    side: Side
    entered: bool = False  # the puck reached the learner's half
    slow_steps: int = 0  # consecutive steps the puck was slow there


@dataclass(frozen=True)
class Task:
    """Common rules: resets end the episode (+-1 for goals and own fouls), shaping from phi."""

    max_steps: int = 500
    approach: float = 0.0  # phi per m of mallet-puck distance while the puck rests on own half
    progress: float = 0.0  # phi per unit of normalised puck x
    speed: float = 0.0  # phi per unit of clip(puck vx / speed_cap, -1, 1)
    speed_cap: float = 3.0  # m/s
    slow_puck: float = 0.3  # m/s: a slower puck counts as resting (approach) or stopped
    aim_width: float = 0.0  # m; > 0: the speed term pays forward pucks by their aim (above)
    preroll_steps: int = 40  # control steps the mallet gets to reach a mallet_start spot
    discount: float = DreamerConfig().discount  # the learner's (workers pass the run's own)
    name: ClassVar[str] = ""

    def __post_init__(self) -> None:
        if self.max_steps < 1:
            raise ValueError(f"{self.name}: max_steps must be >= 1, got {self.max_steps}")
        if self.preroll_steps < 0:
            raise ValueError(f"{self.name}: preroll_steps must be >= 0, got {self.preroll_steps}")
        for key in ("approach", "progress", "speed", "aim_width"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{self.name}: {key} must be finite and >= 0, got {value}")
        if not (self.speed_cap > 0.0 and self.slow_puck > 0.0):
            raise ValueError(f"{self.name}: speed_cap and slow_puck must be > 0")
        if not 0.0 < self.discount <= 1.0:
            raise ValueError(f"{self.name}: discount must be in (0, 1], got {self.discount}")

    def start(self, rng: np.random.Generator) -> PuckStart:
        raise NotImplementedError

    def mallet_start(self, rng: np.random.Generator, puck: PuckStart) -> np.ndarray | None:
        """Where (robot xy) the learner's mallet is moved before the episode starts, the puck
        waiting at rest at `puck`'s position meanwhile; None: it starts at home."""
        return None

    def judge(self, state: EpisodeState, events: StepEvents, puck: PuckWorldState) -> Verdict:
        """The step's reward and whether it ended the episode, from the rules' events and the
        true puck state after the step."""
        return reset_verdict(state.side, events)

    def potential(self, obs: np.ndarray) -> float:
        track = obs[PUCK_STACK].reshape(-1, 2)
        puck = track[-1]
        moved = (track[-1] - track[-1 - VELOCITY_FRAMES]) * (X_HALF_RANGE, Y_HALF_RANGE)
        velocity = moved / (VELOCITY_FRAMES * CONTROL_DT)
        phi = self.progress * float(puck[0])
        aim = 1.0
        if self.aim_width > 0.0 and velocity[0] > 0.0:
            margin = shot_margin(_robot_xy(puck), velocity, _robot_xy(obs[OPPONENT_XY]))
            aim = min(1.0, max(0.0, 1.0 + margin / self.aim_width))
        phi += self.speed * aim * float(np.clip(velocity[0] / self.speed_cap, -1.0, 1.0))
        if self.approach > 0.0 and puck[0] < 0.0 and np.hypot(*velocity) < self.slow_puck:
            gap = (obs[MALLET_X : MALLET_X + 2] - puck) * (X_HALF_RANGE, Y_HALF_RANGE)
            phi -= self.approach * float(np.hypot(*gap))
        return phi

    def reward(self, obs: np.ndarray, next_obs: np.ndarray, terminal: bool) -> float:
        """The shaping term of the step obs -> next_obs (the interface of shaping.Shaping)."""
        after = 0.0 if terminal else self.potential(next_obs)
        return self.discount * after - self.potential(obs)


def _robot_xy(normalised: np.ndarray) -> np.ndarray:
    """An observed position (normalised, x = 0 at the centre line) in the robot frame (m)."""
    return np.array(
        [BASE_OFFSET_X + float(normalised[0]) * X_HALF_RANGE, float(normalised[1]) * Y_HALF_RANGE]
    )


def reset_verdict(side: Side, events: StepEvents) -> Verdict:
    """A puck reset ends every task's episode: the learner's goal +1 (success), a conceded
    goal or an own foul -1, an opponent's foul, a stuck or an out-of-bounds puck 0."""
    if events.reset_reason is None:
        return Verdict(0.0, False, False)
    if events.goal_by is side:
        return Verdict(1.0, True, True)
    if events.goal_by is side.other or events.foul_by is side:
        return Verdict(-1.0, True, False)
    return Verdict(0.0, True, False)


@dataclass(frozen=True)
class Hit(Task):
    """Score from a puck at rest in the rules' start area of the learner's half."""

    max_steps: int = 500  # 10 s: under the 15-s foul, so an episode never ends in one
    approach: float = 0.5
    progress: float = 0.5
    speed: float = 1.0
    aim_width: float = 0.1  # m of shot margin (aim.py) over which the pay falls to 0
    # A training curriculum, off by default (the rules' serve has the mallet at home): this
    # share of the episodes first moves the mallet behind the puck, `behind` m from its centre
    # on the line from the opponent's goal centre through the puck, where pushing towards the
    # goal is a strike. A learner that has only learnt to reach the puck from home meets
    # strikes there by its own exploration.
    behind_share: float = 0.0
    behind: tuple[float, float] = (0.12, 0.3)
    name: ClassVar[str] = "hit"

    def __post_init__(self) -> None:
        super().__post_init__()
        lo, hi = self.behind
        if not 0.0 <= self.behind_share <= 1.0:
            raise ValueError(f"hit: behind_share must be in [0, 1], got {self.behind_share}")
        if not TABLE.mallet_radius + TABLE.puck_radius < lo <= hi:
            raise ValueError(f"hit: behind must be contact distance < low <= high, got {lo, hi}")

    def start(self, rng: np.random.Generator) -> PuckStart:
        return PuckStart(serve_spot(rng), np.zeros(2))

    def mallet_start(self, rng: np.random.Generator, puck: PuckStart) -> np.ndarray | None:
        if self.behind_share == 0.0 or rng.random() >= self.behind_share:
            return None  # no draw at all when off: the serves stay those of the seeds
        goal = np.array([BASE_OFFSET_X + TABLE.half_length, 0.0])
        away = puck.position - goal
        return puck.position + rng.uniform(*self.behind) * away / np.hypot(*away)


@dataclass(frozen=True)
class Defend(Task):
    """Stop a shot at the learner's goal, or send it back over the centre line."""

    max_steps: int = 150  # 3 s: the slowest bank shot arrives in under 2 s
    speed: float = 0.5  # blocking a shot lifts phi from -speed towards 0
    shot_speed: tuple[float, float] = (1.5, 3.5)  # m/s
    start_x: tuple[float, float] = (0.2, 0.6)  # m from the centre line on the opponent's half
    start_y: float = 0.35  # |y| bound of the start, m
    aim_y: float = 0.1  # |y| bound of the aim on the goal line (the goal mouth is +-0.125 m)
    bank_share: float = 0.5  # share of the shots played off one side rim
    # A bounce keeps ~0.74 of the puck's speed across the rim and ~0.85 along it (medians,
    # `baseline_check.py --rim 200`), so after a bank the path is flatter than the mirror
    # image: tan(out) = 0.74 / 0.85 tan(in). The aim accounts for that.
    bank_flatten: float = 0.87
    settle_steps: int = 10  # steps the puck must stay slow on the learner's half
    slow_puck: float = 0.5
    # The learner's mallet starts at a uniform spot here (robot frame), reached in
    # `preroll_steps` before the shot: at home (x 0.65, y 0) it would cover 0.16 m of the
    # 0.25-m goal mouth and block most shots without moving.
    mallet_x: tuple[float, float] = (0.62, 0.95)
    mallet_y: float = 0.3
    name: ClassVar[str] = "defend"

    def __post_init__(self) -> None:
        super().__post_init__()
        lo, hi = self.shot_speed
        if not 0.0 < lo <= hi:
            raise ValueError(f"defend: shot_speed must be 0 < low <= high, got {self.shot_speed}")
        if not 0.0 <= self.bank_share <= 1.0 or not 0.0 < self.bank_flatten <= 1.0:
            raise ValueError("defend: bank_share must be in [0, 1] and bank_flatten in (0, 1]")
        if not TABLE.centre_zone <= self.start_x[0] <= self.start_x[1] < TABLE.half_length:
            raise ValueError(f"defend: start_x {self.start_x} is off the opponent's half")
        if not (0.0 <= self.start_y < RIM_Y and 0.0 <= self.aim_y <= TABLE.goal_half_width):
            raise ValueError("defend: start_y must be on the table and aim_y in the goal mouth")
        if self.settle_steps < 1:
            raise ValueError(f"defend: settle_steps must be >= 1, got {self.settle_steps}")
        if not (GOAL_LINE_X < self.mallet_x[0] <= self.mallet_x[1] < BASE_OFFSET_X):
            raise ValueError(f"defend: mallet_x {self.mallet_x} is off the learner's half")

    def start(self, rng: np.random.Generator) -> PuckStart:
        start = np.array(
            [BASE_OFFSET_X + rng.uniform(*self.start_x), rng.uniform(-self.start_y, self.start_y)]
        )
        aim_y = rng.uniform(-self.aim_y, self.aim_y)
        run = start[0] - GOAL_LINE_X
        if rng.random() < self.bank_share:
            rim = 1.0 if rng.random() < 0.5 else -1.0
            rise = abs(rim * RIM_Y - start[1]) + abs(rim * RIM_Y - aim_y) / self.bank_flatten
            direction = np.array([-run, rim * rise])
        else:
            direction = np.array([-run, aim_y - start[1]])
        speed = rng.uniform(*self.shot_speed)
        return PuckStart(start, speed * direction / np.hypot(*direction))

    def mallet_start(self, rng: np.random.Generator, puck: PuckStart) -> np.ndarray | None:
        if self.preroll_steps == 0:
            return None
        return np.array([rng.uniform(*self.mallet_x), rng.uniform(-self.mallet_y, self.mallet_y)])

    def judge(self, state: EpisodeState, events: StepEvents, puck: PuckWorldState) -> Verdict:
        verdict = reset_verdict(state.side, events)
        if verdict.terminal:
            return Verdict(verdict.reward, True, False)  # only a stopped shot is a success here
        own_half = state.side.sign * float(puck.position[0]) > 0.0
        if state.entered and not own_half:
            return Verdict(1.0, True, True)  # sent back over the centre line
        state.entered |= own_half
        slow = own_half and float(np.hypot(*puck.velocity[:2])) < self.slow_puck
        state.slow_steps = state.slow_steps + 1 if slow else 0
        if state.slow_steps >= self.settle_steps:
            return Verdict(1.0, True, True)
        return Verdict(0.0, False, False)


# The prepare task's numbers are the 2023 challenge's: starts against a side rim (0.2-0.8 m from
# the centre line, the puck's centre within two mallet radii of the rim) or in a corner beside
# the goal (0.8-0.94 m, outside the goal mouth), drawn in proportion to their areas; the
# hittable region is 0.2-0.8 m from the centre line with |y| below the side starts.
RIM_REST_Y = TABLE.half_width - TABLE.puck_radius - 0.002  # a puck resting against a side rim
HITTABLE_Y = TABLE.half_width - TABLE.puck_radius - 2 * TABLE.mallet_radius  # 0.391 m


@dataclass(frozen=True)
class Prepare(Task):
    """Bring a puck resting against a side rim or in a corner of the learner's half to a
    hittable spot without letting it leave the half."""

    max_steps: int = 500
    approach: float = 0.5
    region: float = 1.0  # phi per m of the puck's distance from the hittable region
    side_x: tuple[float, float] = (0.2, 0.8)  # m from the centre line: the side-rim starts
    corner_x: tuple[float, float] = (0.8, 0.94)  # m from the centre line: the corner starts
    hittable_x: tuple[float, float] = (0.2, 0.8)  # m from the centre line
    hittable_y: float = HITTABLE_Y  # |y| bound of the hittable region, m
    settle_steps: int = 5  # steps the puck must rest (slower than slow_puck) in the region
    name: ClassVar[str] = "prepare"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (math.isfinite(self.region) and self.region >= 0.0):
            raise ValueError(f"prepare: region must be finite and >= 0, got {self.region}")
        for key in ("side_x", "corner_x", "hittable_x"):
            lo, hi = getattr(self, key)
            if not TABLE.centre_zone <= lo <= hi < TABLE.half_length:
                raise ValueError(f"prepare: {key} {lo, hi} is off the learner's half")
        if not TABLE.goal_half_width < self.hittable_y <= RIM_REST_Y:
            raise ValueError(
                f"prepare: hittable_y must be in ({TABLE.goal_half_width}, "
                f"{RIM_REST_Y:.4f}], got {self.hittable_y}"
            )
        if self.settle_steps < 1:
            raise ValueError(f"prepare: settle_steps must be >= 1, got {self.settle_steps}")

    def start(self, rng: np.random.Generator) -> PuckStart:
        side_y = (HITTABLE_Y, RIM_REST_Y)
        corner_y = (TABLE.goal_half_width, RIM_REST_Y)
        side_area = (self.side_x[1] - self.side_x[0]) * (side_y[1] - side_y[0])
        corner_area = (self.corner_x[1] - self.corner_x[0]) * (corner_y[1] - corner_y[0])
        if rng.random() < side_area / (side_area + corner_area):
            x_range, y_range = self.side_x, side_y
        else:
            x_range, y_range = self.corner_x, corner_y
        distance, y = rng.uniform(*x_range), rng.uniform(*y_range)
        sign = 1.0 if rng.random() < 0.5 else -1.0
        return PuckStart(np.array([BASE_OFFSET_X - distance, sign * y]), np.zeros(2))

    def judge(self, state: EpisodeState, events: StepEvents, puck: PuckWorldState) -> Verdict:
        verdict = reset_verdict(state.side, events)
        if verdict.terminal:  # a goal either way, a foul, a stuck or lost puck: not prepared
            return Verdict(min(verdict.reward, 0.0), True, False)
        distance = state.side.sign * float(puck.position[0])  # from the centre line
        if distance <= 0.0:
            return Verdict(-1.0, True, False)  # it left the learner's half
        lo, hi = self.hittable_x
        inside = lo < distance <= hi and abs(float(puck.position[1])) < self.hittable_y
        slow = float(np.hypot(*puck.velocity[:2])) < self.slow_puck
        state.slow_steps = state.slow_steps + 1 if inside and slow else 0
        if state.slow_steps >= self.settle_steps:
            return Verdict(1.0, True, True)
        return Verdict(0.0, False, False)

    def potential(self, obs: np.ndarray) -> float:
        """The common terms minus `region` x the puck's distance (m) from the region."""
        x, y = _robot_xy(obs[PUCK_STACK].reshape(-1, 2)[-1])
        distance = BASE_OFFSET_X - x  # from the centre line
        lo, hi = self.hittable_x
        dx = max(lo - distance, 0.0, distance - hi)
        dy = max(abs(y) - self.hittable_y, 0.0)
        return super().potential(obs) - self.region * math.hypot(dx, dy)


TASKS: dict[str, type[Task]] = {"hit": Hit, "defend": Defend, "prepare": Prepare}
TASK_NAMES = (TOURNAMENT, *TASKS)


def make_task(
    name: str, rules: dict[str, Any] | None = None, discount: float | None = None
) -> Task | None:
    """The task `name` with field overrides `rules` (TrainConfig.task_rules) and the learner's
    `discount`; None for the tournament. ValueError on unknown names or fields."""
    rules = dict(rules or {})
    if name == TOURNAMENT:
        if rules:
            raise ValueError("task_rules apply to a task, not to the tournament")
        return None
    if name not in TASKS:
        raise ValueError(f"task must be one of {TASK_NAMES}, got {name!r}")
    cls = TASKS[name]
    known = {f.name for f in dataclasses.fields(cls)} - {"discount"}
    unknown = sorted(set(rules) - known)
    if unknown:
        raise ValueError(f"task_rules: unknown {name} fields {unknown}; known: {sorted(known)}")
    for key, value in rules.items():
        if isinstance(value, list):
            rules[key] = tuple(value)
    if discount is not None:
        rules["discount"] = discount
    return cls(**rules)


# What a run moving on from a task to the tournament takes back from its preset: the opponents
# (the self-play pool instead of hold), the tournament's shaping and curriculum starts. Not the
# demonstrations, labels or cloning: a learner trained by RL goes on learning by RL.
TOURNAMENT_PLAY = ("fixed_opponent", "reward_shaping", "curriculum_starts")


def with_task(config: Any, name: str) -> Any:
    """A copy of TrainConfig `config` set up for task `name`: a task gets PURE_RL and a zero
    cloning weight; the tournament keeps the config's settings, or, coming from a task, gets
    its preset's TOURNAMENT_PLAY and pool back; the task rules start empty."""
    if name not in TASK_NAMES:
        raise ValueError(f"task must be one of {TASK_NAMES}, got {name!r}")
    out = dataclasses.replace(config, task=name, task_rules={}, dreamer=dict(config.dreamer))
    if name != TOURNAMENT:
        out = dataclasses.replace(out, **PURE_RL)
        out.selfplay = dataclasses.replace(config.selfplay, enabled=False)
        out.dreamer["bc_scale"] = 0.0
    elif config.task != TOURNAMENT:
        from airhockey_training.presets import make_preset

        preset = make_preset(config.preset)
        out = dataclasses.replace(out, **{k: getattr(preset, k) for k in TOURNAMENT_PLAY})
        out.selfplay = dataclasses.replace(config.selfplay, enabled=preset.selfplay.enabled)
    return out
