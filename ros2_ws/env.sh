# Source me: activates the venv, sources the workspace install and confines ROS to loopback.
_AH_WS="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
_AH_ROOT="$(dirname "$_AH_WS")"
# shellcheck disable=SC1091
source "$_AH_ROOT/.venv/bin/activate"
export AMENT_PREFIX_PATH="${VIRTUAL_ENV}${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
if [ -f "$_AH_WS/install/local_setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_AH_WS/install/local_setup.bash"
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
# Quicker discovery of late-started nodes (see the file); a user's own profile file wins.
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$_AH_WS/fastdds_profile.xml}"
export AIRHOCKEY_ROOT="$_AH_ROOT"
# training/ holds the offline-training package (airhockey_training) and its commands; the tools
# in experiments/tools/ import the package from there.
export PYTHONPATH="$_AH_ROOT/training${PYTHONPATH:+:$PYTHONPATH}"
unset _AH_WS _AH_ROOT
