"""The installed track_node with several wheels (wheel_offsets), driven as a bogie master would.

Real processes: the executable found through the ament index, on this run's
ROS_DOMAIN_ID with discovery limited to localhost (./scripts/test.sh sets both; the
fixtures: test/conftest.py).
"""


import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from _ros_helpers import CHEAP, MODEL, NEEDS_AMENT  # noqa: E402
from geometry_msgs.msg import PointStamped, WrenchStamped  # noqa: E402

from wheelrail_ros.model.green_matrix import compute_green_matrix  # noqa: E402
from wheelrail_ros.model.vehicle_green import compute_vehicle_green  # noqa: E402
from wheelrail_ros.model.vehicle_stepper import VehicleStepper  # noqa: E402

pytestmark = NEEDS_AMENT

OFFSETS = (0.0, 2.5)  # 2.5 m is not a whole number of V dt = 2.4 mm: the exact shifted rows


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    directory = tmp_path_factory.mktemp("green")
    green = compute_green_matrix(MODEL.track, CHEAP)
    vehicle = compute_vehicle_green(green, OFFSETS, cache_dir=directory)
    path = directory / "bogie.npz"
    vehicle.save(path)
    green.save(directory / "single.npz")
    return vehicle, path


@pytest.fixture
def bogie(track_node):
    """Start a two-wheel track_node (lockstep, preloaded) with each wheel's answers echoed."""

    def _make(**params):
        node = track_node({"green_matrix_file": params.pop("matrix"), "speed": 0.0, "dt": 0.0,
                           "memory": 0.0, "wheel_offsets": "[0.0, 2.5]",
                           "stepping_mode": "lockstep", "initial_state": "preloaded",
                           "diagnostics_period": 0.2, **params})  # fmt: skip
        node.forces = [node.echo(WrenchStamped, f"wheel_{i}/contact_force") for i in range(2)]
        node.wheels = [node.echo(PointStamped, f"wheel_{i}/wheel_displacement") for i in range(2)]
        return node

    return _make


def _ready(node, topic):
    node.wait_ready(f"wheel_1/{topic}", "wheel_1/contact_force", 60.0)


def test_two_wheels_in_lockstep_equal_the_vehicle_stepper(bogie, vehicle):
    # Wheel coupling, lockstep_trigger both: each wheel sends its position and its load
    # stamped t, the trailing wheel first; a step runs only when all four have arrived.
    green, path = vehicle
    node = bogie(matrix=path, lockstep_trigger="both")
    _ready(node, "static_load_stamped")
    assert node.client.count_subscribers("static_load_stamped") == 0  # no unprefixed topics
    block, n_req, dt = 6, 15, CHEAP.dt
    p0 = MODEL.wheel.static_load
    loads = p0 * (1.0 + 0.05 * np.sin(np.arange(1, n_req + 1)[:, None] * [0.9, 1.7]))
    for k in range(1, n_req + 1):
        t = k * block * dt
        for i in (1, 0):
            load = node.load(t, loads[k - 1, i])
            node.publish(WrenchStamped, f"wheel_{i}/static_load_stamped", load)
            node.wait_for(lambda: False, 0.01)  # the load is there first: not a step yet
            node.publish(PointStamped, f"wheel_{i}/wheel_position",
                         node.point(t, 24.0 * t - OFFSETS[i]))
    assert node.wait_for(lambda: min(map(len, node.forces)) >= n_req
                         and min(map(len, node.wheels)) >= n_req), node.output()

    batch = VehicleStepper(green, MODEL.wheel, MODEL.contact, initial="preloaded")
    path_p0 = np.vstack([[p0, p0], loads])
    per_step = np.concatenate([a + (b - a) * (np.arange(1, block + 1) / block)[:, None]
                               for a, b in zip(path_p0[:-1], path_p0[1:], strict=True)])
    out = batch.advance(static_load=per_step)
    for i in range(2):
        got = np.array([m.wrench.force.z for m in node.forces[i][:n_req]])
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in node.forces[i]]
        np.testing.assert_allclose(stamps[:n_req], np.arange(1, n_req + 1) * block * dt,
                                   atol=1e-9)
        np.testing.assert_allclose(got, out["force"][block - 1 :: block, i], rtol=1e-9)
        wheel = np.array([m.point.z for m in node.wheels[i][:n_req]])
        np.testing.assert_allclose(wheel, -out["wheel_displacement"][block - 1 :: block, i],
                                   rtol=1e-9)
        x = np.array([m.point.x for m in node.wheels[i][:n_req]])
        np.testing.assert_allclose(x, out["position"][block - 1 :: block, i], atol=1e-9)
    # The loads differ per wheel, and so do the forces: the wheels are told apart.
    assert np.ptp(out["force"][:, 0] - out["force"][:, 1]) > 100.0
    assert node.wait_for(lambda: node.diagnostic("wheel_1/contact_force_n") is not None)
    assert node.diagnostic("incomplete_steps") == "0"


