# Sourced by the project scripts: runs scripts/setup, then puts the venv and the
# built workspace on the environment (what `source install/setup.bash` does on a
# full ROS install).
_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$_root/scripts/setup" || exit 1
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
