#!/usr/bin/env bash
# Install the package into .venv and run the main job: the receptance of the
# built-in default track (the paper's UIC60). Extra arguments go to the CLI.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)

. scripts/_venv.sh

venv_install .

# The main job: the track node on the built-in default (the paper's UIC60 track at
# 24 m/s, dt = 25 us, T = 0.1 s; the Green matrix is computed into the cache on first
# use, ~15 s), started as `ros2 run wheelrail_ros track_node` would: the executable
# under lib/wheelrail_ros/, found through the ament index. Extra arguments go to the
# node, e.g. ./scripts/run.sh --ros-args -p stepping_mode:=lockstep
export AMENT_PREFIX_PATH="$ROOT/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
prefix=$(.venv/bin/python -c 'from ament_index_python.packages import get_package_prefix as p; print(p("wheelrail_ros"))')
share="$prefix/share/wheelrail_ros"
if [ "$#" -eq 0 ]; then
    set -- --ros-args --params-file "$share/config/track.yaml"
fi
exec "$prefix/lib/wheelrail_ros/track_node" "$@"
