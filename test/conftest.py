"""pytest configuration: test/ on sys.path, and the fixtures of the ROS 2 node tests.

pytest runs from test/ with ``--import-mode=importlib`` and ``PYTHONSAFEPATH=1``
(scripts/test.sh), so the test folder is not on sys.path: it is appended here, for the
shared helper modules (``test/_*.py``, e.g. ``from _fmu_helpers import ...``); the
repository root stays off it (the installed package is what is tested).

The track_node tests share these fixtures (ROS is imported inside them only, so a module
that uses none of them runs without rclpy):

- ``ros_executable(name)``: an installed executable, ``<prefix>/lib/wheelrail_ros/<name>``
  found through the ament index (AMENT_PREFIX_PATH, as ``ros2 run`` finds it); skips
  the test without AMENT_PREFIX_PATH or rclpy.
- ``ros_client``: one rclpy node per test module, the test's side of every topic.
- ``track_node(params, ...)``: starts track_node with ``-p key:=value`` for each
  parameter and returns a :class:`TrackNode` (echoes, publishers, waits, a clean stop);
  every node still running at the end of the test is stopped (SIGTERM, exit 0).
- ``run_track_node(params)``: runs track_node to its end, for startup errors.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.append(_HERE)

QOS_DEPTH = 100
"""History depth of the reliable QoS of every echo and publisher (no message is lost)."""


@pytest.fixture(scope="session")
def ros_executable():
    if not os.environ.get("AMENT_PREFIX_PATH"):
        pytest.skip("AMENT_PREFIX_PATH is unset (run through ./scripts/test.sh)")
    pytest.importorskip("rclpy")
    from ament_index_python.packages import get_package_prefix

    lib = Path(get_package_prefix("wheelrail_ros")) / "lib" / "wheelrail_ros"

    def find(name: str) -> Path:
        exe = lib / name
        assert exe.is_file() and os.access(exe, os.X_OK), exe
        return exe

    return find


@pytest.fixture(scope="session")
def track_node_executable(ros_executable):
    return ros_executable("track_node")


@pytest.fixture(scope="module")
def ros_client(request, ros_executable):
    rclpy = pytest.importorskip("rclpy")
    from rclpy.node import Node

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init()
    node = Node("test_" + request.module.__name__.rpartition(".")[2])
    yield node
    node.destroy_node()
    rclpy.shutdown()


def node_args(executable: Path, params: dict[str, Any]) -> list[str]:
    """The command line of ``executable`` with ``-p key:=value`` for each parameter."""
    args = [str(executable), "--ros-args"]
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    return args


class TrackNode:
    """A track_node process and the client's endpoints to it.

    The node's output goes to ``log`` (:meth:`output`); ``/diagnostics`` is echoed into
    :attr:`diagnostics` from the start.
    """

    def __init__(self, executable: Path, client: Any, params: dict[str, Any], log: Path, *,
                 env: dict[str, str] | None = None, extra: tuple[str, ...] = (),
                 new_session: bool = False) -> None:  # fmt: skip
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.qos = QoSProfile(depth=QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.log = open(log, "w+")  # noqa: SIM115 - closed by stop()
        self.proc = subprocess.Popen([*node_args(executable, params), *extra], stdout=self.log,
                                     stderr=subprocess.STDOUT, env=env,
                                     start_new_session=new_session)  # fmt: skip
        self.client = client
        self.subs: list[Any] = []
        self.pubs: dict[str, Any] = {}
        self.diagnostics = self.echo(DiagnosticArray, "/diagnostics", qos=10)

    def echo(self, kind: Any, topic: str, qos: Any = None) -> list[Any]:
        """Subscribe to ``topic``; return the list its messages are appended to, in order."""
        received: list[Any] = []
        self.subs.append(self.client.create_subscription(
            kind, topic, received.append, self.qos if qos is None else qos))  # fmt: skip
        return received

    def publisher(self, kind: Any, topic: str) -> Any:
        if topic not in self.pubs:
            self.pubs[topic] = self.client.create_publisher(kind, topic, self.qos)
        return self.pubs[topic]

    def publish(self, kind: Any, topic: str, msg: Any) -> None:
        self.publisher(kind, topic).publish(msg)

    def wait_for(self, condition: Any, timeout: float = 60.0) -> bool:
        """Spin the client until ``condition()`` holds (True) or ``timeout`` s pass (False)."""
        import rclpy

        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            assert self.proc.poll() is None, f"track_node died:\n{self.output()}"
            rclpy.spin_once(self.client, timeout_sec=0.05)
        return False

    def wait_ready(self, subscribed: str = "wheel_position", published: str = "contact_force",
                   timeout: float = 90.0) -> None:  # fmt: skip
        """Wait until the node listens on ``subscribed`` and publishes ``published``."""
        ok = self.wait_for(lambda: self.client.count_subscribers(subscribed) > 0
                           and self.client.count_publishers(published) > 0, timeout)  # fmt: skip
        assert ok, f"track_node did not come up:\n{self.output()}"
        self.wait_for(lambda: False, 0.5)  # discovery settles both ways before a message

    def diagnostic(self, key: str) -> str | None:
        """The latest value of ``key`` in the node's diagnostics, or None."""
        for msg in reversed(self.diagnostics):
            for status in msg.status:
                for kv in status.values:
                    if kv.key == key:
                        return kv.value
        return None

    def output(self) -> str:
        self.log.flush()
        self.log.seek(0)
        return self.log.read()

    def stop(self) -> None:
        """Drop the endpoints, SIGTERM the node and assert it exits 0."""
        if self.log.closed:
            return
        for sub in self.subs:
            self.client.destroy_subscription(sub)
        for pub in self.pubs.values():
            self.client.destroy_publisher(pub)
        self.subs, self.pubs = [], {}
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                code = self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                raise
            assert code == 0, self.output()
        self.log.close()

    # -- messages --------------------------------------------------------------------
    @staticmethod
    def stamp(t: float) -> Any:
        from rclpy.time import Time

        return Time(seconds=t).to_msg()

    @staticmethod
    def seconds(stamp: Any) -> float:
        return stamp.sec + 1e-9 * stamp.nanosec

    @staticmethod
    def point(t: float, x: float, z: float = 0.0) -> Any:
        """A PointStamped at time t (s): position x (m), z (m, up)."""
        from geometry_msgs.msg import PointStamped

        msg = PointStamped()
        msg.header.stamp = TrackNode.stamp(t)
        msg.point.x, msg.point.z = x, z
        return msg

    @staticmethod
    def load(t: float, load: float) -> Any:
        """A WrenchStamped at time t (s) holding the downward load (N) as force.z = -load."""
        from geometry_msgs.msg import WrenchStamped

        msg = WrenchStamped()
        msg.header.stamp = TrackNode.stamp(t)
        msg.wrench.force.z = -load
        return msg


@pytest.fixture
def track_node(track_node_executable, ros_client, tmp_path):
    running: list[TrackNode] = []

    def start(params: dict[str, Any], **kw: Any) -> TrackNode:
        log = tmp_path / f"node-{len(running)}.log"
        running.append(TrackNode(track_node_executable, ros_client, params, log, **kw))
        return running[-1]

    yield start
    for node in running:
        node.stop()


@pytest.fixture(scope="session")
def run_track_node(track_node_executable):
    def run(params: dict[str, Any], timeout: float = 120.0) -> subprocess.CompletedProcess:
        return subprocess.run(node_args(track_node_executable, params), capture_output=True,
                              text=True, timeout=timeout)  # fmt: skip

    return run
