"""The installed track_node, started as `ros2 run` would, talked to over ROS 2.

Each test starts the executable found through the ament index
(<prefix>/lib/wheelrail_ros/track_node) as a separate process, on the
ROS_DOMAIN_ID that ./scripts/test.sh gave this run, with discovery limited to
localhost (the fixtures: test/conftest.py).
"""

import math
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from _ros_helpers import CHEAP, MODEL, NEEDS_AMENT  # noqa: E402
from geometry_msgs.msg import PointStamped, WrenchStamped  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from wheelrail_ros.model.excitation import Indentation, Profile  # noqa: E402
from wheelrail_ros.model.green_matrix import (  # noqa: E402
    compute_green_matrix,
    load_green_matrix,
)
from wheelrail_ros.model.stepper import Stepper  # noqa: E402
from wheelrail_ros.ros.track_node import PARAMETERS  # noqa: E402

pytestmark = NEEDS_AMENT



@pytest.fixture(scope="module")
def matrix_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("green") / "cheap.npz"
    compute_green_matrix(MODEL.track, CHEAP).save(path)
    return path


@pytest.fixture
def start(track_node):
    """Start track_node with its three state topics echoed: forces, rails, wheels."""

    def _start(extra=(), new_session=False, **params):
        node = track_node(params, extra=tuple(extra), new_session=new_session)
        node.forces = node.echo(WrenchStamped, "contact_force")
        node.rails = node.echo(PointStamped, "rail_displacement")
        node.wheels = node.echo(PointStamped, "wheel_displacement")
        return node

    return _start


def _base(matrix_file, **extra):
    params = {"green_matrix_file": str(matrix_file), "speed": 0.0, "dt": 0.0, "memory": 0.0}
    params.update(extra)
    return params


def _request(node, t, x, topic="wheel_position", z=0.0):
    node.publish(PointStamped, topic, node.point(t, x, z))


def test_lockstep_forces_equal_the_batch_stepper(start, matrix_file, tmp_path):
    # A wheel flat given as a profile, evaluated per sub-step, and a constant roughness.
    flat = Indentation(depth=0.35e-3, length=0.06, centre=0.3)
    xs = np.linspace(-1.0, 5.0, 6001)
    profile = tmp_path / "flat.csv"
    np.savetxt(profile, np.c_[xs, flat(xs)], delimiter=",", header="x_m,z_r_m")
    node = start(**_base(matrix_file, stepping_mode="lockstep", initial_state="preloaded",
                         irregularity_profile=str(profile)))
    node.wait_ready()
    node.publisher(Float64, "roughness").publish(Float64(data=-2e-6))  # z up: a 2 um dip
    node.wait_for(lambda: False, 0.5)
    dt, block, n_requests = CHEAP.dt, 7, 30
    for k in range(1, n_requests + 1):
        t = k * block * dt
        _request(node, t, 24.0 * t)
    assert node.wait_for(lambda: min(len(node.forces), len(node.rails), len(node.wheels))
                         >= n_requests, 30.0), node.output()

    green = load_green_matrix(matrix_file)
    batch = Stepper(green, MODEL.wheel, MODEL.contact, initial="preloaded")
    x = batch.positions(n_requests * block)
    out = batch.advance(roughness=2e-6 + Profile(tuple(xs), tuple(flat(xs)))(x))
    expected = out["force"][block - 1 :: block]
    got = np.array([m.wrench.force.z for m in node.forces[:n_requests]])
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                       for m in node.forces[:n_requests]])
    np.testing.assert_allclose(stamps, np.arange(1, n_requests + 1) * block * dt, atol=1e-9)
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    assert out["force"].max() > 1.2e5 and got.max() > 1.05e5  # the impact is in the run
    rail = np.array([m.point.z for m in node.rails[:n_requests]])
    np.testing.assert_allclose(rail, -out["rail_displacement"][block - 1 :: block], rtol=1e-9)
    wheel = np.array([m.point.z for m in node.wheels[:n_requests]])
    np.testing.assert_allclose(wheel, -out["wheel_displacement"][block - 1 :: block], rtol=1e-9)


