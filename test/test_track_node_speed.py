"""The installed track_node at a varying speed: the stamped wheel_position drives the contact point.

Real processes (the executable through the ament index, this run's ROS_DOMAIN_ID,
localhost discovery; the fixtures: test/conftest.py); the node's matrices come from a
per-module cache directory.
"""

import os

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from _ros_helpers import CHEAP, MODEL, NEEDS_AMENT  # noqa: E402
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped  # noqa: E402

from wheelrail_ros.model.green_matrix import compute_green_matrix  # noqa: E402
from wheelrail_ros.model.vehicle_stepper import VehicleStepper  # noqa: E402

pytestmark = NEEDS_AMENT

RANGE = (20.0, 26.0)


@pytest.fixture(scope="module")
def cheap(tmp_path_factory):
    """The cheap matrix file and its speed rows, in a cache the node shares."""
    from wheelrail_ros.model.speed_simulation import speed_rows

    root = tmp_path_factory.mktemp("speed")
    matrix = root / "cheap.npz"
    compute_green_matrix(MODEL.track, CHEAP).save(matrix)
    cache = root / "cache"
    rows = speed_rows(MODEL.track, CHEAP, offsets=(0.0,), speed_range=RANGE, cache_dir=cache)
    return matrix, cache, rows


def _start(track_node, cheap, **params):
    matrix, cache, _ = cheap
    return track_node({"green_matrix_file": matrix, "speed": 24.0, "dt": 0.0, "memory": 0.0,
                       "speed_min": RANGE[0], "speed_max": RANGE[1],
                       "initial_state": "preloaded", "diagnostics_period": 0.2, **params},
                      env={**os.environ, "WHEELRAIL_CACHE_DIR": str(cache)})  # fmt: skip


def test_braking_wheel_drives_the_contact_point_and_equals_the_batch_stepper(cheap, track_node):
    rows = cheap[2]
    node = _start(track_node, cheap, stepping_mode="lockstep")
    forces = node.echo(WrenchStamped, "contact_force")
    rails = node.echo(PointStamped, "rail_displacement")
    velocities = node.echo(TwistStamped, "wheel_velocity")

    def send(t, x):
        node.publish(PointStamped, "wheel_position", node.point(t, x))

    node.wait_ready()
    # Braking at 40 m/s^2 from 24 m/s, 5 steps per request: the speed the node sees is
    # that of each request interval, (x_k - x_k-1) / (5 dt).
    dt, block, n_req = CHEAP.dt, 5, 30
    t = np.arange(1, n_req + 1) * block * dt
    x = 24.0 * t - 0.5 * 40.0 * t**2
    for tk, xk in zip(t, x, strict=True):
        send(tk, xk)
    assert node.wait_for(lambda: len(forces) >= n_req and len(rails) >= n_req
                         and len(velocities) >= n_req, 90.0), node.output()  # fmt: skip
    batch = VehicleStepper(rows, MODEL.wheel, MODEL.contact, initial="preloaded", speed=24.0)
    path = np.concatenate([[0.0], x])
    per_step = np.concatenate([a + (b - a) * np.arange(1, block + 1) / block
                               for a, b in zip(path[:-1], path[1:], strict=True)])  # fmt: skip
    out = batch.advance(len(per_step), position=per_step)
    got = np.array([m.wrench.force.z for m in forces[:n_req]])
    np.testing.assert_allclose([node.seconds(m.header.stamp) for m in forces[:n_req]], t,
                               atol=1e-9)  # fmt: skip
    np.testing.assert_allclose(got, out["force"][block - 1 :: block, 0], rtol=1e-9)
    np.testing.assert_allclose([m.point.x for m in rails[:n_req]], x, atol=1e-9)
    v = [m.twist.linear.x for m in velocities[:n_req]]
    np.testing.assert_allclose(v, np.diff(path) / (block * dt), rtol=1e-9)
    assert v[-1] == pytest.approx(24.0 - 40.0 * (t[-1] - 0.5 * block * dt))  # it braked

    # A request needing 30 m/s is refused and counted; the next valid one is answered.
    send(t[-1] + block * dt, x[-1] + 30.0 * block * dt)
    send(t[-1] + block * dt, x[-1] + 22.0 * block * dt)
    assert node.wait_for(lambda: len(forces) >= n_req + 1, 90.0), node.output()
    assert node.seconds(forces[-1].header.stamp) == pytest.approx(t[-1] + block * dt)
    assert node.wait_for(lambda: node.diagnostic("speed_out_of_range") == "1", 10.0)
    text = node.output()
    assert "needs 30 m/s" in text and "outside speed_min, speed_max = [20, 26]" in text, text


