"""Launch track_node with the defaults of config/track.yaml.

ros2 launch wheelrail_ros track.launch.py [params_file:=FILE] [use_sim_time:=true]
"""

from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: one track_node with a parameter file."""
    params_file = DeclareLaunchArgument(
        "params_file",
        default_value=PathJoinSubstitution(
            [FindPackageShare("wheelrail_ros"), "config", "track.yaml"]
        ),
        description="YAML file with the track_node parameters",
    )
    use_sim_time = DeclareLaunchArgument(
        "use_sim_time", default_value="false", description="follow /clock"
    )
    node = Node(
        package="wheelrail_ros",
        executable="track_node",
        name="track_node",
        output="screen",
        parameters=[
            LaunchConfiguration("params_file"),
            {"use_sim_time": LaunchConfiguration("use_sim_time")},
        ],
    )
    return LaunchDescription([params_file, use_sim_time, node])
