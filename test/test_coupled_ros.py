"""The example vehicle_node coupled to track_node over ROS 2, in lockstep.

Both executables are started as `ros2 run` would (found through the ament index);
the vehicle is the master (displacement coupling, Gauss-Seidel: vehicle first).
"""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from _ros_helpers import CHEAP, MODEL, NEEDS_AMENT  # noqa: E402

from wheelrail_ros.model.excitation import Indentation, Profile  # noqa: E402
from wheelrail_ros.model.green_matrix import (  # noqa: E402
    compute_green_matrix,
    load_green_matrix,
)
from wheelrail_ros.model.stepper import Stepper  # noqa: E402
from wheelrail_ros.model.vehicle import hold_propagator, load_vehicle, static_state  # noqa: E402

pytestmark = NEEDS_AMENT

FLAT = Indentation(depth=0.35e-3, length=0.06, centre=0.3 + 0.6)
DURATION = 0.04


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("coupled")
    matrix = root / "cheap.npz"
    compute_green_matrix(MODEL.track, CHEAP).save(matrix)
    xs = np.linspace(-1.0, 3.0, 40001)  # 0.1 mm: linear interpolation of the flat to ~3 N
    profile = root / "flat.csv"
    np.savetxt(profile, np.c_[xs, FLAT(xs)], delimiter=",")
    return matrix, profile, Profile(tuple(xs), tuple(FLAT(xs)))


@pytest.fixture(scope="module")
def exe(ros_executable):
    """The path of an installed executable by name (test/conftest.py: through the ament index)."""
    return lambda name: str(ros_executable(name))


