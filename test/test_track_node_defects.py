"""The installed track_node over local support defects (the support_defects parameter).

Real processes: the executable through the ament index, this run's ROS_DOMAIN_ID,
localhost discovery.
"""

import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped, WrenchStamped  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.time import Time  # noqa: E402

from wheelrail_ros.model import defect_rows, defects, parameters, vehicle_green  # noqa: E402
from wheelrail_ros.model.green_matrix import GreenMatrixSettings, compute_green_matrix  # noqa: E402
from wheelrail_ros.model.stepper import Stepper  # noqa: E402
from wheelrail_ros.model.vehicle_stepper import VehicleStepper  # noqa: E402

pytestmark = pytest.mark.skipif(
    not os.environ.get("AMENT_PREFIX_PATH"),
    reason="AMENT_PREFIX_PATH is unset (run through ./scripts/test.sh)",
)

CHEAP = GreenMatrixSettings(speed=24.0, dt=1e-4, memory=0.05, fmax_hz=2000.0, df_hz=4.0, nodes=10)
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
MODEL = parameters.preset("uic60")
SPEC = "0.6:voided"


def _exe():
    from ament_index_python.packages import get_package_prefix

    return Path(get_package_prefix("wheelrail_ros")) / "lib" / "wheelrail_ros" / "track_node"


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


def test_a_wheel_over_a_voided_sleeper_equals_the_batch_stepper(files, tmp_path):
    green, rows, defective, _ = files
    args = [str(_exe()), "--ros-args"]
    params = {"green_matrix_file": defective, "speed": 0.0, "dt": 0.0, "memory": 0.0,
              "support_defects": f'["{SPEC}"]', "stepping_mode": "lockstep",
              "initial_state": "preloaded", "diagnostics_period": 0.2}  # fmt: skip
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    log = open(tmp_path / "node.log", "w+")  # noqa: SIM115
    proc = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)
    rclpy.init()
    client = Node("test_defect_master")
    forces, diagnostics = [], []
    client.create_subscription(WrenchStamped, "contact_force", forces.append, QOS)
    client.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
    position = client.create_publisher(PointStamped, "wheel_position", QOS)

    def output():
        log.flush()
        log.seek(0)
        return log.read()

    def wait_for(condition, timeout=90.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            assert proc.poll() is None, output()
            rclpy.spin_once(client, timeout_sec=0.05)
        return False

    try:
        assert wait_for(lambda: client.count_subscribers("wheel_position") > 0
                        and client.count_publishers("contact_force") > 0), output()
        wait_for(lambda: False, 0.5)
        block, n_req = 10, 40  # 1 ms per request: the wheel passes the void at 25 ms
        for k in range(1, n_req + 1):
            msg = PointStamped()
            msg.header.stamp = Time(seconds=k * block * CHEAP.dt).to_msg()
            msg.point.x = 24.0 * k * block * CHEAP.dt
            position.publish(msg)
        assert wait_for(lambda: len(forces) >= n_req), output()
        batch = VehicleStepper(rows, MODEL.wheel, MODEL.contact, initial="preloaded",
                               laws=rows.laws)
        out = batch.advance(n_req * block)
        got = np.array([m.wrench.force.z for m in forces[:n_req]])
        np.testing.assert_allclose(got, out["force"][block - 1 :: block, 0], rtol=1e-9)
        # The void is in it: the force differs from the periodic track's by kilonewtons.
        periodic = Stepper(green, MODEL.wheel, MODEL.contact, initial="preloaded")
        regular = periodic.advance(n_req * block)["force"][block - 1 :: block]
        assert np.max(np.abs(got - regular)) > 1000.0  # 2.3 kN measured
        assert wait_for(lambda: any(kv.key == "support_defects" and kv.value == SPEC
                                    for m in diagnostics for kv in m.status[0].values), 10.0)
    finally:
        client.destroy_node()
        rclpy.shutdown()
        proc.terminate()
        assert proc.wait(30) == 0, output()
        log.close()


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
def test_hostile_support_defects_are_one_line_and_exit_1(files, value, matrix, needle):
    path = files[2] if matrix == "defective" else files[3]
    cmd = [str(_exe()), "--ros-args", "-p", f"green_matrix_file:={path}", "-p", "speed:=0.0",
           "-p", "dt:=0.0", "-p", "memory:=0.0", "-p", f"support_defects:={value}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert needle in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert "Traceback" not in proc.stderr