def test_lockstep_displacement_coupling_equals_the_batch_stepper(start, matrix_file):
    node = start(**_base(matrix_file, stepping_mode="lockstep", coupling="displacement",
                         initial_state="preloaded"))
    node.wait_ready("wheel_displacement")
    green = load_green_matrix(matrix_file)
    batch = Stepper(green, MODEL.wheel, MODEL.contact, coupling="displacement",
                    initial="preloaded")
    z0 = batch.wheel_displacement
    block, n_requests = 5, 20
    targets = z0 + 20e-6 * np.sin(np.arange(1, n_requests + 1) * 0.7)
    for k, z in enumerate(targets, start=1):
        _request(node, k * block * CHEAP.dt, 0.0, topic="wheel_displacement", z=-z)
    assert node.wait_for(lambda: len(node.forces) >= n_requests, 30.0), node.output()
    # The node interpolates z_w linearly over the sub-steps of each request.
    path = np.concatenate([[z0], targets])
    per_step = np.concatenate(
        [a + (b - a) * np.arange(1, block + 1) / block for a, b in zip(path[:-1], path[1:],
                                                                       strict=True)]
    )
    out = batch.advance(wheel_displacement=per_step)
    got = np.array([m.wrench.force.z for m in node.forces[:n_requests]])
    np.testing.assert_allclose(got, out["force"][block - 1 :: block], rtol=1e-9)
    # Displacement coupling: the wheel belongs to the vehicle, the node does not publish it.
    assert node.client.count_publishers("wheel_displacement") == 1  # the test's own


def test_timer_mode_publishes_at_the_tick_rate(start, matrix_file):
    node = start(**_base(matrix_file, stepping_mode="timer", tick_rate=20.0, steps_per_tick=10))
    node.wait_ready()
    node.wait_for(lambda: len(node.forces) > 0, 30.0)
    first = len(node.forces)
    t0 = time.monotonic()
    node.wait_for(lambda: False, 2.0)
    rate = (len(node.forces) - first) / (time.monotonic() - t0)
    assert 12.0 < rate < 28.0, rate
    # Each tick is 10 steps of 0.1 ms: positions advance by 24 m/s * 1 ms per message.
    xs = np.array([m.point.x for m in node.rails[-10:]])
    np.testing.assert_allclose(np.diff(xs), 24.0 * 1e-3, rtol=1e-9)


def test_sim_time_advances_by_the_clock_delta(start, matrix_file):
    node = start(**_base(matrix_file, stepping_mode="timer", tick_rate=100.0,
                         use_sim_time="true"))
    node.wait_ready()
    clock = node.publisher(Clock, "/clock")
    for t in (0.0, 0.001, 0.051):  # a 50 ms jump arrives as one /clock message
        clock.publish(Clock(clock=node.stamp(t)))
        node.wait_for(lambda: False, 0.4)
    assert node.wait_for(lambda: node.rails and abs(node.rails[-1].point.x - 24 * 0.051) < 1e-9,
                         10.0), [m.point.x for m in node.rails]


def test_bad_inputs_are_rejected_and_the_node_survives(start, matrix_file):
    node = start(**_base(matrix_file, stepping_mode="lockstep", diagnostics_period=0.2))
    node.wait_ready()
    node.publisher(Float64, "roughness").publish(Float64(data=math.nan))
    node.publisher(Float64, "static_load").publish(Float64(data=math.inf))
    node.publisher(Float64, "static_load").publish(Float64(data=-5.0))
    _request(node, 0.001, 24 * 0.001)
    assert node.wait_for(lambda: len(node.forces) >= 1)
    _request(node, 0.002, 24 * 0.0005)  # the position goes backwards
    _request(node, 0.0005, 24 * 0.002)  # the time goes backwards
    _request(node, 0.002, math.nan)
    _request(node, 0.003, 24 * 0.003 + 0.5)  # wrong speed: a mismatch, still advanced
    assert node.wait_for(lambda: len(node.forces) >= 2)
    node.wait_for(lambda: False, 0.5)
    assert node.proc.poll() is None
    assert node.wait_for(lambda: int(node.diagnostic("rejected_inputs") or 0) >= 6, 5.0)
    assert int(node.diagnostic("speed_mismatch")) >= 1
    text = node.output()
    # One log line a second per kind of problem; every rejection is counted above.
    for needle in ("roughness nan is not finite", "static_load inf",
                   "goes backwards", "before the simulated time", "speed mismatch"):
        assert needle in text, (needle, text)
    # Still working: a valid request (ahead of the last accepted position) is answered.
    _request(node, 0.004, 24 * 0.004 + 0.5)
    assert node.wait_for(lambda: len(node.forces) >= 3)
    assert math.isfinite(node.forces[-1].wrench.force.z)
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in node.forces]
    assert stamps[-1] == pytest.approx(0.004)


