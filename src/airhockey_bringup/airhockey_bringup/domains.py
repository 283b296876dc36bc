"""ROS_DOMAIN_IDs leased through file locks, so concurrent runs on one machine never share one.

A lease is an exclusive `flock` on /tmp/airhockey-ros-domains/<id>.lock; the kernel drops it when
the holder exits, however it exits, so a crashed run never blocks an id. Ids 1..101 and 215..232
are used (their DDS ports lie outside Linux's ephemeral port range); 0 stays free for hand-run
tools. The lock fd is not inherited by child processes.
"""

from __future__ import annotations

import fcntl
import itertools
import os
from dataclasses import dataclass
from pathlib import Path

DOMAIN_IDS = (*range(1, 102), *range(215, 233))
LOCK_DIR = Path("/tmp/airhockey-ros-domains")
_counter = itertools.count()


@dataclass
class DomainLease:
    """A ROS_DOMAIN_ID held through an exclusive file lock until `release()`."""

    domain_id: int
    _fd: int

    def release(self) -> None:
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)


def try_claim(domain: int) -> DomainLease | None:
    """The lease of `domain`, or None while another holder has it."""
    LOCK_DIR.mkdir(exist_ok=True)
    fd = os.open(LOCK_DIR / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return DomainLease(domain, fd)


def claim_domain() -> DomainLease:
    """Claim a free domain id, starting at one derived from pid and a counter to spread tries."""
    start = (os.getpid() * 7 + next(_counter)) % len(DOMAIN_IDS)
    for offset in range(len(DOMAIN_IDS)):
        lease = try_claim(DOMAIN_IDS[(start + offset) % len(DOMAIN_IDS)])
        if lease is not None:
            return lease
    raise RuntimeError("all ROS domain ids are in use by other runs")
