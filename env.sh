# Source this file (bash or zsh) for a shell that runs the nodes and tools by hand:
#     source env.sh
# Embedded mode (default): activates the venv made by `make setup` (ROS 2 Jazzy from wheels)
# and puts the `ros2` shim (run, param, bag record/info, topic list/info/echo/hz/pub) on PATH.
# System ROS mode: with /opt/ros/jazzy sourced first (ROS_DISTRO=jazzy), only the venv's
# non-ROS packages and this workspace's overlay are added; the real `ros2` CLI is used.

if [ -n "${BASH_SOURCE:-}" ]; then _saip_here="${BASH_SOURCE[0]}"; else _saip_here="${(%):-%x}"; fi
SAIP_ROOT="$(cd "$(dirname "$_saip_here")" && pwd)"
export SAIP_ROOT
_saip_venv="${VENV:-$SAIP_ROOT/.venv}"

if [ ! -x "$_saip_venv/bin/python" ] || [ ! -f "$SAIP_ROOT/install/local_setup.sh" ]; then
    echo "env.sh: run 'make setup' first (no venv at $_saip_venv or no install/)" >&2
    unset _saip_here _saip_venv
    return 1 2>/dev/null || exit 1
fi

export VIRTUAL_ENV="$_saip_venv"
# DDS discovery stays on this host unless the caller opened it (README "Running the nodes").
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# The workspace's Fast DDS profile (config/fastdds.xml: a shared-memory transport sized for a
# stalled reader) unless the caller named one.
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$SAIP_ROOT/config/fastdds.xml}"
export PATH="$_saip_venv/bin:$PATH"
if [ "${ROS_DISTRO:-}" != "jazzy" ]; then
    # The venv is the ROS prefix (like /opt/ros/jazzy) and Fast DDS its middleware.
    export AMENT_PREFIX_PATH="$_saip_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
    export PATH="$SAIP_ROOT/tools/bin:$PATH"
fi
# shellcheck disable=SC1091
. "$SAIP_ROOT/install/local_setup.sh"
export PYTHONPATH="$SAIP_ROOT${PYTHONPATH:+:$PYTHONPATH}"
unset _saip_here _saip_venv