def test_parameters_are_listed_and_validated(start, matrix_file, ros_client):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    node = start(**_base(matrix_file, stepping_mode="lockstep"))
    node.wait_ready()
    params = AsyncParameterClient(ros_client, "track_node")
    assert params.wait_for_services(timeout_sec=20.0)

    def call(future):
        assert node.wait_for(future.done, 20.0)
        return future.result()

    names = set(call(params.list_parameters()).result.names)
    assert set(PARAMETERS) <= names
    results = call(params.set_parameters([Parameter("speed", value=30.0)])).results
    assert not results[0].successful and "read-only" in results[0].reason
    results = call(params.set_parameters([Parameter("wheel_mass", value=-1.0)])).results
    assert not results[0].successful
    results = call(params.set_parameters([Parameter("static_load", value=90e3),
                                          Parameter("hertz_constant", value=28.35e10)])).results
    assert all(r.successful for r in results)
    values = call(params.get_parameters(["static_load", "hertz_constant"])).values
    assert [v.double_value for v in values] == [90e3, 28.35e10]


@pytest.mark.parametrize(
    "params, needle",
    [
        ({"green_matrix_file": "/nonexistent/green.npz"}, "no such file"),
        ({"track": "uic60-inhibitive-pad"}, "stale"),
        ({"speed": 30.0}, "does not match the Green matrix"),
        ({"coupling": "sideways"}, "coupling = 'sideways' is not allowed: it must be one of"),
        ({"track": "nope"}, "nope"),
    ],
)
def test_startup_errors_exit_nonzero_with_the_reason(run_track_node, matrix_file, params, needle):
    proc = run_track_node({**_base(matrix_file), **params})
    assert proc.returncode == 1, proc.stderr
    assert needle in proc.stderr
    assert "Traceback" not in proc.stderr


def test_config_yaml_lists_every_parameter_with_its_default():
    import yaml
    from ament_index_python.packages import get_package_share_directory

    path = Path(get_package_share_directory("wheelrail_ros")) / "config" / "track.yaml"
    values = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
    assert set(values) == set(PARAMETERS)
    for name, (default, *_rest) in PARAMETERS.items():
        assert values[name] == default, name


def test_the_installed_parameter_file_starts_the_node(start, matrix_file):
    # config/track.yaml as `ros2 launch` passes it, with its empty support_defects list
    # (rclpy types an empty list a byte array: it used to stop the node with a traceback).
    from ament_index_python.packages import get_package_share_directory

    config = Path(get_package_share_directory("wheelrail_ros")) / "config" / "track.yaml"
    later = [a for k, v in _base(matrix_file, stepping_mode="lockstep").items()
             for a in ("-p", f"{k}:={v}")]  # fmt: skip
    node = start(extra=["--params-file", str(config), *later])
    node.wait_ready()
    _request(node, 0.001, 24 * 0.001)
    assert node.wait_for(lambda: len(node.forces) >= 1, 30.0), node.output()
    assert "Traceback" not in node.output()


