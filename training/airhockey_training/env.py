"""The learner-vs-opponent training environment on the tournament simulation (MatchEnv).

The learner plays one arm (drawn per match), the opponent the other; both go through their own
guarded arm (`airhockey_ik.arm.GuardedArm`), the IK node's command path in deployment. One
episode is one puck: it ends at the next puck reset (goal, foul, stuck, out of bounds), at the
end of the match, or after `max_episode_steps` (a truncation). Noise and loss of tracking apply
to the learner only (docs/rules_and_penalties.md); the opponent is drawn from the pool at every
episode start (docs/training_recipe.md). With a task (`EnvConfig.task`, tasks.py) every episode
is a fresh match instead, started, ended, judged and rewarded by the task.

The network's raw action is what the replay stores; the EMA and de-normalisation are part of
the environment dynamics, as in deployment (`airhockey_policy.agent.action`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import (
    ArmObservation,
    MalletPolicy,
    MalletTargetCommand,
    Strategy,
)
from airhockey_ik.arm import GuardedArm, guard_configs
from airhockey_policy.agent.action import ActionFilter
from airhockey_policy.agent.observation import ObservationBuilder
from airhockey_policy.agent.rewards import reward as strategy_reward
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from airhockey_sim_bridge.sim.noise import NoiseConfig as SimNoiseConfig

from airhockey_training.config import NoiseConfig
from airhockey_training.noise import AgentNoise, sim_noise
from airhockey_training.shaping import Shaping
from airhockey_training.starts import CurriculumStarts
from airhockey_training.tasks import EpisodeState, Task

OpponentDraw = Callable[[], tuple[str, MalletPolicy]]


@dataclass
class EnvConfig:
    strategy: Strategy = Strategy.BALANCED
    match_steps: int = 45_000
    max_episode_steps: int = 3_000  # 60 s without a puck reset: truncate the episode
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    shaping: Shaping = field(default_factory=Shaping)  # off: the sparse rewards only
    starts: CurriculumStarts = field(default_factory=CurriculumStarts)  # off: rules' placements
    task: Task | None = None  # None: the tournament (episode = one puck of a long match)
    ik_mode: str = "paper"  # both arms' IK step (ik.IK_MODES): paper | posture


@dataclass
class StepOutput:
    obs: np.ndarray  # (40,) the learner's next observation
    reward: float  # what the learner trains on: the sparse reward plus any shaping term
    is_last: bool  # the episode ended (terminal or truncated)
    is_terminal: bool  # it ended at a puck reset (a true end of the game state)
    episode_reward: float  # the sparse rewards of the episode so far (no shaping)
    episode_length: int
    opponent: str
    success: bool = False  # the task's success (the tournament: the learner scored)


class _Idle:
    """Placeholder opponent until the first episode draws one."""

    def reset(self, obs: ArmObservation) -> None:
        pass

    def act(self, obs: ArmObservation) -> MalletTargetCommand:
        raise ValueError("no opponent drawn yet")


def _is_reset(reason: object) -> bool:
    return reason is not None and int(reason) != 0


class TrainingEnv:
    """One learner arm against pool opponents; `reset()` starts an episode, `step(a)` plays."""

    def __init__(self, config: EnvConfig, draw_opponent: OpponentDraw, seed: int = 0) -> None:
        self.config = config
        self.strategy = Strategy(config.strategy)
        self._draw = draw_opponent
        self._rng = np.random.default_rng(seed)
        self._match = MatchEnv(MatchConfig(steps=config.match_steps), seed)
        self.kin = ArmKinematics()
        self._opp_kin = ArmKinematics()
        self.builder = ObservationBuilder(self.kin)
        self.filter = ActionFilter(self.strategy)
        self.noise = AgentNoise(config.noise, np.random.default_rng([seed, 1]))
        self._arm = GuardedArm(self.kin, guard_configs(ik_mode=config.ik_mode))
        self._arm.use(self.strategy)
        self._opp_arm = GuardedArm(self._opp_kin, guard_configs(ik_mode=config.ik_mode))
        self._opponent: MalletPolicy = _Idle()
        self.side = Side.LEFT
        self._obs: dict[Side, ArmObservation] | None = None
        self._learner_obs: ArmObservation | None = None
        self._match_over = True
        self._has_opponent = False
        self.opponent_name = ""
        self._ep_reward = 0.0
        self._ep_length = 0
        self._truncated = False  # the last episode was cut mid-puck: keep the fault timer
        self._last_obs: np.ndarray | None = None  # the learner's previous observation vector
        self._starts_rng = np.random.default_rng([seed, 2])
        self._task_rng = np.random.default_rng([seed, 3])
        self._episode = EpisodeState(self.side)

    @property
    def learner_view(self) -> ArmObservation | None:
        """What the learner's arm observes now (with its noise), as an ArmObservation."""
        return self._learner_obs

    def _set_learner_noise(self) -> None:
        """Only the learner's arm sees noise and loss of tracking (docs/rules_and_penalties.md)."""
        self._match.config.noise = {
            self.side: sim_noise(self.config.noise),
            self.side.other: SimNoiseConfig(),
        }

    # -- episodes ----------------------------------------------------------------------------

    def reset(self, puck_spot: np.ndarray | None = None) -> np.ndarray:
        """Begin an episode (a new match first if the last one ended); returns the first obs.
        `puck_spot` (x, y in the learner's robot frame) puts the episode's puck there at rest:
        for measurements that start from chosen serves."""
        if self.config.task is not None:
            self._task_start(self.config.task, puck_spot)
            keep_fault_timer = False
        else:
            self._tournament_start(puck_spot)
            keep_fault_timer = self._truncated and not self._match_over
        assert self._obs is not None
        self.opponent_name, self._opponent = self._draw()
        self._opponent.reset(self._obs[self.side.other])  # its arm keeps its last command
        if self._opp_arm.latched:
            self._opp_arm.clear_fault()
        self._has_opponent = True
        learner = self._learner_obs
        assert learner is not None
        self.builder.reset(learner, keep_fault_timer=keep_fault_timer)
        q = np.asarray(learner.joint_positions, dtype=float)
        self.filter.reset(self.kin.fk(q)[:2] if np.all(np.isfinite(q)) else None)
        if self._arm.latched:
            self._arm.clear_fault()
        self._ep_reward = 0.0
        self._ep_length = 0
        self._last_obs = self.builder.build(learner, self.noise.own_mallet_offset())
        return self._last_obs

    def _tournament_start(self, puck_spot: np.ndarray | None) -> None:
        # The puck was just placed (a new match, or the last episode ended at a reset): a
        # curriculum spot may replace it; a truncated episode's puck plays on where it is.
        placed = self._match_over or self._obs is None or not self._truncated
        if self._match_over or self._obs is None:
            self._new_match()
        spot = self.config.starts.draw(self.side, self._starts_rng) if placed else None
        if puck_spot is not None:
            spot = self._to_world(puck_spot)
        if spot is not None:
            self._place(spot)

    def _task_start(self, task: Task, puck_spot: np.ndarray | None) -> None:
        """Every task episode is a fresh match (arms at their initial posture), its puck where
        the task puts it (`puck_spot`: there at rest instead)."""
        self._new_match()
        start = task.start(self._task_rng)
        if puck_spot is not None:
            start = start._replace(position=np.asarray(puck_spot), velocity=np.zeros(2))
        mallet = task.mallet_start(self._task_rng, start)
        spot = self._to_world(start.position)
        if mallet is not None:  # the puck waits at rest while the learner's arm moves there
            self._place(spot)
            self._drive_mallet(mallet, task.preroll_steps)
        velocity = BASE_FRAMES[self.side].vec_to_world(np.append(start.velocity, 0.0))
        self._place(spot, velocity[:2])
        self._episode = EpisodeState(self.side)

    def _drive_mallet(self, target: np.ndarray, steps: int) -> None:
        """Move the learner's mallet towards `target` (robot xy) through its guard, the
        opponent holding still: a task's episode can start with the arm away from home."""
        for _ in range(steps):
            arm = self._obs[self.side]
            goal = MalletTargetCommand(target, self.strategy)
            cmd = self._arm.step(goal, arm.joint_positions, arm.joint_velocities).command
            self._obs = self._match.step({self.side: cmd}).observations

    def _to_world(self, robot_xy: np.ndarray) -> np.ndarray:
        robot = np.array([robot_xy[0], robot_xy[1], 0.0], dtype=float)
        return BASE_FRAMES[self.side].to_world(robot)[:2]

    def _place(self, spot: np.ndarray, velocity: np.ndarray | None = None) -> None:
        self._obs = self._match.place_puck(spot, velocity)
        self._learner_obs = self._obs[self.side]

    def _new_match(self) -> None:
        self.side = Side.LEFT if self._rng.random() < 0.5 else Side.RIGHT
        self._set_learner_noise()
        self._obs = self._match.reset(seed=int(self._rng.integers(2**31)))
        self._learner_obs = self._obs[self.side]
        self._arm.reset(self._learner_obs.joint_positions)
        self._opp_arm.reset(self._obs[self.side.other].joint_positions)
        self._match_over = False

    def step(self, action: np.ndarray) -> StepOutput:
        if self._obs is None or not self._has_opponent:
            raise RuntimeError("TrainingEnv.reset() must be called before step()")
        side, other = self.side, self.side.other
        true_learner = self._obs[side]
        target = MalletTargetCommand(self.noise.action(self.filter(action).position), self.strategy)
        learner_cmd = self._arm.step(
            target, true_learner.joint_positions, true_learner.joint_velocities
        ).command
        opp_cmd = self._opp_arm.follow(self._opponent, self._obs[other]).command
        result = self._match.step({side: learner_cmd, other: opp_cmd})
        self._obs = result.observations
        self._learner_obs = self._obs[side]
        events = result.events
        task = self.config.task
        if task is None:
            r = strategy_reward(self.strategy, side, events.goal_by, events.foul_by)
            terminal = _is_reset(events.reset_reason)
            success = events.goal_by is side
            max_steps = self.config.max_episode_steps
        else:
            r, terminal, success = task.judge(self._episode, events, result.puck_world)
            max_steps = task.max_steps
        self._ep_reward += r
        self._ep_length += 1
        self._match_over = bool(events.match_over)
        truncated = self._match_over or self._ep_length >= max_steps
        self._truncated = truncated and not terminal
        seen = self._learner_obs
        if terminal and events.puck_at_event is not None:
            seen = self._terminal_view(seen, events.puck_at_event)
        obs = self.builder.build(seen, self.noise.own_mallet_offset())
        assert self._last_obs is not None
        shaping = self.config.shaping if task is None else task
        shaped = r + shaping.reward(self._last_obs, obs, terminal)
        self._last_obs = obs
        return StepOutput(
            obs=obs,
            reward=shaped,
            is_last=terminal or truncated,
            is_terminal=terminal,
            episode_reward=self._ep_reward,
            episode_length=self._ep_length,
            opponent=self.opponent_name,
            success=success,
        )

    def _terminal_view(self, obs: ArmObservation, puck) -> ArmObservation:
        """The learner's last view of an episode shows the puck where the event happened (in
        the goal, say), not the next puck: the world model can then predict the reward."""
        frame = BASE_FRAMES[self.side]
        v = frame.vec_to_robot(np.array([puck.velocity[0], puck.velocity[1], 0.0]))
        return dataclasses.replace(
            obs,
            puck_position=frame.to_robot(puck.position)[:2],
            puck_yaw=frame.yaw_to_robot(puck.yaw),
            puck_velocity=np.array([v[0], v[1], puck.velocity[2]]),
        )

    def report(self) -> dict:
        return self._match.report()

    def mallet_position(self) -> np.ndarray:
        """The learner's true (noise-free) mallet xy, robot frame: for measurements, not for
        the agent, which sees only its noisy observation."""
        return self._match.ee_position(self.side)[:2].copy()

    def puck_position_and_speed(self) -> tuple[np.ndarray, float]:
        """The puck's true xy in the learner's robot frame and its speed (m/s): for
        measurements, like `mallet_position`."""
        puck = self._match.puck_state()
        xy = BASE_FRAMES[self.side].to_robot(puck.position)[:2]
        return xy, float(np.hypot(*puck.velocity[:2]))
