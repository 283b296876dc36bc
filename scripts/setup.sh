#!/usr/bin/env bash
# One idempotent setup: venv + pinned dependencies + wheel repair + colcon build.
# Each step is skipped when its inputs are unchanged (stamp files), so a second run takes seconds.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PY="${AIRHOCKEY_PYTHON:-python3.11}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

step() { echo "[setup] $*"; }
fail() { echo "[setup] FAILED at step: $CURRENT_STEP" >&2; exit 1; }
trap fail ERR

hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -d' ' -f1; }

CURRENT_STEP="create venv ($PY)"
if [ ! -x "$VENV/bin/python" ]; then
  step "$CURRENT_STEP"
  command -v "$PY" >/dev/null || { echo "[setup] $PY not found; set AIRHOCKEY_PYTHON" >&2; fail; }
  "$PY" -m venv "$VENV"
fi

CURRENT_STEP="install pinned dependencies (requirements.lock)"
DEPS_HASH="$(hash_of "$ROOT/requirements.lock" "$ROOT/requirements.txt")"
if [ "$(cat "$VENV/.deps-stamp" 2>/dev/null)" != "$DEPS_HASH" ]; then
  step "$CURRENT_STEP"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$ROOT/requirements.lock" 2>&1 \
    | { grep -v "is ignored: it is neither a file nor a directory" || true; }
  test "${PIPESTATUS[0]}" -eq 0
  rm -f "$VENV/.repair-stamp"
  echo "$DEPS_HASH" > "$VENV/.deps-stamp"
fi

CURRENT_STEP="repair CMake export paths of the ROS wheels"
if [ ! -f "$VENV/.repair-stamp" ]; then
  step "$CURRENT_STEP"
  "$VENV/bin/python" "$ROOT/scripts/repair_ros_wheels.py"
  touch "$VENV/.repair-stamp"
fi

CURRENT_STEP="colcon build (ros2_ws)"
# Build inputs by content; installed data files (config/, models/) by name only: the symlink
# install follows edits of existing files, but a new file needs a build to be installed.
BUILD_HASH="$(cd "$ROOT" && {
  find src -name package.xml -o -name CMakeLists.txt -o -name setup.py -o -name setup.cfg \
    -o -name '*.msg' -o -name '*.srv' | sort | xargs cat
  find src -path '*/config/*' -type f -o -path '*/models/*' -type f | sort
} | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$ROOT/ros2_ws/install/.build-stamp" 2>/dev/null)" != "$BUILD_HASH" ]; then
  step "$CURRENT_STEP"
  (
    cd "$ROOT/ros2_ws"
    # shellcheck disable=SC1091
    source "$VENV/bin/activate"
    export CMAKE_PREFIX_PATH="$VENV" AMENT_PREFIX_PATH="$VENV"
    colcon --log-base log build 2>&1 | tail -n 20
    test "${PIPESTATUS[0]}" -eq 0
  )
  echo "$BUILD_HASH" > "$ROOT/ros2_ws/install/.build-stamp"
fi
step "ready (source ros2_ws/env.sh to use the workspace)"