def test_launch_file_is_installed_and_starts_track_node():
    import ast

    from ament_index_python.packages import get_package_share_directory

    path = Path(get_package_share_directory("wheelrail_ros")) / "launch" / "track.launch.py"
    tree = ast.parse(path.read_text())
    calls = {n.func.id: n for n in ast.walk(tree) if isinstance(n, ast.Call)
             and isinstance(n.func, ast.Name)}
    keywords = {k.arg: k.value.value for k in calls["Node"].keywords
                if isinstance(k.value, ast.Constant)}
    assert keywords["package"] == "wheelrail_ros"
    assert keywords["executable"] == "track_node"


# --- issue: robust to any message, any clock, any launch ----------------------------


def test_requests_beyond_the_horizon_are_rejected_and_long_ones_split(start, matrix_file):
    # 1. A request stamped at wall time (~1.8e9 s) is refused, counted and logged; the next
    # valid one is answered. A long one (8 s, 80k steps, done in chunks between which the
    # executor runs) gives the batch stepper's numbers.
    node = start(**_base(matrix_file, stepping_mode="lockstep", coupling="displacement",
                         diagnostics_period=0.2))
    node.wait_ready("wheel_displacement")
    green = load_green_matrix(matrix_file)
    batch = Stepper(green, MODEL.wheel, MODEL.contact, coupling="displacement",
                    initial="preloaded")
    z0 = batch.wheel_displacement
    _request(node, time.time(), 0.0, topic="wheel_displacement", z=-z0)
    _request(node, 8.0, 0.0, topic="wheel_displacement", z=-z0)
    assert node.wait_for(lambda: len(node.forces) >= 1, 60.0), node.output()
    assert node.wait_for(lambda: int(node.diagnostic("beyond_horizon") or 0) >= 1, 10.0)
    assert "max_lockstep_advance" in node.output()
    stamp = node.forces[0].header.stamp
    assert stamp.sec + 1e-9 * stamp.nanosec == pytest.approx(8.0)
    out = batch.advance(80_000, wheel_displacement=np.full(80_000, z0))
    assert node.forces[0].wrench.force.z == pytest.approx(out["force"][-1], rel=1e-9)
    # The node stays at 8 s: a request beyond 8 s + max_lockstep_advance is refused too.
    _request(node, 18.5, 0.0, topic="wheel_displacement", z=-z0)
    _request(node, 8.001, 0.0, topic="wheel_displacement", z=-z0)
    assert node.wait_for(lambda: len(node.forces) >= 2, 30.0), node.output()
    assert node.wait_for(lambda: int(node.diagnostic("beyond_horizon") or 0) >= 2, 10.0)


def test_a_clock_that_jumps_back_is_followed_with_a_warning(start, matrix_file):
    # 4. A simulator reset or a looping bag: the simulation keeps its state and advances
    # again with the clock (0.05 s, back to 0.01, then 0.03: 0.05 + 0.02 s simulated).
    node = start(**_base(matrix_file, stepping_mode="timer", tick_rate=100.0,
                         use_sim_time="true", diagnostics_period=0.2))
    node.wait_ready()
    clock = node.publisher(Clock, "/clock")
    assert node.wait_for(lambda: clock.get_subscription_count() >= 1, 10.0)
    node.wait_for(lambda: False, 0.5)
    for t in (0.0, 0.05, 0.01, 0.03):
        clock.publish(Clock(clock=node.stamp(t)))
        node.wait_for(lambda: False, 0.4)
    assert node.wait_for(lambda: node.rails and abs(node.rails[-1].point.x - 24 * 0.07) < 1e-9,
                         10.0), ([m.point.x for m in node.rails], node.output())
    assert "the clock jumped back from 0.05 s to 0.01 s" in node.output()
    assert node.wait_for(lambda: int(node.diagnostic("clock_jumps_back") or 0) == 1, 5.0)