def test_timer_mode_steps_at_the_speed_of_the_stamped_positions(cheap, track_node):
    # Two positions 1 s apart give 21 m/s: every tick then moves the contact point by
    # 21 m/s x 10 steps x 0.1 ms; a third position giving 40 m/s is refused and counted.
    node = _start(track_node, cheap, stepping_mode="timer", tick_rate=20.0, steps_per_tick=10)
    rails = node.echo(PointStamped, "rail_displacement")
    assert node.wait_for(lambda: node.client.count_subscribers("wheel_position") > 0 and rails,
                         90.0), node.output()  # fmt: skip
    for t, x in ((1.0, 5.0), (2.0, 26.0), (3.0, 66.0)):
        node.publish(PointStamped, "wheel_position", node.point(t, x))
    assert node.wait_for(lambda: node.diagnostic("speed_m_per_s") == "21", 30.0)
    first = len(rails)
    assert node.wait_for(lambda: len(rails) >= first + 3, 30.0)
    step = np.diff([m.point.x for m in rails[first:]])
    np.testing.assert_allclose(step, 21.0 * 10 * CHEAP.dt, rtol=1e-9)
    assert node.wait_for(lambda: node.diagnostic("speed_out_of_range") == "1", 10.0)


def test_two_wheels_at_a_varying_speed_take_their_positions_and_loads(cheap, track_node):
    # A bogie master sends each wheel's position and load (lockstep_trigger both): the
    # wheels' positions must agree (a_1 = 2.5 m behind); a step where they do not is refused.
    from wheelrail_ros.model.speed_simulation import speed_rows

    matrix, cache, _ = cheap
    rows = speed_rows(MODEL.track, CHEAP, offsets=(0.0, 2.5), speed_range=RANGE,
                      cache_dir=cache)
    node = _start(track_node, cheap, stepping_mode="lockstep", coupling="wheel",
                  lockstep_trigger="both", wheel_offsets="[0.0, 2.5]")  # fmt: skip
    forces = [node.echo(WrenchStamped, f"wheel_{i}/contact_force") for i in range(2)]

    def send(t, x_lead, loads, shift=0.0):
        for i, a in enumerate((0.0, 2.5)):
            x = x_lead - a + (shift if i == 1 else 0.0)
            node.publish(PointStamped, f"wheel_{i}/wheel_position", node.point(t, x))
            node.publish(WrenchStamped, f"wheel_{i}/static_load_stamped", node.load(t, loads[i]))

    node.wait_ready("wheel_1/static_load_stamped", "wheel_1/contact_force")
    dt, block, n_req = CHEAP.dt, 4, 12
    t = np.arange(1, n_req + 1) * block * dt
    x = 24.0 * t + 0.5 * 60.0 * t**2  # accelerating
    loads = 1e5 * (1.0 + 0.03 * np.sin(np.arange(1, n_req + 1)[:, None] * [1.1, 0.4]))
    for k in range(n_req):
        send(t[k], x[k], loads[k])
    assert node.wait_for(lambda: min(map(len, forces)) >= n_req, 90.0), node.output()
    batch = VehicleStepper(rows, MODEL.wheel, MODEL.contact, initial="preloaded", speed=24.0)
    path = np.concatenate([[0.0], x])
    lpath = np.vstack([[1e5, 1e5], loads])
    ramp = (np.arange(1, block + 1) / block)[:, None]
    xs = np.concatenate([a + (b - a) * ramp[:, 0] for a, b in zip(path[:-1], path[1:],
                                                                   strict=True)])  # fmt: skip
    p0 = np.concatenate([a + (b - a) * ramp for a, b in zip(lpath[:-1], lpath[1:],
                                                             strict=True)])  # fmt: skip
    out = batch.advance(len(xs), position=xs, static_load=p0)
    for i in range(2):
        got = [m.wrench.force.z for m in forces[i][:n_req]]
        np.testing.assert_allclose(got, out["force"][block - 1 :: block, i], rtol=1e-9)
    send(t[-1] + block * dt, x[-1] + 25.0 * block * dt, loads[-1], shift=0.01)
    assert node.wait_for(lambda: node.diagnostic("speed_mismatch") == "1", 10.0)
    assert len(forces[0]) == n_req


@pytest.mark.parametrize(
    "params, needle",
    [
        ({"speed_min": 26.0, "speed_max": 20.0}, "needs 0 < speed_min < speed_max"),
        ({"speed_min": 20.0, "speed_max": 26.0, "speed": 30.0}, "is outside speed_min"),
        ({"speed_min": 20.0, "speed_max": 26.0, "coupling": "displacement"},
         "needs coupling wheel"),
    ],
)
def test_bad_speed_ranges_are_one_line_and_exit_1(run_track_node, params, needle):
    proc = run_track_node(params)
    assert proc.returncode == 1, proc.stderr
    assert needle in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
