"""Which command each arm's next control step uses, in both timing modes.

Every command is used for at most one step; a step without one holds the arm (previous
position, zero velocity: MatchEnv's hold), so an arm never moves before its first command and
stops when commands stop. A rejected command counts as an answer that holds.

- realtime: a step uses the newest command that arrived since the previous step. An arm that
  has commanded before but sent nothing since the previous step is late: it is charged the time
  the observation it owes has waited by the time the step was due (a stopped IK node collects
  computation-time penalties, as an agent that overruns its step does in the challenge; a
  bridge that runs the step later than due keeps its own delay). A command's response time
  runs from its observation's publication to its sending, as its writer's middleware dated it,
  where that time is plausible (not after its arrival, at most MAX_TRANSIT before), otherwise
  to its arrival: time on the way and in a stalled bridge process is not the arm's. A command
  must carry the stamp of an observation the bridge published (one of the last 16): one that
  does not (a zero or made-up stamp, say) still moves the arm, but its response time is unknown
  and it answers nothing: it is counted as unmatched, and the observation owed stays owed, so
  the arm's next stamped answer, or its next step without a command, is charged the whole wait.
- lockstep: a step uses only a command stamped with the stamp of the observation it answers;
  older ones are stale and ignored. The step is due once every controlled arm has answered, or
  `timeout` wall seconds after the observation was published (the missing arms count as late and
  hold). Before every controlled arm has sent its first command the bridge waits without a
  timeout, so a match does not start (or drift) while nodes are still coming up.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass, field

from airhockey_description.frames import Side
from airhockey_description.types import ArmCommand

_KEEP_STAMPS = 16  # publish times remembered, to measure response times of slightly old stamps
# s: a sent time further before its arrival than this is taken for another clock's (the stack
# runs on one host: one clock; a stalled bridge received commands up to 0.34 s after their
# sending in the flood measurements of docs/results.md)
MAX_TRANSIT = 1.0


@dataclass
class ResponseStats:
    """Wall time from publishing an observation to the arrival of the command answering it."""

    count: int = 0
    total: float = 0.0
    worst: float = 0.0

    def add(self, seconds: float) -> None:
        self.count += 1
        self.total += seconds
        self.worst = max(self.worst, seconds)

    def summary(self) -> dict:
        mean = self.total / self.count if self.count else 0.0
        return {"count": self.count, "mean_s": mean, "max_s": self.worst}


@dataclass
class _Slot:
    command: ArmCommand | None = None  # None: the newest one was rejected
    stamp_ns: int = -1
    response: float | None = None  # wall seconds, if its stamp was one we published
    fresh: bool = False  # not used by a step yet
    matched: bool = True  # its stamp is one the bridge published (realtime checks it)
    ever: bool = False  # this arm has sent a command (valid or not) since start


@dataclass
class ArmCounters:
    stale: int = 0  # lockstep: stamped for an observation that was already answered
    late: int = 0  # lockstep: no answer within the timeout; realtime: none since the last step
    missing: int = 0  # realtime: no new command for a step (incl. before the first command)
    unmatched: int = 0  # realtime: stamped with no observation the bridge published
    response: ResponseStats = field(default_factory=ResponseStats)

    def summary(self) -> dict:
        return {
            "stale_commands": self.stale,
            "late_commands": self.late,
            "missing_commands": self.missing,
            "unmatched_commands": self.unmatched,
            "response_time": self.response.summary(),
        }


@dataclass(frozen=True)
class Taken:
    """The commands of one step (None = hold) and each arm's response time, if known."""

    commands: dict[Side, ArmCommand | None]
    response: dict[Side, float | None]  # realtime: a late arm's wait so far
    late: tuple[Side, ...] = ()  # controlled arms that did not answer in time


