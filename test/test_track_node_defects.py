"""The installed track_node over local support defects (the support_defects parameter).

Real processes: the executable through the ament index, this run's ROS_DOMAIN_ID,
localhost discovery (the fixtures: test/conftest.py).
"""


import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from _ros_helpers import CHEAP, MODEL, NEEDS_AMENT  # noqa: E402
from geometry_msgs.msg import PointStamped, WrenchStamped  # noqa: E402

from wheelrail_ros.model import defect_rows, defects, vehicle_green  # noqa: E402
from wheelrail_ros.model.green_matrix import compute_green_matrix  # noqa: E402
from wheelrail_ros.model.stepper import Stepper  # noqa: E402
from wheelrail_ros.model.vehicle_stepper import VehicleStepper  # noqa: E402

pytestmark = NEEDS_AMENT

SPEC = "0.6:voided"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("defects")
    green = compute_green_matrix(MODEL.track, CHEAP)
    rows = defect_rows.DefectRows.for_green(vehicle_green.single_wheel(green), MODEL.track,
                                            [defects.parse(SPEC)], cache_dir=root)  # fmt: skip
    defective, periodic = root / "voided.npz", root / "periodic.npz"
    defect_rows.save_defective_green(defective, green, rows)
    green.save(periodic)
    return green, rows, defective, periodic


def test_a_wheel_over_a_voided_sleeper_equals_the_batch_stepper(files, track_node):
    green, rows, defective, _ = files
    node = track_node({"green_matrix_file": defective, "speed": 0.0, "dt": 0.0, "memory": 0.0,
                       "support_defects": f'["{SPEC}"]', "stepping_mode": "lockstep",
                       "initial_state": "preloaded", "diagnostics_period": 0.2})  # fmt: skip
    forces = node.echo(WrenchStamped, "contact_force")
    node.wait_ready()
    block, n_req = 10, 40  # 1 ms per request: the wheel passes the void at 25 ms
    for k in range(1, n_req + 1):
        t = k * block * CHEAP.dt
        node.publish(PointStamped, "wheel_position", node.point(t, 24.0 * t))
    assert node.wait_for(lambda: len(forces) >= n_req, 90.0), node.output()
    batch = VehicleStepper(rows, MODEL.wheel, MODEL.contact, initial="preloaded", laws=rows.laws)
    out = batch.advance(n_req * block)
    got = np.array([m.wrench.force.z for m in forces[:n_req]])
    np.testing.assert_allclose(got, out["force"][block - 1 :: block, 0], rtol=1e-9)
    # The void is in it: the force differs from the periodic track's by kilonewtons.
    periodic = Stepper(green, MODEL.wheel, MODEL.contact, initial="preloaded")
    regular = periodic.advance(n_req * block)["force"][block - 1 :: block]
    assert np.max(np.abs(got - regular)) > 1000.0  # 2.3 kN measured
    assert node.wait_for(lambda: node.diagnostic("support_defects") == SPEC, 10.0)


@pytest.mark.parametrize(
    "value, matrix, needle",
    [
        ('["0.6:ballast.stiffness_x=1e7"]', "defective", "parameter support_defects: "),
        ('["0.3:voided"]', "defective", "parameter support_defects: "),
        ('["0.6:voided"]', "periodic", "periodic.npz"),
        ("[0.6:voided]", "defective", "support_defects"),
        ("0.6", "defective", "parameter support_defects = 0.6 is not allowed"),
    ],
)
def test_hostile_support_defects_are_one_line_and_exit_1(run_track_node, files, value, matrix,
                                                        needle):  # fmt: skip
    path = files[2] if matrix == "defective" else files[3]
    proc = run_track_node({"green_matrix_file": path, "speed": 0.0, "dt": 0.0, "memory": 0.0,
                           "support_defects": value})  # fmt: skip
    assert proc.returncode == 1, proc.stderr
    assert needle in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert "Traceback" not in proc.stderr
