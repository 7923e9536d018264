"""Launch track_node and the example vehicle_node, coupled in lockstep.

    ros2 launch wheelrail_ros coupled.launch.py [coupling:=displacement|wheel]
        [communication_step:=0.001] [duration:=0.5]

The vehicle is the co-simulation master (Gauss-Seidel order). In displacement
coupling it owns the wheel and sends the wheel displacement stamped with the next
simulated time; in wheel coupling the track owns the wheel and the vehicle sends the
load on it (static_load_stamped). The track advances to that time and answers with
the contact force (and, in wheel coupling, the wheel's displacement and velocity).
To couple your own vehicle, start track.launch.py with stepping_mode:=lockstep and
coupling:=displacement and speak the same two topics (see the README).
"""

from launch.actions import DeclareLaunchArgument, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: track_node (lockstep) and vehicle_node."""
    args = [
        DeclareLaunchArgument("coupling", default_value="displacement"),
        DeclareLaunchArgument("communication_step", default_value="0.001"),
        DeclareLaunchArgument("duration", default_value="0.5"),
        DeclareLaunchArgument("output_file", default_value="coupled.csv"),
    ]
    track = Node(
        package="wheelrail_ros",
        executable="track_node",
        name="track_node",
        output="screen",
        parameters=[
            PathJoinSubstitution([FindPackageShare("wheelrail_ros"), "config", "track.yaml"]),
            {"stepping_mode": "lockstep", "coupling": LaunchConfiguration("coupling")},
        ],
    )
    vehicle = Node(
        package="wheelrail_ros",
        executable="vehicle_node",
        name="vehicle_node",
        output="screen",
        parameters=[
            {
                "coupling": LaunchConfiguration("coupling"),
                "communication_step": LaunchConfiguration("communication_step"),
                "duration": LaunchConfiguration("duration"),
                "output_file": LaunchConfiguration("output_file"),
            }
        ],
    )
    # The vehicle is the master: when it is done, the launch ends.
    stop = RegisterEventHandler(OnProcessExit(target_action=vehicle, on_exit=[Shutdown()]))
    return LaunchDescription([*args, track, vehicle, stop])