def test_use_sim_time_set_at_runtime_follows_the_clock(start, matrix_file, ros_client):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    node = start(**_base(matrix_file, stepping_mode="timer", tick_rate=50.0, steps_per_tick=1))
    node.wait_ready()
    params = AsyncParameterClient(ros_client, "track_node")
    assert params.wait_for_services(timeout_sec=20.0)
    future = params.set_parameters([Parameter("use_sim_time", value=True)])
    assert node.wait_for(future.done, 20.0) and future.result().results[0].successful
    clock = node.publisher(Clock, "/clock")
    assert node.wait_for(lambda: clock.get_subscription_count() >= 1, 10.0)
    node.wait_for(lambda: False, 0.5)
    positions = []
    for t in (100.0, 100.05):
        clock.publish(Clock(clock=node.stamp(t)))
        node.wait_for(lambda: False, 0.5)
        positions.append(node.rails[-1].point.x)
    # From the switch on, the node advances by the clock's delta (and not by 100 s).
    assert positions[1] - positions[0] == pytest.approx(24 * 0.05, abs=1e-9)
    assert "parameter use_sim_time set to True" in node.output()


@pytest.mark.parametrize("params", [{"static_load": 100000}, {"dt": 0}, {"speed": 24}])
def test_integers_are_accepted_for_doubles(start, matrix_file, params):
    # 5. `-p static_load:=100000` is what a user types first.
    node = start(**{**_base(matrix_file, stepping_mode="lockstep"), **params})
    node.wait_ready()


@pytest.mark.parametrize(
    "params, needle",
    [
        ({"speed": -5.0}, "parameter speed = -5.0 is not allowed: it must be a double in [0, 1000"),
        ({"tick_rate": 0.0}, "parameter tick_rate = 0.0 is not allowed: it must be a double in"),
        ({"steps_per_tick": 1.5}, "parameter steps_per_tick = 1.5 is not allowed: it must be an"),
        ({"stepping_mode": "sometimes"}, "it must be one of timer, lockstep"),
    ],
)
def test_bad_startup_values_are_one_line_naming_value_and_range(run_track_node, matrix_file,
                                                                params, needle):
    proc = run_track_node({**_base(matrix_file), **params})
    assert proc.returncode == 1, proc.stderr
    assert needle in proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_group_sigint_and_sigterm_stop_cleanly(start, matrix_file, signum):
    # 6. A terminal Ctrl-C reaches the whole process group (twice here: the terminal and
    # a launcher forwarding it); SIGTERM is what `ros2 launch` sends after that.
    node = start(new_session=True, **_base(matrix_file, stepping_mode="timer", tick_rate=50.0))
    node.wait_ready()
    assert node.wait_for(lambda: len(node.forces) > 2, 30.0)
    os.killpg(node.proc.pid, signum)
    os.killpg(node.proc.pid, signum)
    assert node.proc.wait(30) == 0, node.output()
    text = node.output()
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    assert "shutting down" in text


def test_diagnostics_name_the_node_and_yaml_applies_to_any_name(start, matrix_file, tmp_path):
    # 9, 10. Two track nodes are told apart by their fully qualified names; hardware_id is
    # a parameter; a parameter file keyed /** applies under a remapped name and namespace.
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    hardware_id: left_rail\n"
                      "    diagnostics_period: 0.2\n")
    node = start(extra=["--params-file", str(params), "-r", "__ns:=/left",
                        "-r", "__node:=my_track"], **_base(matrix_file, stepping_mode="lockstep"))

    def names():
        return {s.name: s.hardware_id for m in node.diagnostics for s in m.status}

    assert node.wait_for(lambda: "wheelrail_ros: /left/my_track" in names(), 60.0), names()
    assert names()["wheelrail_ros: /left/my_track"] == "left_rail"


