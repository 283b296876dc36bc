"""Remove stale Fast DDS shared-memory files, leaving those that a running process still uses.

Fast DDS leaves `/dev/shm/fastrtps_*` segments (and their `_el`/`_sl` lock files and `sem.`
semaphores) behind when a process dies hard; stale ones can stall discovery later. Deleting all of
them would break ROS processes running right now (other test sessions on the same machine), so a
file group is removed only if no process has any member open or mapped (/proc/*/fd, /proc/*/maps).
"""

from __future__ import annotations

import argparse
import os
import re
import time
from pathlib import Path

MIN_AGE_S = 60.0
_MEMBER = re.compile(r"^(?:sem\.)?(fastrtps_[^/]*?)(?:_el|_sl|_mutex)?$")


def files_in_use(proc: Path = Path("/proc")) -> set[str]:
    """Paths any readable process has open or memory-mapped."""
    used: set[str] = set()
    for pid_dir in proc.glob("[0-9]*"):
        try:
            for fd in (pid_dir / "fd").iterdir():
                try:
                    used.add(os.readlink(fd))
                except OSError:
                    continue
            for line in (pid_dir / "maps").read_text().splitlines():
                parts = line.split(maxsplit=5)
                if len(parts) == 6:
                    used.add(parts[5].removesuffix(" (deleted)"))
        except OSError:
            continue
    return used


def stale_files(shm: Path, in_use: set[str], min_age_s: float = MIN_AGE_S) -> list[Path]:
    """Members of Fast DDS file groups none of whose members is in use or younger than min_age_s.

    The age guard covers a participant starting right now, between creating a file and mapping it.
    """
    now = time.time()
    groups: dict[str, list[Path]] = {}
    for path in shm.iterdir():
        match = _MEMBER.match(path.name)
        if match:
            groups.setdefault(match.group(1), []).append(path)
    stale = []
    for members in groups.values():
        if any(str(m) in in_use or now - _mtime(m) < min_age_s for m in members):
            continue
        stale += members
    return sorted(stale)


def _mtime(path: Path) -> float:
    try:
        return path.stat().st_mtime
    except FileNotFoundError:
        return 0.0


def clean(shm: Path = Path("/dev/shm"), min_age_s: float = MIN_AGE_S) -> list[Path]:
    removed = []
    for path in stale_files(shm, files_in_use(), min_age_s):
        try:
            path.unlink()
            removed.append(path)
        except FileNotFoundError:
            continue
    return removed


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shm", type=Path, default=Path("/dev/shm"))
    args = parser.parse_args()
    print(f"[ci] removed {len(clean(args.shm))} stale Fast DDS shm file(s) from {args.shm}")
