"""Learning curves: episodic reward vs environment steps, as CSV and PNG (like the paper's figures).

The episode log is part of the checkpointed training state, and both files are rewritten
atomically from it, so a resumed run never duplicates or loses rows.
"""

from __future__ import annotations

import csv
import io
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from airhockey_description.files import atomic_path, atomic_write_text

if TYPE_CHECKING:
    from matplotlib.figure import Figure


@dataclass(frozen=True)
class EpisodeRecord:
    env_step: int  # learner env steps when the episode ended
    episode: int
    reward: float
    length: int
    opponent: str
    wall_s: float


COLUMNS = tuple(f.name for f in fields(EpisodeRecord))


def write_csv(records: list[EpisodeRecord], path: Path) -> None:
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(COLUMNS)
    writer.writerows(astuple(r) for r in records)
    atomic_write_text(path, buf.getvalue())


def read_csv(path: Path) -> list[EpisodeRecord]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [
        EpisodeRecord(
            env_step=int(r["env_step"]),
            episode=int(r["episode"]),
            reward=float(r["reward"]),
            length=int(r["length"]),
            opponent=r["opponent"],
            wall_s=float(r["wall_s"]),
        )
        for r in rows
    ]


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to `window` values (shorter at the start)."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return values
    csum = np.concatenate([[0.0], np.cumsum(values)])
    idx = np.arange(1, values.size + 1)
    lo = np.maximum(0, idx - window)
    return (csum[idx] - csum[lo]) / (idx - lo)


def plot_curve(
    records: list[EpisodeRecord], path: Path, title: str = "", window: int = 100
) -> None:
    """PNG of the episodic reward (points) and its moving average vs env steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r.env_step for r in records], dtype=np.float64)
    rewards = np.array([r.reward for r in records], dtype=np.float64)
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    if records:
        ax.scatter(steps, rewards, s=2, alpha=0.15, color="tab:blue", label="episode")
        ax.plot(steps, moving_average(rewards, window), color="tab:red", label=f"mean of {window}")
        ax.legend(loc="lower right")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episodic reward")
    ax.set_title(title or "learning curve")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_png(fig, path)


def save_png(fig: Figure, path: Path) -> None:
    """Write a matplotlib figure to a PNG atomically and close it (also when writing fails)."""
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
