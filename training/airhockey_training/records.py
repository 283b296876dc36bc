"""A run's small records, for keeping in the repository without its weights and replay.

`experiments/records/<name>/` folders hold what is needed to read a run later: the full config, the
progress counters, the episode log, the learning curve, and the TensorBoard scalars exported
as one CSV (one row per logged env step, one column per tag), so they can be plotted or diffed
without TensorBoard and without the event files' binary format.
"""

from __future__ import annotations

import csv
import io
import shutil
from pathlib import Path

from airhockey_description.files import atomic_write_text

RECORD_FILES = ("config.yaml", "progress.json", "episodes.csv", "curve.png")
SCALARS_FILE = "scalars.csv"


def read_scalars(tb_dir: Path) -> dict[str, list[tuple[int, float]]]:
    """Every scalar tag of a TensorBoard log directory as (step, value) pairs."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(tb_dir), size_guidance={"scalars": 0})
    events.Reload()
    return {
        tag: [(int(e.step), float(e.value)) for e in events.Scalars(tag)]
        for tag in sorted(events.Tags()["scalars"])
    }


def scalars_csv(scalars: dict[str, list[tuple[int, float]]]) -> str:
    """One row per step, one column per tag; a tag not logged at a step leaves its cell empty
    (the last value logged at a step wins)."""
    tags = list(scalars)
    rows: dict[int, dict[str, float]] = {}
    for tag, points in scalars.items():
        for step, value in points:
            rows.setdefault(step, {})[tag] = value
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["env_step", *tags])
    for step in sorted(rows):
        cells = rows[step]
        writer.writerow([step, *(f"{cells[t]:.6g}" if t in cells else "" for t in tags)])
    return out.getvalue()


def export_record(run_dir: Path, dest: Path) -> list[str]:
    """Copy a run's records into `dest` (created); returns the names written."""
    run_dir, dest = Path(run_dir), Path(dest)
    if not (run_dir / "progress.json").exists():
        raise FileNotFoundError(f"{run_dir} is not a run directory (no progress.json)")
    dest.mkdir(parents=True, exist_ok=True)
    written = []
    for name in RECORD_FILES:
        if (run_dir / name).exists():
            shutil.copy2(run_dir / name, dest / name)
            written.append(name)
    if (run_dir / "tb").is_dir():
        atomic_write_text(dest / SCALARS_FILE, scalars_csv(read_scalars(run_dir / "tb")))
        written.append(SCALARS_FILE)
    return written
