"""Named training presets: the paper's GPU-workstation setup and one sized for a 2-core CPU."""

from __future__ import annotations

from collections.abc import Callable

from airhockey_training.config import SelfPlayConfig, TrainConfig
from airhockey_training.worker_pools import default_workers


def paper() -> TrainConfig:
    """The paper's setup (docs/training_recipe.md#paper-setup): size12m (~9.7 M params), 10 workers,
    train ratio 512, batch 32 x 64, imagination horizon 50, replay 1e7, 100 M env steps. Meant for
    a GPU workstation."""
    return TrainConfig(
        preset="paper",
        device="auto",
        total_steps=100_000_000,
        workers=10,
        backend="mp",
        torch_threads=4,
        prefill_steps=10_000,
        dreamer_size="size12m",
        dreamer={
            "train_ratio": 512.0,
            "batch_size": 32,
            "batch_length": 64,
            "imag_horizon": 50,
            "replay_capacity": 10_000_000,
            "replay_mem_gb": 32.0,
        },
        selfplay=SelfPlayConfig(snapshot_every_episodes=1000),
        history_every_episodes=10_000,  # ~20 kept snapshots of ~120 MB over 100 M steps
        sync_every_updates=100,
    )


def cpu() -> TrainConfig:
    """Two CPU cores: size1m (~0.64 M params), cores - 1 env workers beside a 1-thread learner,
    train ratio 16 with batch 8 x 32 (one update per 16 env steps: the learner is the
    bottleneck, so a low ratio buys more experience per update, and small batches ~3x more
    updates per second), horizon 15 imagined from the last 8 steps of each replayed chunk,
    learning rate 1e-4 with a 200-update warm-up (a few thousand updates per hour, not the
    reference's millions), the first 20,000 env steps played by the baseline demonstrator (its
    normalised mallet target as the action), which then goes on labelling the learner's own
    steps with the action it would take (DAgger), and the actor clones those labels
    (behaviour-cloning weight 1) beside its imagination loss, potential-based reward shaping 0.5
    (puck towards the opponent, off one's own half; the optimal policy is unchanged), replay 1e6
    steps, 1 M env steps; self-play snapshots every 200 episodes and history every 50, so the
    pool grows and two-step finds 8 checkpoints per strategy within hours. The demonstrator
    strikes once within 15 cm of its run-up point below 0.5 m/s (the baseline's own planner
    waits for 5 mm and 0.1 m/s): a clone stops short of the run-up point, and with the strict
    line-up its labels never say strike, so it never hits a resting puck and fouls; at 15 cm a
    clone that shadows the puck at the contact point counts as lined up too. A quarter of the
    puck placements are curriculum starts, at rest anywhere on the learner's half (corners and
    rims the rules' start area never produces), where the clones fouled; a half share eroded
    their defence. Measured effects: docs/results.md#recipe-experiments. The learner update is
    torch.compiled (dreamer.compile: about 2x the eager updates per second at this batch; the
    first update compiles, minutes once per machine, then seconds from torch's disk cache)."""
    return TrainConfig(
        preset="cpu",
        device="cpu",
        total_steps=1_000_000,
        workers=default_workers(),
        backend="mp",
        torch_threads=1,
        prefill_steps=5_000,
        demo_steps=20_000,
        expert_labels=True,
        demo_action="target",
        demo_planner={"line_up_tolerance": 0.15, "line_up_speed": 0.5},
        reward_shaping=0.5,
        curriculum_starts=0.25,
        dreamer_size="size1m",
        dreamer={
            "train_ratio": 16.0,
            "batch_size": 8,
            "batch_length": 32,
            "imag_horizon": 15,
            "imag_last": 8,
            "lr": 1e-4,
            "warmup": 200,
            "bc_scale": 1.0,
            "replay_capacity": 1_000_000,
            "replay_mem_gb": 2.0,
            "compile": True,
        },
        selfplay=SelfPlayConfig(snapshot_every_episodes=200),
        history_every_episodes=50,
        sync_every_updates=25,
    )


def smoke() -> TrainConfig:
    """A few hundred steps with a tiny model: checks the pipeline end to end (tests, CI)."""
    config = cpu()
    config.preset = "smoke"
    config.total_steps = 400
    config.prefill_steps = 100
    config.demo_steps = 100  # a few demonstration steps, then the learner's own policy
    config.match_steps = 300
    config.max_episode_steps = 50
    config.dreamer = {
        "deter": 64,
        "hidden": 16,
        "classes": 4,
        "stoch": 4,
        "units": 16,
        "blocks": 4,
        "bins": 31,
        "train_ratio": 64.0,
        "batch_size": 2,
        "batch_length": 16,
        "imag_horizon": 5,
        "replay_capacity": 10_000,
        "replay_mem_gb": 0.1,
        "warmup": 1,
        "compile": False,  # a compile would take longer than the whole smoke run
    }
    config.selfplay = SelfPlayConfig(snapshot_every_episodes=2)
    config.history_every_episodes = 2
    config.sync_every_updates = 2
    config.log_every_steps = 50
    config.checkpoint_every_s = 1e9
    return config


PRESETS: dict[str, Callable[[], TrainConfig]] = {"paper": paper, "cpu": cpu, "smoke": smoke}


def make_preset(name: str) -> TrainConfig:
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose one of {list(PRESETS)}")
    return PRESETS[name]()


def describe() -> str:
    """One paragraph per preset, for `--help`."""
    return "\n".join(f"  {name}: {' '.join(fn.__doc__.split())}" for name, fn in PRESETS.items())
