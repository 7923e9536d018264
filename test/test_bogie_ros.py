"""The bogie example over ROS 2: vehicle_node (vehicle_file: bogie) drives a 2-wheel track_node.

Both installed executables, found through the ament index, as separate processes on this
run's ROS_DOMAIN_ID (localhost discovery); wheel coupling, Gauss-Seidel, in lockstep.
"""

import subprocess

import numpy as np
import pytest

pytest.importorskip("rclpy")

from _ros_helpers import CHEAP, MODEL, NEEDS_AMENT  # noqa: E402

from wheelrail_ros.model.bogie import load_bogie  # noqa: E402
from wheelrail_ros.model.bogie_coupling import cosimulate_bogie, monolithic_bogie  # noqa: E402
from wheelrail_ros.model.excitation import Indentation, Profile  # noqa: E402
from wheelrail_ros.model.green_matrix import compute_green_matrix  # noqa: E402
from wheelrail_ros.model.vehicle_green import compute_vehicle_green  # noqa: E402

pytestmark = NEEDS_AMENT

FLAT = Indentation(depth=0.35e-3, length=0.06, centre=0.5)  # under the leading wheel
DURATION = 0.04


def test_bogie_over_ros_reproduces_the_in_process_cosimulation(ros_executable, tmp_path):
    bogie = load_bogie()
    green = compute_green_matrix(MODEL.track, CHEAP)
    vehicle = compute_vehicle_green(green, bogie.offsets, cache_dir=tmp_path)
    matrix = tmp_path / "bogie.npz"
    vehicle.save(matrix)
    xs = np.linspace(-3.0, 2.0, 50001)
    profile_file = tmp_path / "flat.csv"
    np.savetxt(profile_file, np.c_[xs, FLAT(xs)], delimiter=",")
    out = tmp_path / "bogie.csv"
    track = subprocess.Popen(
        [str(ros_executable("track_node")), "--ros-args", "-p", f"green_matrix_file:={matrix}",
         "-p", "speed:=0.0", "-p", "dt:=0.0", "-p", "memory:=0.0",
         "-p", f"wheel_offsets:=[0.0, {bogie.wheelbase!r}]", "-p", "stepping_mode:=lockstep",
         "-p", "coupling:=wheel", "-p", "initial_state:=preloaded",
         "-p", f"irregularity_profile:={profile_file}"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        master = subprocess.run(
            [str(ros_executable("vehicle_node")), "--ros-args", "-p", "vehicle_file:=bogie",
             "-p", "coupling:=wheel", "-p", f"communication_step:={CHEAP.dt}",
             "-p", f"duration:={DURATION}", "-p", f"output_file:={out}"],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
    finally:
        track.terminate()
        track_log = track.communicate(timeout=30)[0]
    assert master.returncode == 0, master.stderr + track_log
    assert track.returncode == 0, track_log
    got = np.loadtxt(out, delimiter=",")  # t, P_0, P_1, z_u0, z_u1, z_b, theta

    # The same exchange in one process (H = dt: the track's load ramp is the load held).
    flat = Profile(tuple(xs), tuple(FLAT(xs)))
    ref = cosimulate_bogie(vehicle, bogie, DURATION, CHEAP.dt, coupling="wheel",
                           order="gauss-seidel", excitation=flat, contact=MODEL.contact)
    assert got.shape[0] == ref.time.size
    np.testing.assert_allclose(got[:, 0], ref.time, atol=1e-12)
    np.testing.assert_allclose(got[:, 1:3], ref.force, rtol=1e-9)
    assert got[:, 1].max() > 1.2e5 > got[:, 2].max()  # the flat hits the leading wheel
    # At H = dt the Gauss-Seidel wheel coupling is the monolithic run (the frame lagged by
    # dt): the two processes give the reference solution itself.
    mono = monolithic_bogie(vehicle, bogie, DURATION, excitation=flat, contact=MODEL.contact)
    error = np.max(np.abs(got[:, 1:3] - mono.force[: got.shape[0]])) / bogie.static_load
    assert error < 1e-8, error
