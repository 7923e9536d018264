"""Launch one track_node: config/track.yaml, overridden by the launch arguments given.

    ros2 launch wheelrail_ros track.launch.py [stepping_mode:=timer|lockstep]
        [coupling:=wheel|displacement] [wheel_offsets:="[0.0, 2.5]"] [speed:=24.0] [static_load:=100000.0]
        [green_matrix_file:=FILE] [irregularity_profile:=FILE] [namespace:=NS]
        [node_name:=track_node] [params_file:=FILE] [use_sim_time:=false]

`ros2 launch wheelrail_ros track.launch.py --show-args` lists them. A parameter
argument left empty (the default) keeps the value of params_file; any other
parameter goes in params_file (config/track.yaml lists them all, keyed ``/**``
so it applies under any node name and namespace).
"""

import yaml
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription

# Parameters a user sets at launch: name -> description (empty: keep params_file's).
PARAMETER_ARGUMENTS = {
    "stepping_mode": "timer (real time or /clock) or lockstep (driven by stamped requests)",
    "coupling": "wheel (the wheel mass inside the track) or displacement (z_w is an input)",
    "wheel_offsets": "wheels behind the leading one, m, e.g. [0.0, 2.5]: topics per wheel "
    "under wheel_<i>/",
    "speed": "wheel speed V, m/s; must equal the Green matrix's (0: take the file's)",
    "static_load": "static wheel load P0, N (an integer is fine)",
    "green_matrix_file": "Green matrix .npz from `wheelrail precompute` (default: the cache)",
    "irregularity_profile": "CSV of x, z_r (m, z_r positive for a dip) evaluated per sub-step",
}


def _track_node(context, *args, **kwargs):
    """Build the node with only the parameter arguments that were given."""
    overrides = {}
    for name in PARAMETER_ARGUMENTS:
        text = LaunchConfiguration(name).perform(context)
        if text != "":
            # As `-p name:=value` would: 100000 an integer, 24.0 a double, lockstep a string.
            value = yaml.safe_load(text)
            overrides[name] = text if name.endswith(("_file", "_profile")) else value
    use_sim_time = yaml.safe_load(LaunchConfiguration("use_sim_time").perform(context))
    overrides["use_sim_time"] = bool(use_sim_time)
    return [
        Node(
            package="wheelrail_ros",
            executable="track_node",
            name=LaunchConfiguration("node_name"),
            namespace=LaunchConfiguration("namespace"),
            output="screen",
            parameters=[LaunchConfiguration("params_file"), overrides],
        )
    ]


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: one track_node with a parameter file."""
    args = [
        DeclareLaunchArgument(
            "params_file",
            default_value=PathJoinSubstitution(
                [FindPackageShare("wheelrail_ros"), "config", "track.yaml"]
            ),
            description="YAML file with the track_node parameters (keyed /**)",
        ),
        DeclareLaunchArgument(
            "use_sim_time", default_value="false", description="follow /clock (timer mode)"
        ),
        DeclareLaunchArgument(
            "namespace", default_value="", description="namespace of the node and its topics"
        ),
        DeclareLaunchArgument(
            "node_name", default_value="track_node", description="name of the node"
        ),
    ]
    for name, text in PARAMETER_ARGUMENTS.items():
        args.append(
            DeclareLaunchArgument(
                name, default_value="", description=f"{text}; empty: as in params_file"
            )
        )
    return LaunchDescription([*args, OpaqueFunction(function=_track_node)])
