"""CI's Fast DDS shm clean-up removes only file groups that no running process uses."""

import importlib.util
import os
import time

from ros_harness import REPO

_spec = importlib.util.spec_from_file_location("shm", REPO / "scripts" / "clean_fastdds_shm.py")
clean_fastdds_shm = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(clean_fastdds_shm)


def test_when_group_member_open_expect_group_kept_and_unused_groups_removed(tmp_path):
    names = [
        "fastrtps_aaaa",
        "fastrtps_aaaa_el",
        "fastrtps_bbbb",
        "fastrtps_bbbb_el",
        "fastrtps_port7011",
        "fastrtps_port7011_el",
        "sem.fastrtps_port7011_mutex",
        "fastrtps_port7013",
        "sem.fastrtps_port7013_mutex",
        "unrelated_file",
    ]
    for name in names:
        (tmp_path / name).write_text("")
    held = [os.open(tmp_path / n, os.O_RDONLY) for n in ("fastrtps_aaaa_el", "fastrtps_port7013")]
    try:
        removed = {p.name for p in clean_fastdds_shm.clean(tmp_path, min_age_s=0.0)}
    finally:
        for fd in held:
            os.close(fd)
    assert removed == {
        "fastrtps_bbbb",
        "fastrtps_bbbb_el",
        "fastrtps_port7011",
        "fastrtps_port7011_el",
        "sem.fastrtps_port7011_mutex",
    }
    assert {p.name for p in tmp_path.iterdir()} == {
        "fastrtps_aaaa",
        "fastrtps_aaaa_el",
        "fastrtps_port7013",
        "sem.fastrtps_port7013_mutex",
        "unrelated_file",
    }


def test_when_unused_files_are_fresh_expect_kept_as_a_starting_participant_may_own_them(tmp_path):
    for name in ("fastrtps_cccc", "fastrtps_cccc_el"):
        (tmp_path / name).write_text("")
    assert clean_fastdds_shm.clean(tmp_path) == []
    old = time.time() - 3600
    for path in tmp_path.iterdir():
        os.utime(path, (old, old))
    assert len(clean_fastdds_shm.clean(tmp_path)) == 2
