"""Learning curves: episodic reward and task success vs environment steps, as CSV and PNG.

The reward panel is the paper's figure; below it the success rate (a moving average of the
episodes' success flags: for a task its own success, for the tournament a goal by the learner)
against env steps and against learner updates, with the task changes of a run marked.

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
    updates: int = 0  # learner updates when the episode was logged
    task: str = "tournament"
    success: bool | None = None  # None: not logged (an episode log from before tasks)


COLUMNS = tuple(f.name for f in fields(EpisodeRecord))


def write_csv(records: list[EpisodeRecord], path: Path) -> None:
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(COLUMNS)
    for r in records:
        row = astuple(r)
        writer.writerow((*row[:-1], "" if r.success is None else int(r.success)))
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
            updates=int(r.get("updates") or 0),
            task=r.get("task") or "tournament",
            success=bool(int(r["success"])) if r.get("success") else None,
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
    """PNG of the episodic reward (points) and its moving average vs env steps, and of the
    success rate vs env steps and vs updates; dashed lines where the run changed its task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r.env_step for r in records], dtype=np.float64)
    rewards = np.array([r.reward for r in records], dtype=np.float64)
    judged = [r for r in records if r.success is not None]
    fig, axes = plt.subplots(3 if judged else 1, 1, figsize=(7, 9 if judged else 4), dpi=100)
    axes = np.atleast_1d(axes)
    ax = axes[0]
    if records:
        ax.scatter(steps, rewards, s=2, alpha=0.15, color="tab:blue", label="episode")
        ax.plot(steps, moving_average(rewards, window), color="tab:red", label=f"mean of {window}")
        ax.legend(loc="lower right")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episodic reward")
    ax.set_title(title or "learning curve")
    if judged:
        for ax, key, label in (
            (axes[1], "env_step", "environment steps"),
            (axes[2], "updates", "learner updates"),
        ):
            for k, part in enumerate(task_segments(judged)):  # one mean per task stretch
                x = np.array([getattr(r, key) for r in part], dtype=np.float64)
                rate = moving_average(np.array([float(r.success) for r in part]), window)
                name = f"success rate, mean of {window}" if k == 0 else None
                ax.plot(x, rate, color="tab:green", label=name)
            ax.set_xlabel(label)
            ax.set_ylabel("success rate")
            ax.set_ylim(-0.02, 1.02)
            ax.legend(loc="upper left")
    for ax, key in zip(axes, ("env_step", "env_step", "updates"), strict=False):
        for part in task_segments(records)[1:]:
            at = getattr(part[0], key)
            ax.axvline(at, color="grey", linestyle="--", linewidth=1)
            ax.annotate(
                part[0].task, (at, 1.0), xycoords=("data", "axes fraction"), va="top", fontsize=8
            )
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save_png(fig, path)


def task_segments(records: list[EpisodeRecord]) -> list[list[EpisodeRecord]]:
    """The records split where the task changes (in log order)."""
    parts: list[list[EpisodeRecord]] = []
    for r in records:
        if not parts or parts[-1][-1].task != r.task:
            parts.append([])
        parts[-1].append(r)
    return parts


def save_png(fig: Figure, path: Path) -> None:
    """Write a matplotlib figure to a PNG atomically and close it (also when writing fails)."""
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
