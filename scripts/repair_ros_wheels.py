"""Repair the CMake files exported by the ROS 2 Jazzy PyPI wheels.

The wheels were built under /opt/python/cp311-cp311, and their exported CMake files name that
interpreter's include and site-packages directories; CMake then refuses to generate ("includes
non-existent path"). We rewrite those prefixes to this interpreter's paths, whatever they are.
Idempotent: a repaired file no longer contains the builder's prefix.
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

# Any manylinux builder interpreter path, e.g. /opt/python/cp311-cp311.
BUILDER = re.compile(r"/opt/python/cp3\d+-cp3\d+t?")


def repair(prefix: Path) -> int:
    include = sysconfig.get_paths()["include"]
    purelib = sysconfig.get_paths()["purelib"]
    changed = 0
    for path in prefix.glob("share/*/cmake/*.cmake"):
        text = path.read_text()
        if not BUILDER.search(text):
            continue
        text = re.sub(BUILDER.pattern + r"/include/python3\.\d+", include, text)
        text = re.sub(BUILDER.pattern + r"/lib/python3\.\d+/site-packages", purelib, text)
        if BUILDER.search(text):
            raise SystemExit(f"unrecognised builder path left in {path}")
        tmp = path.with_suffix(".cmake.tmp")
        tmp.write_text(text)
        tmp.replace(path)
        changed += 1
    return changed


if __name__ == "__main__":
    n = repair(Path(sys.prefix))
    print(f"[setup] repaired {n} CMake export file(s) under {sys.prefix}/share")
