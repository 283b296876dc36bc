"""CI's Fast DDS shm clean-up removes only file groups that no running process uses."""

import importlib.util
import os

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
        removed = {p.name for p in clean_fastdds_shm.clean(tmp_path)}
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
