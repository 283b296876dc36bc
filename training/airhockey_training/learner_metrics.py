"""The learner's own curve in a form that outlives the machine: binned TensorBoard scalars.

A run's TensorBoard event files stay in its run directory (a campaign record leaves them out:
they grow with the run), so what the learner's losses, policy std and advantages did would be
lost with the machine, and with it the reason a stage stalls. A campaign snapshot therefore
writes `learner_metrics.csv` into its record: the trainer's `train/` scalars averaged over bins
of `BIN_STEPS` env steps. The previous record's rows are kept for the env steps the event files
no longer cover (a run continued on a fresh machine starts new event files).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

FILE = "learner_metrics.csv"
BIN_STEPS = 20_000  # env steps per row
# The trainer's `train/<tag>` scalars (DreamerAgent.update's metrics) a record keeps.
TAGS = (
    "policy_std",
    "policy_ent",
    "adv_abs",
    "ret_mean",
    "ret_scale",
    "imag_val",
    "loss_wm",
    "loss_rew",
    "loss_rec",
    "loss_policy",
    "loss_value",
    "agc_clip_fraction",
)
COLUMNS = ("env_step", "points", *TAGS)


def read_scalars(tb_dir: Path) -> dict[str, dict[int, float]]:
    """{tag: {env step: value}} of the TAGS in every event file of `tb_dir` (a later file's
    value wins a step logged twice, as after a resume from an earlier checkpoint). A file that
    cannot be read is left out: these rows are a view and never stop a snapshot."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    scalars: dict[str, dict[int, float]] = {}
    for path in sorted(Path(tb_dir).glob("events.out.tfevents.*")):
        events = EventAccumulator(str(path), size_guidance={"scalars": 0})
        try:
            events.Reload()
        except Exception:  # a torn or foreign file: left out, the snapshot goes on
            continue
        logged = set(events.Tags().get("scalars", []))
        for tag in TAGS:
            if f"train/{tag}" in logged:
                points = scalars.setdefault(tag, {})
                points.update((e.step, e.value) for e in events.Scalars(f"train/{tag}"))
    return scalars


def binned(scalars: dict[str, dict[int, float]], bin_steps: int = BIN_STEPS) -> list[dict]:
    """One row per bin of `bin_steps` env steps that holds a finite value: each tag's mean
    ("" where the bin has none) and the most values any tag had there (`points`)."""
    bins: dict[int, dict[str, list[float]]] = {}
    for tag, points in scalars.items():
        for step, value in points.items():
            if math.isfinite(value):
                start = step // bin_steps * bin_steps
                bins.setdefault(start, {}).setdefault(tag, []).append(value)
    rows = []
    for start in sorted(bins):
        values = bins[start]
        row: dict = {"env_step": start, "points": max(len(v) for v in values.values())}
        for tag in TAGS:
            row[tag] = round(sum(values[tag]) / len(values[tag]), 6) if tag in values else ""
        rows.append(row)
    return rows


def read_rows(path: Path) -> list[dict]:
    """A written file's rows (none if there is no file)."""
    if not Path(path).exists():
        return []
    with open(path, newline="") as f:
        return [{**row, "env_step": int(row["env_step"])} for row in csv.DictReader(f)]


def merged(previous: list[dict], rows: list[dict]) -> list[dict]:
    """The previous rows before the first bin `rows` cover, then `rows`."""
    first = rows[0]["env_step"] if rows else math.inf
    return [r for r in previous if r["env_step"] < first] + rows


def render(rows: list[dict]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()