def test_a_missing_wheel_drops_its_step(bogie, vehicle):
    # Displacement coupling. Step 1: only wheel 0 sends; step 2 comes complete first, so
    # step 1 can never complete: dropped, named, counted; step 2 is answered (advanced
    # from t = 0). Step 3: only wheel 1 sends; it waits lockstep_timeout, then is dropped.
    green, path = vehicle
    node = bogie(matrix=path, coupling="displacement", lockstep_timeout=0.5)
    _ready(node, "wheel_displacement")
    batch = VehicleStepper(green, MODEL.wheel, MODEL.contact, coupling="displacement",
                           initial="preloaded")
    z0 = batch.wheel_displacement
    dt = CHEAP.dt
    node.publish(PointStamped, "wheel_0/wheel_displacement", node.point(10 * dt, 0.0, -z0[0]))
    node.wait_for(lambda: False, 0.3)
    assert not node.forces[0]  # incomplete: no answer
    target = z0 + [3e-6, -2e-6]
    for i in (0, 1):
        node.publish(PointStamped, f"wheel_{i}/wheel_displacement",
                     node.point(20 * dt, 0.0, -target[i]))
    assert node.wait_for(lambda: len(node.forces[0]) >= 1 and len(node.forces[1]) >= 1)
    ramp = z0 + (target - z0) * (np.arange(1, 21) / 20)[:, None]
    out = batch.advance(wheel_displacement=ramp)
    for i in (0, 1):
        stamp = node.forces[i][0].header.stamp
        assert stamp.sec + 1e-9 * stamp.nanosec == pytest.approx(20 * dt, abs=1e-12)
        assert node.forces[i][0].wrench.force.z == pytest.approx(out["force"][-1, i], rel=1e-9)
    text = node.output()
    assert "step to t = 0.001 s dropped, no message from wheel_1: the step to t = 0.002 s" \
        " came first" in text, text
    node.publish(PointStamped, "wheel_1/wheel_displacement", node.point(30 * dt, 0.0, -target[1]))
    assert node.wait_for(lambda: "waited more than lockstep_timeout = 0.5 s" in node.output(),
                         30.0), node.output()
    assert "no message from wheel_0" in node.output()
    assert node.wait_for(lambda: node.diagnostic("incomplete_steps") == "2", 10.0)
    assert len(node.forces[1]) == 1  # neither dropped step was answered


@pytest.mark.parametrize(
    "value, needle",
    [
        ("[0.0, -2.5]", "offsets must increase strictly"),
        ("[2.5, 0.0]", "the first offset must be 0.0"),
        ("[0.0, 2.5, 2.5]", "offsets must increase strictly"),
        ("[.nan, 1.0]", "must be a finite number"),
        ("[0, 2.5]", "mixes integers and doubles"),
        ("2.5", "it must be a list of offsets"),
        ("[]", "at least one offset"),
        ("[" + ", ".join(f"{a:.1f}" for a in range(17)) + "]", "at most 16 wheels"),
    ],
)
def test_hostile_wheel_offsets_are_one_line_and_exit_1(run_track_node, vehicle, value, needle):
    _, path = vehicle
    proc = run_track_node({"green_matrix_file": path, "wheel_offsets": value})
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("track_node: error: parameter wheel_offsets = "), proc.stderr
    assert needle in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout


def test_a_single_wheel_matrix_file_is_refused_for_two_wheels(run_track_node, vehicle):
    _, path = vehicle
    proc = run_track_node({"green_matrix_file": path.parent / "single.npz",
                           "wheel_offsets": "[0.0, 2.5]"})  # fmt: skip
    assert proc.returncode == 1 and "wheelrail precompute --wheels 0,2.5" in proc.stderr, \
        proc.stderr
    assert proc.stderr.count("\n") == 1


def test_a_lockstep_batch_carries_many_steps_in_one_message(bogie, vehicle):
    # Displacement coupling: 40 rows (t_k, z_0, z_1) in one std_msgs/Float64MultiArray;
    # one answer with every row's forces, equal to 40 single requests (the batch stepper).
    from std_msgs.msg import Float64MultiArray

    green, path = vehicle
    node = bogie(matrix=path, coupling="displacement")
    _ready(node, "wheel_displacement")
    answers = node.echo(Float64MultiArray, "contact_force_batch")
    assert node.wait_for(lambda: node.client.count_subscribers("lockstep_batch") > 0)
    node.wait_for(lambda: False, 0.5)
    batch = VehicleStepper(green, MODEL.wheel, MODEL.contact, coupling="displacement",
                           initial="preloaded")
    z0 = batch.wheel_displacement
    block, n_rows, dt = 3, 40, CHEAP.dt
    t = np.arange(1, n_rows + 1) * block * dt
    z = z0 + 10e-6 * np.sin(np.arange(1, n_rows + 1)[:, None] * [0.5, 0.8])
    node.publish(Float64MultiArray, "lockstep_batch",
                 Float64MultiArray(data=list(np.c_[t, -z].ravel())))  # z up
    bad = np.c_[t[::-1] + 1.0, -z].ravel()  # times that go down: refused, counted
    node.publish(Float64MultiArray, "lockstep_batch", Float64MultiArray(data=list(bad)))
    assert node.wait_for(lambda: answers and node.diagnostic("rejected_inputs") == "1"), \
        node.output()
    rows = np.array(answers[0].data).reshape(n_rows, 7)
    path_z = np.vstack([z0, z])
    ramp = (np.arange(1, block + 1) / block)[:, None]
    per_step = np.concatenate([a + (b - a) * ramp for a, b in zip(path_z[:-1], path_z[1:],
                                                                   strict=True)])  # fmt: skip
    out = batch.advance(wheel_displacement=per_step)
    np.testing.assert_allclose(rows[:, 0], t, atol=1e-12)
    for i in range(2):
        np.testing.assert_allclose(rows[:, 1 + 3 * i], out["force"][block - 1 :: block, i],
                                   rtol=1e-9)
        np.testing.assert_allclose(rows[:, 2 + 3 * i],
                                   -out["rail_displacement"][block - 1 :: block, i], rtol=1e-9)
        np.testing.assert_allclose(rows[:, 3 + 3 * i], -z[:, i], rtol=1e-12)
    # The per-wheel topics give the state at the last row only.
    assert [len(f) for f in node.forces] == [1, 1]
    assert "times must increase" in node.output()
