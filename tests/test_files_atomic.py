"""Atomic writes: the old file survives a failed write and no temporary file is left behind."""

from pathlib import Path

import pytest
from airhockey_description.files import atomic_path, atomic_write_bytes, atomic_write_text


def test_when_text_is_written_expect_exact_content_and_only_that_file(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "report.json"
    atomic_write_text(target, '{"score": 1}\n')
    assert target.read_text() == '{"score": 1}\n'
    assert [p.name for p in target.parent.iterdir()] == ["report.json"]


def test_when_bytes_replace_an_old_file_expect_new_content(tmp_path: Path) -> None:
    target = tmp_path / "weights.bin"
    target.write_bytes(b"old")
    atomic_write_bytes(target, b"\x00new\xff")
    assert target.read_bytes() == b"\x00new\xff"
    assert list(tmp_path.iterdir()) == [target]


def test_when_write_fails_midway_expect_previous_file_intact_and_no_temporary(
    tmp_path: Path,
) -> None:
    target = tmp_path / "curve.png"
    target.write_bytes(b"previous")
    with pytest.raises(RuntimeError, match="disk full"), atomic_path(target, suffix=".png") as tmp:
        tmp.write_bytes(b"half a fi")
        raise RuntimeError("disk full")
    assert target.read_bytes() == b"previous"
    assert list(tmp_path.iterdir()) == [target]


def test_when_text_cannot_be_encoded_expect_error_and_previous_file_intact(tmp_path: Path) -> None:
    target = tmp_path / "log.txt"
    target.write_text("previous")
    with pytest.raises(UnicodeEncodeError):
        atomic_write_text(target, "puck \u2192 goal", encoding="ascii")
    assert target.read_text() == "previous"
    assert list(tmp_path.iterdir()) == [target]


def test_when_writer_picks_format_from_name_expect_suffix_on_temporary(tmp_path: Path) -> None:
    target = tmp_path / "video.gif"
    with atomic_path(target, suffix=".gif") as tmp:
        assert tmp.parent == tmp_path
        assert tmp.name.endswith(".gif") and tmp.name.startswith(".video.gif.")
        assert tmp.exists() and tmp.stat().st_size == 0
        tmp.write_bytes(b"GIF89a")
    assert target.read_bytes() == b"GIF89a"
    assert list(tmp_path.iterdir()) == [target]