def _run_coupled(exe, setup, tmp_path, step, coupling="displacement"):
    matrix, profile, _ = setup
    out = tmp_path / f"coupled-{coupling}-{step:g}.csv"
    track = subprocess.Popen(
        [exe("track_node"), "--ros-args",
         "-p", f"green_matrix_file:={matrix}", "-p", "speed:=0.0", "-p", "dt:=0.0",
         "-p", "memory:=0.0", "-p", "stepping_mode:=lockstep",
         "-p", f"coupling:={_track(coupling)}",
         "-p", "initial_state:=preloaded", "-p", f"irregularity_profile:={profile}"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        vehicle = subprocess.run(
            [exe("vehicle_node"), "--ros-args",
             "-p", f"coupling:={coupling}",
             "-p", f"communication_step:={step}", "-p", f"duration:={DURATION}",
             "-p", f"output_file:={out}"],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
    finally:
        track.terminate()
        track_log = track.communicate(timeout=30)[0]
    assert vehicle.returncode == 0, vehicle.stderr + track_log
    assert track.returncode == 0, track_log
    return np.loadtxt(out, delimiter=",")


def _track(coupling):
    return "displacement" if coupling == "displacement" else "wheel"


def _in_process_wheel_inside(setup, step):
    """The vehicle sends the load on the wheel; the track owns the wheel."""
    matrix, _, profile = setup
    green = load_green_matrix(matrix)
    vehicle = load_vehicle()
    track = Stepper(green, MODEL.wheel, MODEL.contact, coupling="wheel", initial="preloaded")
    state = static_state(vehicle, track.wheel_displacement, wheel_inside=True)
    propagate = hold_propagator(vehicle, step, wheel_inside=True)
    sub = round(step / green.settings.dt)
    z_u, v_u, load_prev = track.wheel_displacement, track.wheel_velocity, MODEL.wheel.static_load
    forces = [track.force]
    for _ in range(round(DURATION / step)):
        state = propagate(state, np.array([1.0, z_u, v_u]))
        full = np.array([state[0], state[1], z_u, v_u])
        load = vehicle.unsprung_mass * vehicle.gravity + vehicle.suspension_force(full)
        path = load_prev + (load - load_prev) * np.arange(1, sub + 1) / sub
        out = track.advance(static_load=path, roughness=profile(track.positions(sub)))
        z_u, v_u, load_prev = track.wheel_displacement, track.wheel_velocity, load
        forces.append(out["force"][-1])
    return np.array(forces)


def _in_process(setup, step):
    """The same Gauss-Seidel loop in one process: what the two nodes must reproduce."""
    matrix, _, profile = setup
    green = load_green_matrix(matrix)
    vehicle = load_vehicle()
    track = Stepper(green, MODEL.wheel, MODEL.contact, coupling="displacement",
                    initial="preloaded")
    delta = (vehicle.static_load / MODEL.contact.hertz_constant) ** (2 / 3)
    state = static_state(vehicle, track.rail_displacement + delta)
    propagate = hold_propagator(vehicle, step)
    sub = round(step / green.settings.dt)
    z_prev, force = track.wheel_displacement, track.force
    forces = [force]
    for _ in range(round(DURATION / step)):
        state = propagate(state, np.array([1.0, force]))
        z = state[2]
        path = z_prev + (z - z_prev) * np.arange(1, sub + 1) / sub
        out = track.advance(wheel_displacement=path, roughness=profile(track.positions(sub)))
        force, z_prev = out["force"][-1], z
        forces.append(force)
    return np.array(forces)


def test_coupled_nodes_reproduce_the_in_process_cosimulation(exe, setup, tmp_path):
    step = 5 * CHEAP.dt
    result = _run_coupled(exe, setup, tmp_path, step)
    np.testing.assert_allclose(result[:, 0], np.arange(result.shape[0]) * step, atol=1e-12)
    expected = _in_process(setup, step)
    assert result.shape[0] == expected.size
    np.testing.assert_allclose(result[:, 1], expected, rtol=1e-9)
    assert result[:, 1].max() > 1.2e5  # the flat's impact is in the run


def test_coupled_nodes_converge_to_the_monolithic_result(exe, setup, tmp_path):
    # The monolithic reference couples vehicle and track at every dt in one process
    # (wheelrail_ros.model.coupling.monolithic); explicit coupling through the stiff contact
    # loses accuracy as the step grows (docs/coupling.md).
    from wheelrail_ros.model.coupling import monolithic

    matrix, _, profile = setup
    reference = monolithic(load_green_matrix(matrix), load_vehicle(), DURATION, excitation=FLAT)
    p0 = load_vehicle().static_load
    errors = []
    for k in (1, 5):
        step = k * CHEAP.dt
        result = _run_coupled(exe, setup, tmp_path, step)
        ref = np.interp(result[:, 0], reference.time, reference.force)
        errors.append(np.max(np.abs(result[:, 1] - ref)) / p0)
    # Measured on this matrix with the in-process loop: 0.027 (H = dt), 0.19 (H = 5 dt).
    assert errors[0] < 0.04
    assert errors[1] > 2 * errors[0]


def test_wheel_inside_coupling_over_ros_reproduces_the_in_process_loop(exe, setup, tmp_path):
    from wheelrail_ros.model.coupling import monolithic

    step = 5 * CHEAP.dt
    result = _run_coupled(exe, setup, tmp_path, step, coupling="wheel")
    expected = _in_process_wheel_inside(setup, step)
    assert result.shape[0] == expected.size
    np.testing.assert_allclose(result[:, 1], expected, rtol=1e-9)
    # Coupling at the soft suspension stays close to the monolithic run even at 5 dt
    # (measured in-process on this matrix: 2.2e-3 P0, against 0.19 P0 for displacement
    # coupling at the same step; 2e-7 at H = dt).
    matrix = setup[0]
    reference = monolithic(load_green_matrix(matrix), load_vehicle(), DURATION, excitation=FLAT)
    ref = np.interp(result[:, 0], reference.time, reference.force)
    error = np.max(np.abs(result[:, 1] - ref)) / load_vehicle().static_load
    assert error < 5e-3, error


def test_coupled_launch_file_starts_both_nodes():
    import ast

    from ament_index_python.packages import get_package_share_directory

    path = Path(get_package_share_directory("wheelrail_ros")) / "launch" / "coupled.launch.py"
    tree = ast.parse(path.read_text())
    executables = {
        k.value.value
        for n in ast.walk(tree)
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "Node"
        for k in n.keywords
        if k.arg == "executable"
    }
    assert executables == {"track_node", "vehicle_node"}


# --- issue: robust to any message, any clock, any launch ----------------------------


def _vehicle(exe, *params, **kwargs):
    cmd = [exe("vehicle_node"), "--ros-args"]
    for p in params:
        cmd += ["-p", p]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **kwargs)


def test_vehicle_gives_up_waiting_for_the_track_with_one_line(exe):
    # 3. No track_node (it failed at start-up): the vehicle does not wait for ever.
    proc = _vehicle(exe, "track_timeout:=1", "duration:=1")  # an integer duration is fine
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    errors = [s for s in err.splitlines() if s.startswith("vehicle_node: error:")]
    assert len(errors) == 1 and "track_timeout = 1 s" in errors[0], err
    assert "Traceback" not in err


def test_vehicle_bad_parameter_is_one_line(exe):
    proc = _vehicle(exe, "communication_step:=-0.001")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1
    assert err == ("vehicle_node: error: parameter communication_step = -0.001 is not allowed: "
                   "it must be a double in [1e-07, 10]\n")


def test_vehicle_sigterm_and_group_sigint_exit_cleanly(exe):
    import signal

    for signum in (signal.SIGTERM, signal.SIGINT):
        proc = _vehicle(exe, "track_timeout:=100", start_new_session=True)
        for line in proc.stderr:  # started: it logs, then waits up to 100 s for a track
            if "waiting for track_node" in line:
                break
        os.killpg(proc.pid, signum)
        os.killpg(proc.pid, signum)
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
        assert "Traceback" not in err + out and "Exception" not in err + out


def test_an_unstable_coupling_is_reported_and_exits_nonzero(exe, setup, tmp_path):
    # 8. Displacement coupling at H = 4 ms diverges (the in-process master on this matrix:
    # the wheel/rail gap exceeds 5 mm at 0.056 s); the criteria are the FMI master's.
    matrix, profile, _ = setup
    out = tmp_path / "unstable.csv"
    track = subprocess.Popen(
        [exe("track_node"), "--ros-args", "-p", f"green_matrix_file:={matrix}",
         "-p", "speed:=0", "-p", "dt:=0", "-p", "memory:=0", "-p", "stepping_mode:=lockstep",
         "-p", "coupling:=displacement"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        vehicle = _vehicle(exe, "communication_step:=0.004", "duration:=0.5", f"output_file:={out}")
        _, err = vehicle.communicate(timeout=300)
    finally:
        track.terminate()
        track_log = track.communicate(timeout=30)[0]
    assert vehicle.returncode == 1, err + track_log
    errors = [s for s in err.splitlines() if s.startswith("vehicle_node: error:")]
    assert len(errors) == 1 and "the coupling diverged at t = " in errors[0], err
    rows = np.loadtxt(out, delimiter=",")
    assert 1 < rows.shape[0] < 0.5 / 0.004  # written up to the divergence
    assert track.returncode == 0, track_log


def test_ctrl_c_on_the_coupled_pair_writes_the_csv(exe, setup, tmp_path):
    # 7. Ctrl-C (SIGINT to the group) while running: the CSV is written, exit 0.
    import signal

    matrix = setup[0]
    out = tmp_path / "stopped.csv"
    track = subprocess.Popen(
        [exe("track_node"), "--ros-args", "-p", f"green_matrix_file:={matrix}",
         "-p", "speed:=0", "-p", "dt:=0", "-p", "memory:=0", "-p", "stepping_mode:=lockstep",
         "-p", "coupling:=displacement"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
    )  # fmt: skip
    vehicle = _vehicle(exe, "communication_step:=0.001", "duration:=1000", f"output_file:={out}",
                       start_new_session=True)
    try:
        lines = []
        for line in vehicle.stderr:  # rclpy logs to stderr
            lines.append(line)
            if "track_node answered; running" in line:
                break
        assert any("running" in s for s in lines), "".join(lines)
        os.killpg(vehicle.pid, signal.SIGINT)
        os.killpg(track.pid, signal.SIGINT)
        _, err = vehicle.communicate(timeout=60)
        track_log = track.communicate(timeout=60)[0]
    finally:
        for proc in (vehicle, track):
            if proc.poll() is None:
                proc.kill()
    assert vehicle.returncode == 0 and track.returncode == 0, err + track_log
    assert f"rows to {out}" in err
    assert np.loadtxt(out, delimiter=",").shape[0] >= 1
    assert "Traceback" not in err + track_log


# --- the launch files, loaded without `launch` (PyPI does not ship it) ------------------


class _Recorder:
    def __init__(self, kind, *args, **kwargs):
        self.kind, self.args, self.kwargs = kind, args, kwargs


def _stub_launch(monkeypatch):
    """Install recording stand-ins for the launch and launch_ros modules."""
    import sys
    import types

    def factory(kind):
        return lambda *a, **k: _Recorder(kind, *a, **k)

    modules = {
        "launch": {"LaunchDescription": factory("LaunchDescription")},
        "launch.actions": {n: factory(n) for n in ("DeclareLaunchArgument", "OpaqueFunction",
                                                    "RegisterEventHandler", "Shutdown")},
        "launch.event_handlers": {"OnProcessExit": factory("OnProcessExit")},
        "launch.substitutions": {"LaunchConfiguration": factory("LaunchConfiguration"),
                                 "PathJoinSubstitution": factory("PathJoinSubstitution")},
        "launch_ros.actions": {"Node": factory("Node")},
        "launch_ros.substitutions": {"FindPackageShare": factory("FindPackageShare")},
        "launch_ros": {},
    }
    for name, attrs in modules.items():
        module = types.ModuleType(name)
        for key, value in attrs.items():
            setattr(module, key, value)
        monkeypatch.setitem(sys.modules, name, module)


def _load_launch(name, monkeypatch):
    import importlib.util

    from ament_index_python.packages import get_package_share_directory

    _stub_launch(monkeypatch)
    path = Path(get_package_share_directory("wheelrail_ros")) / "launch" / name
    spec = importlib.util.spec_from_file_location(name.replace(".", "_"), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module, module.generate_launch_description().args[0]


def _given(module, given):
    """Make the launch file's LaunchConfiguration perform to ``given`` (else empty)."""
    import types

    def configuration(name):
        return types.SimpleNamespace(name=name, perform=lambda context: given.get(name, ""))

    module.LaunchConfiguration = configuration


def test_track_launch_declares_a_described_argument_per_launch_parameter(monkeypatch):
    # 2. Every parameter a user sets at launch is an argument described as the node's
    # parameter (one table: track_parameters.PARAMETERS), and only the arguments given
    # override the parameter file.
    from wheelrail_ros.ros.launch_arguments import TRACK_ARGUMENTS
    from wheelrail_ros.ros.track_parameters import PARAMETERS

    module, actions = _load_launch("track.launch.py", monkeypatch)
    declared = {a.args[0]: a.kwargs for a in actions if a.kind == "DeclareLaunchArgument"}
    for name in ("namespace", "node_name", "params_file", "use_sim_time"):
        assert declared[name].get("description"), name
    newer = {"speed_min", "speed_max", "support_defects", "defect_zone", "wheel_offsets"}
    assert newer <= set(TRACK_ARGUMENTS) and set(module.PARAMETER_ARGUMENTS) == set(TRACK_ARGUMENTS)
    for name in TRACK_ARGUMENTS:
        default, text, _, _ = PARAMETERS[name]
        assert declared[name]["default_value"] == "", name  # empty: params_file's value
        assert text in declared[name]["description"], name
    assert "node default 9.0" in declared["defect_zone"]["description"]
    assert "node default []" in declared["support_defects"]["description"]

    given = {"stepping_mode": "lockstep", "coupling": "displacement", "static_load": "100000",
             "use_sim_time": "false", "wheel_offsets": "[0.0, 2.5]", "speed_min": "20",
             "speed_max": "30.0", "support_defects": '["0.6:voided", "1.2:gap=2e-4"]',
             "defect_zone": "7.5", "green_matrix_file": "123"}  # fmt: skip
    _given(module, given)
    (node,) = module._track_node(object())
    overrides = node.kwargs["parameters"][1]
    assert overrides == {"stepping_mode": "lockstep", "coupling": "displacement",
                         "static_load": 100000, "use_sim_time": False,
                         "wheel_offsets": [0.0, 2.5], "speed_min": 20, "speed_max": 30.0,
                         "support_defects": ["0.6:voided", "1.2:gap=2e-4"],
                         "defect_zone": 7.5, "green_matrix_file": "123"}  # fmt: skip
    assert node.kwargs["executable"] == "track_node"


def test_coupled_launch_ends_when_either_node_exits_and_describes_arguments(monkeypatch):
    from wheelrail_ros.ros.launch_arguments import TRACK_ARGUMENTS

    module, actions = _load_launch("coupled.launch.py", monkeypatch)
    declared = [a for a in actions if a.kind == "DeclareLaunchArgument"]
    track = set(TRACK_ARGUMENTS) - {"stepping_mode", "coupling"}
    assert {a.args[0] for a in declared} == {"coupling", "communication_step", "duration",
                                             "output_file", "vehicle_file"} | track
    assert all(a.kwargs.get("description") for a in declared)
    assert "relative to the directory" in next(
        a.kwargs["description"] for a in declared if a.args[0] == "output_file")
    (opaque,) = [a for a in actions if a.kind == "OpaqueFunction"]
    _given(module, {"coupling": "wheel", "vehicle_file": "bogie",
                    "wheel_offsets": "[0.0, 2.5]", "support_defects": '["0.6:voided"]'})
    made = opaque.kwargs["function"](object())
    nodes = [a for a in made if a.kind == "Node"]
    by_name = {n.kwargs["executable"]: n for n in nodes}
    assert by_name["track_node"].kwargs["parameters"][1] == {
        "wheel_offsets": [0.0, 2.5], "support_defects": ["0.6:voided"],
        "stepping_mode": "lockstep", "coupling": "wheel"}  # fmt: skip
    (vehicle,) = by_name["vehicle_node"].kwargs["parameters"]
    assert vehicle["vehicle_file"] == "bogie" and vehicle["coupling"].name == "coupling"
    handlers = [a.args[0] for a in made if a.kind == "RegisterEventHandler"]
    targets = {id(h.kwargs["target_action"]) for h in handlers
               if h.kind == "OnProcessExit" and h.kwargs["on_exit"][0].kind == "Shutdown"}
    assert targets == {id(n) for n in nodes} and len(nodes) == 2
