"""Atomic file writes: a reader sees the old file or the whole new one, never a partial one.

Every writer of checkpoints, results, reports and logs goes through here so that the recipe
(temporary file in the same folder, fsync, os.replace, clean-up on failure) lives in one place.
Folders (policy directories) are written beside their destination and renamed into place; an
old folder is moved aside first, since a rename cannot replace a non-empty folder. A kill skips
the clean-up, so a long-lived writer calls `remove_stale_temporaries` on its folders at start.
"""

import os
import re
import shutil
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

# `.<name>.<uuid hex>.<suffix>`: the temporaries of atomic_path and atomic_dir, and the `.old`
# folder atomic_dir moves aside.
_TEMPORARY = re.compile(r"^\.(?P<name>.+)\.[0-9a-f]{32}\.(?P<suffix>[A-Za-z0-9]+)$")


@contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield an empty temporary file next to ``path``; on success it replaces ``path``.

    The temporary file is created in the same folder (os.replace is atomic only within one file
    system) and ends in ``suffix`` so that writers that pick a format from the name (matplotlib,
    Pillow, ffmpeg, numpy) still work. On an exception it is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex}{suffix}"
    # O_EXCL: never clobber another writer's file; 0o666 so the umask decides, as for open().
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode(encoding))


@contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Yield an empty temporary folder next to ``path``; on success it replaces ``path``.

    On an exception the temporary folder is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex}.tmp"
    tmp.mkdir()
    try:
        yield tmp
        old = None
        if path.exists():
            old = path.parent / f".{path.name}.{uuid.uuid4().hex}.old"
            path.rename(old)
        tmp.rename(path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def atomic_copy_tree(src: str | Path, dest: str | Path) -> None:
    """Copy the folder ``src`` to ``dest`` (replacing it) so that ``dest`` is never half-copied."""
    with atomic_dir(dest) as tmp:
        shutil.copytree(src, tmp, dirs_exist_ok=True)


def is_temporary(name: str) -> bool:
    """Whether a file or folder name is one of atomic_path's or atomic_dir's temporaries."""
    return _TEMPORARY.match(name) is not None


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Remove what killed atomic writes left in ``folder`` (not recursively) and return it.

    A folder that a kill left moved aside (``.old``) with nothing in its place is put back, so
    the reader still finds the previous version. Only for a folder that no other process is
    writing into at the time: their temporaries look the same.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = []
    for entry in sorted(folder.iterdir()):
        match = _TEMPORARY.match(entry.name)
        if match is None:
            continue
        target = folder / match["name"]
        if match["suffix"] == "old" and entry.is_dir() and not target.exists():
            entry.rename(target)
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        removed.append(entry)
    return removed
