"""Lockstep answering for the IK node: a joint state is answered with the target made from it.

Normally the IK node answers every joint state at once with the newest target, which was made
from an earlier observation; how much earlier depends on which message wins the race. With the
sim bridge in lockstep that makes matches irreproducible and one step behind the in-process
evaluation (where the command of step t comes from observation t). The gate holds a joint state
back until the target stamped with its stamp has arrived, or `wait` seconds have passed (a dead
or slow policy: the node then answers anyway, with its stale-target hold), so every joint state
still gets exactly one answer. A repeated stamp (the bridge re-offers an observation while nodes
come up) is answered with the same command again, without stepping the guard twice.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

Payload = TypeVar("Payload")
Answer = TypeVar("Answer")


@dataclass(frozen=True)
class _Held(Generic[Payload]):
    payload: Payload
    stamp_ns: int
    deadline: float  # monotonic time at which it is answered without its target


class LockstepGate(Generic[Payload, Answer]):
    """One joint state in waiting at most; a newer one replaces it (the bridge moved on)."""

    def __init__(self, wait: float) -> None:
        if not wait > 0:
            raise ValueError(f"lockstep wait must be > 0 s, got {wait}")
        self.wait = wait
        self._target_ns: int | None = None
        self._held: _Held[Payload] | None = None
        self._answered: tuple[int, Answer] | None = None

    def repeat(self, stamp_ns: int) -> Answer | None:
        """The answer already given to this stamp, if any (send it again, step nothing)."""
        if self._answered is not None and self._answered[0] == stamp_ns:
            return self._answered[1]
        return None

    def joint_state(self, payload: Payload, stamp_ns: int, now: float) -> Payload | None:
        """`payload` back if its target is already here (answer now), else None (held)."""
        if self._target_ns == stamp_ns:
            self._held = None
            return payload
        self._held = _Held(payload, stamp_ns, now + self.wait)
        return None

    def target(self, stamp_ns: int) -> Payload | None:
        """A target with this stamp arrived: the held joint state it answers, if any."""
        self._target_ns = stamp_ns
        held = self._held
        if held is not None and held.stamp_ns == stamp_ns:
            self._held = None
            return held.payload
        return None

    def expired(self, now: float) -> Payload | None:
        """The held joint state whose wait is over, if any."""
        held = self._held
        if held is not None and now >= held.deadline:
            self._held = None
            return held.payload
        return None

    def answered(self, stamp_ns: int, answer: Answer) -> None:
        self._answered = (stamp_ns, answer)
