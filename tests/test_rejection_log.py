"""The nodes' rate-limited log of rejected input (airhockey_description.rejections)."""

from __future__ import annotations

from airhockey_description.rejections import RejectionLog, first_words


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _log() -> tuple[RejectionLog, list[str], _Clock]:
    lines: list[str] = []
    clock = _Clock()
    return RejectionLog(lines.append, period=1.0, clock=clock), lines, clock


def test_when_one_kind_floods_expect_one_line_a_period_with_every_rejection_counted() -> None:
    log, lines, clock = _log()
    for i in range(100):  # 2 s at the 20 ms cycle
        clock.now = i * 0.02
        log.reject("bad frame", f"rejected input: bad frame {i}")
    assert log.count == 100
    assert lines == [
        "rejected input: bad frame 0 (1 so far)",
        "rejected input: bad frame 50 (51 so far)",
    ]


def test_when_a_new_kind_arrives_within_the_period_expect_it_logged_at_once() -> None:
    log, lines, clock = _log()
    assert log.reject(("left", 2), "first")
    clock.now = 0.1
    assert log.reject(("left", 3), "second")
    assert not log.reject(("left", 2), "first again")  # logged: False, as it was not
    assert lines == ["first (1 so far)", "second (2 so far)"]
    assert log.count == 3


def test_when_a_reason_carries_values_expect_its_first_words_as_the_kind() -> None:
    assert first_words("joint state is not finite: q=[nan]", 3) == "joint state is"
    assert first_words("short", 3) == "short"
