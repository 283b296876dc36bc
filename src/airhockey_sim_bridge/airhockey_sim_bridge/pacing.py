"""Real-time pacing of control steps against a monotonic clock.

Step k is due at start + k * period. Small delays are caught up (the next step comes sooner),
but after a stall longer than `max_lag` the schedule re-syncs to now: the steps missed are
dropped rather than run in a burst, which would hand the agents a fast-forwarded game.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class RealTimePacer:
    period: float  # wall seconds per control step (control dt / real-time factor)
    max_lag: float  # wall seconds behind schedule beyond which the schedule re-syncs
    resyncs: int = 0
    _due: float | None = None

    def __post_init__(self) -> None:
        if not self.period > 0 or not self.max_lag >= 0:
            raise ValueError(f"need period > 0 and max_lag >= 0, got {self.period}, {self.max_lag}")

    def restart(self, now: float) -> None:
        """(Re)start the schedule, e.g. after a pause or reset: the next step is a period away."""
        self._due = now + self.period

    def remaining(self, now: float) -> float:
        """Seconds until the next step is due (<= 0: step now)."""
        if self._due is None:
            self.restart(now)
        return self._due - now

    def stepped(self, now: float) -> None:
        """A step was taken at `now`; schedule the next one (re-syncing after a stall)."""
        if self._due is None:
            self.restart(now)
            return
        if now - self._due > self.max_lag:
            self.resyncs += 1
            self._due = now + self.period
        else:
            self._due += self.period
