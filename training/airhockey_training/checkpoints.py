"""A run's resume state as one unit: `ckpt/<n>/` folders and the `ckpt/LATEST` pointer.

A checkpoint is several files (learner, replay, episode log, counters) that only make sense
together: written one by one, a kill between two of them resumes with an old episode count and
a newer log (duplicate episode ids), a learner ahead of its counters, replay steps never
counted. So each checkpoint is written into `ckpt/<n>.tmp/`, closed by `manifest.json` (the
names and sizes of its files), renamed to `ckpt/<n>/`, and committed by atomically replacing
`ckpt/LATEST` (one line: `<n>`); only then are the older folders deleted. A kill at any moment
leaves the previous checkpoint or the new one named by the pointer, and whatever else it left
is removed at the next start (`clean`). A plain file as the pointer rather than a symlink: it
is replaced with the same atomic-write recipe as every other file here, and it survives copies
and archives that do not keep links.

The run directory's top level keeps `progress.json` and `episodes.csv` as convenience views:
copies of the latest checkpoint's, written after the pointer (a kill can leave one of them a
checkpoint behind; a resume never reads them).

The flat layout written before this module (learner.pt, replay.npz, episodes.csv and
progress.json in the run directory itself, progress.json last) is read as a checkpoint of its
own, so such a run resumes; its first checkpoint here moves it to `ckpt/`.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from airhockey_description.files import atomic_path, atomic_write_text, remove_stale_temporaries

FORMAT = "airhockey-run-checkpoint/1"
CKPT_DIR = "ckpt"
POINTER = "LATEST"
MANIFEST = "manifest.json"
PROGRESS, EPISODES, LEARNER, REPLAY = "progress.json", "episodes.csv", "learner.pt", "replay.npz"
VIEWS = (PROGRESS, EPISODES)


class RunCheckpointError(ValueError):
    """A checkpoint that the pointer names but that is missing or incomplete."""


@dataclass(frozen=True)
class Checkpoint:
    directory: Path
    flat: bool = False  # the run directory itself, in the layout from before ckpt/

    @property
    def progress(self) -> Path:
        return self.directory / PROGRESS

    @property
    def learner(self) -> Path:
        return self.directory / LEARNER

    @property
    def replay(self) -> Path:
        return self.directory / REPLAY

    @property
    def episodes(self) -> Path:
        return self.directory / EPISODES

    def verify(self) -> None:
        """Raise RunCheckpointError unless every file of the manifest is there at its size (a
        flat checkpoint has no manifest: nothing to check)."""
        if self.flat:
            return
        try:
            files = json.loads((self.directory / MANIFEST).read_text())["files"]
        except (OSError, ValueError, KeyError) as exc:
            raise RunCheckpointError(
                f"checkpoint {self.directory} has no valid {MANIFEST}: {exc}"
            ) from exc
        for name, size in files.items():
            path = self.directory / name
            actual = path.stat().st_size if path.is_file() else None
            if actual != size:
                raise RunCheckpointError(
                    f"checkpoint {self.directory}: {name} is {actual} bytes, manifest {size}"
                )


def _ckpt_dir(root: Path) -> Path:
    return Path(root) / CKPT_DIR


def _pointed(root: Path) -> str | None:
    pointer = _ckpt_dir(root) / POINTER
    return pointer.read_text().strip() if pointer.is_file() else None


def current(root: Path) -> Checkpoint | None:
    """The run's checkpoint to resume from: the one `ckpt/LATEST` names, else a flat-layout
    one (progress.json at the top, no pointer), else None (a fresh run)."""
    root = Path(root)
    name = _pointed(root)
    if name is not None:
        checkpoint = Checkpoint(_ckpt_dir(root) / name)
        if not checkpoint.directory.is_dir():
            raise RunCheckpointError(f"{_ckpt_dir(root) / POINTER} names {name}, which is missing")
        return checkpoint
    if (root / PROGRESS).is_file():
        return Checkpoint(root, flat=True)
    return None


def _fsync(path: Path) -> None:
    """Flush a file or a folder (its entries: a rename) to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def commit(root: Path, write: Callable[[Path], None]) -> Checkpoint:
    """Write the next checkpoint: `write(folder)` puts its files into an empty folder; then the
    manifest, the rename, the pointer, and the deletion of what it replaces (older folders, a
    flat layout's learner and replay)."""
    root = Path(root)
    folder = _ckpt_dir(root)
    folder.mkdir(parents=True, exist_ok=True)
    previous = _pointed(root)
    name = f"{int(previous) + 1 if previous is not None else 1:08d}"
    final, tmp = folder / name, folder / f"{name}.tmp"
    for stale in (tmp, final):  # a kill's leftovers of this number, never pointed to
        shutil.rmtree(stale, ignore_errors=True)
    tmp.mkdir()
    try:
        write(tmp)
        files = {p.name: p.stat().st_size for p in sorted(tmp.iterdir()) if p.is_file()}
        (tmp / MANIFEST).write_text(json.dumps({"format": FORMAT, "files": files}, indent=1))
        _fsync(tmp / MANIFEST)  # the other files were fsynced by their atomic writes
        _fsync(tmp)
    except BaseException:  # e.g. a full disk: the previous checkpoint stays the one named
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    tmp.rename(final)
    _fsync(folder)
    atomic_write_text(folder / POINTER, name + "\n")
    _fsync(folder)
    _remove(_superseded(root))
    return Checkpoint(final)


def _superseded(root: Path) -> list[Path]:
    """Everything in ckpt/ but the pointer and the folder it names (all of it without a
    pointer: the leftovers of a first checkpoint cut short), and once there is a pointer, a flat
    layout's learner and replay."""
    folder = _ckpt_dir(root)
    if not folder.is_dir():
        return []
    name = _pointed(root)
    out = [e for e in sorted(folder.iterdir()) if e.name not in (name, POINTER)]
    if name is not None:
        out += [root / n for n in (LEARNER, REPLAY) if (root / n).exists()]
    return out


def _remove(paths: list[Path]) -> None:
    for path in paths:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)


def publish(root: Path, checkpoint: Checkpoint) -> None:
    """Copy the checkpoint's progress.json and episodes.csv to the run directory's top level."""
    for name in VIEWS:
        with atomic_path(Path(root) / name) as tmp:
            shutil.copyfile(checkpoint.directory / name, tmp)


def clean(root: Path, subfolders: tuple[str, ...] = ("history", "pool")) -> list[Path]:
    """Remove what killed writes left: temporaries in the run directory and its `subfolders`,
    and what a checkpoint cut short left in ckpt/ (see `_superseded`). Returns what went. For
    the run's own writer at its start, when nothing else writes there."""
    root = Path(root)
    removed = remove_stale_temporaries(root)
    for sub in subfolders:
        removed += remove_stale_temporaries(root / sub)
    leftovers = _superseded(root)
    _remove(leftovers)
    return removed + leftovers
