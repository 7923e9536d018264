"""Launch one track_node: config/track.yaml, overridden by the launch arguments given.

    ros2 launch wheelrail_ros track.launch.py [stepping_mode:=timer|lockstep]
        [coupling:=wheel|displacement] [wheel_offsets:="[0.0, 2.5]"] [speed:=24.0]
        [speed_min:=20.0 speed_max:=30.0] [static_load:=100000.0]
        [support_defects:='["0.6:voided"]'] [defect_zone:=9.0]
        [green_matrix_file:=FILE] [irregularity_profile:=FILE] [namespace:=NS]
        [node_name:=track_node] [params_file:=FILE] [use_sim_time:=false]

`ros2 launch wheelrail_ros track.launch.py --show-args` lists them, each with the
description and default of the node's parameter (wheelrail_ros/ros/track_parameters.py,
through wheelrail_ros/ros/launch_arguments.py). A parameter argument left empty (the
default) keeps the value of params_file; any other parameter goes in params_file
(config/track.yaml lists them all with the node's defaults, keyed ``/**`` so it applies
under any node name and namespace). In lockstep mode the node also takes several steps
per message on ``lockstep_batch`` (a topic, nothing to set; docs/ros.md).
"""

import yaml
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription
from wheelrail_ros.ros.launch_arguments import TRACK_ARGUMENTS, description, overrides

# Parameters a user sets at launch: name -> description (empty: keep params_file's).
PARAMETER_ARGUMENTS = {name: description(name) for name in TRACK_ARGUMENTS}


def _track_node(context, *args, **kwargs):
    """Build the node with only the parameter arguments that were given."""
    given = overrides({name: LaunchConfiguration(name).perform(context)
                       for name in PARAMETER_ARGUMENTS})  # fmt: skip
    use_sim_time = yaml.safe_load(LaunchConfiguration("use_sim_time").perform(context))
    given["use_sim_time"] = bool(use_sim_time)
    return [
        Node(
            package="wheelrail_ros",
            executable="track_node",
            name=LaunchConfiguration("node_name"),
            namespace=LaunchConfiguration("namespace"),
            output="screen",
            parameters=[LaunchConfiguration("params_file"), given],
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
        args.append(DeclareLaunchArgument(name, default_value="", description=text))
    return LaunchDescription([*args, OpaqueFunction(function=_track_node)])
