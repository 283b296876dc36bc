#!/usr/bin/env python3
"""Launcher CLI, e.g. `python scripts/airhockey_launch.py match`; logic in airhockey_bringup."""

import sys

from airhockey_bringup.launcher import main

if __name__ == "__main__":
    sys.exit(main())