def test_messages_for_help_bad_files_and_cache(track_node_executable, tmp_path, matrix_file):
    exe = track_node_executable
    # 12. --help prints the usage (without ROS, without AMENT_PREFIX_PATH); a file that is
    # not an npz is named as such; an unusable cache directory names WHEELRAIL_CACHE_DIR.
    env = {k: v for k, v in os.environ.items() if k != "AMENT_PREFIX_PATH"}
    proc = subprocess.run([str(exe), "--help"], capture_output=True, text=True,
                          timeout=60, env=env)
    assert proc.returncode == 0 and proc.stdout.startswith("usage: track_node")
    assert "max_lockstep_advance" in proc.stdout and not proc.stderr
    text = tmp_path / "matrix.npz"
    text.write_text("not a matrix\n")
    proc = subprocess.run([str(exe), "--ros-args", "-p", f"green_matrix_file:={text}"],
                          capture_output=True, text=True, timeout=60, env=env)
    assert proc.returncode == 1 and "is not a Green matrix file" in proc.stderr, proc.stderr
    assert "pickle" not in proc.stderr and "Traceback" not in proc.stderr
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60,
                          env={**env, "WHEELRAIL_CACHE_DIR": str(blocker / "cache")})
    assert proc.returncode == 1 and "WHEELRAIL_CACHE_DIR" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1


def test_status_line_and_wheelrail_monitor(start, matrix_file):
    # 13. In timer mode the node logs a throttled status line; `wheelrail monitor` (the
    # pip route's `ros2 topic echo`) prints the force, the real-time factor, diagnostics.
    import sys

    node = start(**_base(matrix_file, stepping_mode="timer", status_period=0.5,
                         diagnostics_period=0.5))
    node.wait_ready()
    wheelrail = Path(sys.executable).parent / "wheelrail"
    proc = subprocess.run([str(wheelrail), "monitor", "--count", "3", "--timeout", "60"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = [s for s in proc.stdout.splitlines() if "kN" in s]
    assert len(lines) == 3, proc.stdout
    # The diagnostics may arrive after the first force: the later lines carry them.
    assert "real-time factor" in lines[-1] and "/track_node" in lines[-1], proc.stdout
    assert node.wait_for(lambda: "real-time factor" in node.output(), 10.0)


def test_static_load_parameter_follows_the_topic_and_changes_are_logged(start, matrix_file,
                                                                         ros_client):
    # 11, 12. A static_load message updates the parameter; a parameter change is logged.
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    node = start(**_base(matrix_file, stepping_mode="lockstep"))
    node.wait_ready()
    params = AsyncParameterClient(ros_client, "track_node")
    assert params.wait_for_services(timeout_sec=20.0)
    node.publisher(Float64, "static_load").publish(Float64(data=80e3))

    def value():
        future = params.get_parameters(["static_load"])
        assert node.wait_for(future.done, 20.0)
        return future.result().values[0].double_value

    assert node.wait_for(lambda: value() == 80e3, 20.0)
    future = params.set_parameters([Parameter("wheel_mass", value=600.0)])
    assert node.wait_for(future.done, 20.0)
    assert node.wait_for(lambda: "parameter wheel_mass set to 600.0" in node.output(), 10.0)


def _run_until_ready(executable, env, *params):
    cmd = [str(executable), "--ros-args"]
    for p in params:
        cmd += ["-p", p]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if " ready: " in line:
            proc.terminate()
    proc.wait(60)
    return proc.returncode, "".join(lines)


def test_cache_messages_say_hit_miss_or_why_recomputed(track_node_executable, tmp_path):
    # 12. The log says computing on a miss, names the file on a hit, and says why a
    # damaged entry is recomputed (a small matrix: dt 0.1 ms, memory 20 ms).
    env = {**os.environ, "WHEELRAIL_CACHE_DIR": str(tmp_path / "cache")}
    params = ("dt:=0.0001", "memory:=0.02", "stepping_mode:=lockstep")
    code, text = _run_until_ready(track_node_executable, env, *params)
    assert code == 0 and "computing" in text and "cache hit" not in text, text
    code, text = _run_until_ready(track_node_executable, env, *params)
    assert code == 0 and "cache hit" in text and "computing" not in text, text
    (entry,) = [f for f in (tmp_path / "cache").glob("*.wrgm") if str(f) in text]
    entry.write_bytes(entry.read_bytes()[:1000])  # truncated
    code, text = _run_until_ready(track_node_executable, env, *params)
    assert code == 0 and f"recomputing {entry}" in text, text