class CommandInbox:
    def __init__(self, lockstep: bool, controlled: Iterable[Side], timeout: float) -> None:
        if lockstep and not timeout > 0:
            raise ValueError(f"lockstep timeout must be > 0 s, got {timeout}")
        self.lockstep = lockstep
        self.controlled = tuple(controlled)
        self.timeout = timeout
        self.counters = {side: ArmCounters() for side in Side}
        self._slots = {side: _Slot() for side in Side}
        self._published: OrderedDict[int, float] = OrderedDict()
        self._stamp_ns = -1
        self._deadline = math.inf
        # wall time the oldest observation an arm has not answered went out (None: answered)
        self._owed_since: dict[Side, float | None] = dict.fromkeys(Side)

    def published(self, stamp_ns: int, now: float) -> None:
        """An observation with this stamp went out at wall time `now`; steps now answer it."""
        self._stamp_ns = stamp_ns
        self._deadline = now + self.timeout
        for side, since in self._owed_since.items():
            if since is None:
                self._owed_since[side] = now
        self._published[stamp_ns] = now
        self._published.move_to_end(stamp_ns)
        while len(self._published) > _KEEP_STAMPS:
            self._published.popitem(last=False)

    def put(
        self,
        side: Side,
        command: ArmCommand | None,
        stamp_ns: int,
        now: float,
        sent: float | None = None,
    ) -> bool:
        """Store a command (None if rejected) that arrived at wall time `now`, sent at `sent`
        if known (same clock); False if lockstep ignores it as stale."""
        slot = self._slots[side]
        slot.ever = True
        if self.lockstep and stamp_ns != self._stamp_ns:
            self.counters[side].stale += 1
            return False
        published = self._published.get(stamp_ns)
        slot.command, slot.stamp_ns, slot.fresh = command, stamp_ns, True
        slot.matched = published is not None
        answered = now if sent is None or not now - MAX_TRANSIT <= sent <= now else sent
        slot.response = None if published is None else max(answered - published, 0.0)
        if slot.matched:
            self._owed_since[side] = None
        else:
            self.counters[side].unmatched += 1
        return True

    def knows(self, stamp_ns: int) -> bool:
        """Is this the stamp of one of the last observations published?"""
        return stamp_ns in self._published

    def started(self) -> bool:
        """Every controlled arm has sent at least one command."""
        return all(self._slots[s].ever for s in self.controlled)

    def _answered(self, side: Side) -> bool:
        slot = self._slots[side]
        return slot.fresh and (not self.lockstep or slot.stamp_ns == self._stamp_ns)

    def ready(self, now: float) -> bool:
        """Lockstep: may the step answering the current observation run now?"""
        if all(self._answered(s) for s in self.controlled):
            return True
        return self.started() and now >= self._deadline

    def seconds_to_deadline(self, now: float) -> float:
        return self._deadline - now

    def take(self, now: float = math.nan, due: float | None = None) -> Taken:
        """The commands for the step about to run at wall time `now`, due at `due` (realtime
        pacing; None: now); each is used once."""
        until = now if due is None else min(now, due)
        commands: dict[Side, ArmCommand | None] = {}
        response: dict[Side, float | None] = {}
        late = []
        for side, slot in self._slots.items():
            counters = self.counters[side]
            commands[side], response[side] = None, None
            if self._answered(side):  # unmatched (realtime): it moves the arm, answers nothing
                commands[side], response[side] = slot.command, slot.response
                if slot.response is not None:
                    counters.response.add(slot.response)
            elif self.lockstep:
                if side in self.controlled:
                    counters.late += 1
                    late.append(side)
            else:
                counters.missing += 1
                owed = self._owed_since[side]
                if slot.ever and side in self.controlled and owed is not None:
                    counters.late += 1
                    late.append(side)
                    if math.isfinite(until):
                        response[side] = max(until - owed, 0.0)
            slot.fresh = False
        return Taken(commands, response, tuple(late))

    def forget(self) -> None:
        """Drop pending commands (after a reset: they answer observations of the old match)."""
        for slot in self._slots.values():
            slot.fresh = False
        self._published.clear()
        self._deadline = math.inf
        self._owed_since = dict.fromkeys(Side)
