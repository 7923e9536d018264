"""Launch track_node and the example vehicle_node, coupled in lockstep.

    ros2 launch wheelrail_ros coupled.launch.py [coupling:=displacement|wheel]
        [communication_step:=0.001] [duration:=0.5] [output_file:=coupled.csv]
        [vehicle_file:=quarter|bogie|FILE] [TRACK_PARAMETER:=VALUE ...]

The vehicle is the co-simulation master (Gauss-Seidel order). In displacement
coupling it owns the wheel and sends the wheel displacement stamped with the next
simulated time; in wheel coupling the track owns the wheel and the vehicle sends the
load on it (static_load_stamped). The track advances to that time and answers with
the contact force (and, in wheel coupling, the wheel's displacement and velocity).
To couple your own vehicle, start track.launch.py with stepping_mode:=lockstep and
coupling:=displacement and speak the same two topics (see the README).

The track's launch parameters are those of track.launch.py but stepping_mode
(lockstep here) and coupling (the vehicle's): wheel_offsets, speed, speed_min,
speed_max, static_load, green_matrix_file, irregularity_profile, support_defects,
defect_zone; empty (the default) keeps config/track.yaml's value, the node's default.
The bogie: ``vehicle_file:=bogie coupling:=wheel wheel_offsets:="[0.0, 2.5]"``; a
quarter vehicle over a voided sleeper: ``support_defects:='["0.6:voided"]'``.

The launch ends when either node exits (the vehicle when done, on a divergence or
a timeout; the track if it cannot start). ``output_file`` is written by
vehicle_node, relative to the directory ``ros2 launch`` was started in, also when
the launch is stopped with Ctrl-C.
"""

from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription
from wheelrail_ros.ros.launch_arguments import TRACK_ARGUMENTS, description, overrides

ARGUMENTS = {
    "coupling": ("displacement", "displacement (the vehicle owns the wheel) or wheel (the "
                 "track owns it; the vehicle sends the load)"),
    "communication_step": ("0.001", "communication step H, s, a whole number of the track's "
                           "dt (displacement coupling diverges from about 0.002 s)"),
    "duration": ("0.5", "simulated time, s; then vehicle_node exits and the launch ends"),
    "output_file": ("coupled.csv", "CSV of t, contact force, z_u, z_s written by vehicle_node "
                    "(also on Ctrl-C), relative to the directory ros2 launch runs in"),
    "vehicle_file": ("", "vehicle YAML, or a preset: quarter, bogie (wheel coupling, with "
                     "wheel_offsets [0.0, 2.5]); empty: quarter"),
}  # fmt: skip
VEHICLE_PARAMETERS = ("coupling", "communication_step", "duration", "output_file")
# track_node's launch parameters but the two this launch fixes (stepping_mode, coupling).
TRACK_PARAMETERS = tuple(n for n in TRACK_ARGUMENTS if n not in ("stepping_mode", "coupling"))


def _nodes(context, *args, **kwargs):
    """Build both nodes, the track with only the track arguments that were given."""
    track_given = overrides({name: LaunchConfiguration(name).perform(context)
                             for name in TRACK_PARAMETERS})  # fmt: skip
    coupling = LaunchConfiguration("coupling").perform(context)
    track = Node(
        package="wheelrail_ros",
        executable="track_node",
        name="track_node",
        output="screen",
        parameters=[
            PathJoinSubstitution([FindPackageShare("wheelrail_ros"), "config", "track.yaml"]),
            {**track_given, "stepping_mode": "lockstep", "coupling": coupling},
        ],
    )
    vehicle_given = {name: LaunchConfiguration(name) for name in VEHICLE_PARAMETERS}
    vehicle_file = LaunchConfiguration("vehicle_file").perform(context)
    if vehicle_file != "":
        vehicle_given["vehicle_file"] = vehicle_file
    vehicle = Node(
        package="wheelrail_ros",
        executable="vehicle_node",
        name="vehicle_node",
        output="screen",
        parameters=[vehicle_given],
    )
    # Either node exiting ends the launch: the vehicle when done (or failed), the
    # track when it cannot start (the vehicle would otherwise wait for it).
    stops = [
        RegisterEventHandler(OnProcessExit(target_action=node, on_exit=[Shutdown()]))
        for node in (vehicle, track)
    ]
    return [track, vehicle, *stops]


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: track_node (lockstep) and vehicle_node."""
    args = [
        DeclareLaunchArgument(name, default_value=default, description=text)
        for name, (default, text) in ARGUMENTS.items()
    ]
    args += [
        DeclareLaunchArgument(name, default_value="", description=description(name))
        for name in TRACK_PARAMETERS
    ]
    return LaunchDescription([*args, OpaqueFunction(function=_nodes)])
