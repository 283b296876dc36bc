"""The nodes' rate-limited log of rejected input (plain Python: the logger is passed in).

A publisher gone bad sends the same bad message every cycle: logging each would flood the log
(50 lines a second per topic), and logging nothing would hide it. So every rejection is
counted, each kind is logged at most once per period, and the count in the line says how many
went unlogged; a new kind of fault shows at once.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Hashable

REJECT_LOG_PERIOD = 1.0  # s of steady time between log lines for one kind of rejection


class RejectionLog:
    """Count every rejection; log each kind at most once per `period`."""

    def __init__(
        self,
        warn: Callable[[str], None],
        period: float = REJECT_LOG_PERIOD,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.count = 0
        self._warn = warn
        self._period = period
        self._clock = clock
        self._logged: dict[Hashable, float] = {}  # kind -> clock time last logged

    def reject(self, kind: Hashable, text: str) -> bool:
        """Count one rejection; log `text (N so far)` unless its kind was logged within the
        period. True when it was logged (a caller may report it elsewhere at the same rate)."""
        self.count += 1
        now = self._clock()
        if now - self._logged.get(kind, -math.inf) < self._period:
            return False
        self._logged[kind] = now
        self._warn(f"{text} ({self.count} so far)")
        return True


def first_words(text: str, n: int) -> str:
    """The first n words of a reason: its kind, without the values that change every message."""
    return " ".join(text.split(" ", n)[:n])
