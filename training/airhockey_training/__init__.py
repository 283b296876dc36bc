"""Offline training of the air hockey agents (see training/README.md)."""

import importlib.util

if importlib.util.find_spec("airhockey_description") is None:  # run outside the workspace
    raise SystemExit(
        "airhockey training needs the project's workspace: run `make setup` once, then "
        "`source ros2_ws/env.sh` (it activates .venv and the colcon install) and run again."
    )
