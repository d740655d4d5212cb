# Sourced by the project scripts: runs scripts/setup, then puts the venv and the
# built workspace on the environment (what `source install/setup.bash` does on a
# full ROS install).
_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$_root/scripts/setup" || exit 1
# The project's `ros2` (scripts/ros2_shim) only where no ros2 CLI is found: a real
# one, already on PATH (or put there later by a ROS setup.bash), is never shadowed.
if ! command -v ros2 > /dev/null 2>&1; then
  export PATH="$_root/scripts/ros2_shim:$PATH"
fi
export VIRTUAL_ENV="$_root/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV"
# setup.bash reads unset variables; it is not ours to fix.
set +u
# shellcheck disable=SC1091
source "$_root/ros2_ws/install/setup.bash"
export MPLBACKEND=Agg
PROJECT_ROOT="$_root"
unset _root
