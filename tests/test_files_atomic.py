"""Atomic writes: the old file (or folder) survives a failed write and no temporary is left."""

from pathlib import Path

import pytest
from airhockey_description.files import (
    atomic_copy_tree,
    atomic_dir,
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
    is_temporary,
    remove_stale_temporaries,
)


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


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def test_when_folder_is_replaced_expect_only_new_files(tmp_path: Path) -> None:
    dest = tmp_path / "policy"
    (dest / "old").mkdir(parents=True)
    (dest / "old" / "agent.pt").write_bytes(b"old weights")
    with atomic_dir(dest) as tmp:
        (tmp / "agent.json").write_text("{}")
    assert _tree(dest) == {"agent.json": b"{}"}
    assert list(tmp_path.iterdir()) == [dest]


def test_when_folder_write_fails_expect_previous_folder_intact_and_no_temporary(
    tmp_path: Path,
) -> None:
    dest = tmp_path / "policy"
    dest.mkdir()
    (dest / "agent.pt").write_bytes(b"old weights")
    with pytest.raises(OSError, match="no space"), atomic_dir(dest) as tmp:
        (tmp / "agent.pt").write_bytes(b"half")
        raise OSError("no space")
    assert _tree(dest) == {"agent.pt": b"old weights"}
    assert list(tmp_path.iterdir()) == [dest]


def test_when_tree_is_copied_over_an_old_one_expect_an_exact_copy(tmp_path: Path) -> None:
    src = tmp_path / "export"
    (src / "sub").mkdir(parents=True)
    (src / "agent.pt").write_bytes(b"w")
    (src / "sub" / "note.txt").write_text("n")
    dest = tmp_path / "pool" / "balanced-0001"
    dest.mkdir(parents=True)
    (dest / "stale.txt").write_text("stale")
    atomic_copy_tree(src, dest)
    assert _tree(dest) == {"agent.pt": b"w", "sub/note.txt": b"n"}
    assert sorted(p.name for p in dest.parent.iterdir()) == ["balanced-0001"]


def test_when_copy_source_is_missing_expect_error_and_destination_untouched(
    tmp_path: Path,
) -> None:
    dest = tmp_path / "ep00000010"
    dest.mkdir()
    (dest / "agent.pt").write_bytes(b"kept")
    with pytest.raises(FileNotFoundError):
        atomic_copy_tree(tmp_path / "missing", dest)
    assert _tree(dest) == {"agent.pt": b"kept"}
    assert list(tmp_path.iterdir()) == [dest]


def test_stale_temporaries_of_killed_writes_are_removed_and_a_folder_moved_aside_put_back(
    tmp_path: Path,
) -> None:
    tag = "0123456789abcdef0123456789abcdef"
    (tmp_path / "learner.pt").write_bytes(b"whole")
    (tmp_path / f".learner.pt.{tag}.tmp").write_bytes(b"half")
    (tmp_path / f".curve.png.{tag}.png").write_bytes(b"half")
    (tmp_path / f".policy.{tag}.tmp").mkdir()  # the new folder, not renamed into place
    old = tmp_path / f".policy.{tag.replace('0', 'f')}.old"  # the previous one, moved aside
    old.mkdir()
    (old / "agent.pt").write_bytes(b"previous")
    (tmp_path / ".hidden.yaml").write_text("a user's file")
    removed = remove_stale_temporaries(tmp_path)
    assert sorted(p.name for p in removed) == sorted(
        [f".learner.pt.{tag}.tmp", f".curve.png.{tag}.png", f".policy.{tag}.tmp"]
    )
    assert (tmp_path / "policy" / "agent.pt").read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".hidden.yaml", "learner.pt", "policy"]
    assert is_temporary(f".replay.npz.{tag}.tmp") and not is_temporary("replay.npz")
