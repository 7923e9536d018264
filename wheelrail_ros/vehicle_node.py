"""ROS 2 node ``vehicle_node``: an example vehicle model driving track_node in lockstep.

A quarter vehicle (:mod:`wheelrail_ros.vehicle`) that owns the wheel
(displacement coupling) and is the co-simulation master: every communication
step H it integrates itself over H with the last contact force held, publishes
the new wheel displacement on ``wheel_displacement`` stamped with the new
simulated time, and waits for ``contact_force`` with that stamp from a
track_node in lockstep mode and displacement coupling (which interpolates the
wheel displacement linearly over its sub-steps). This is the Gauss-Seidel
order, vehicle first. Replace this node by your own vehicle: the protocol is
just these two topics (REP 103, z up; see the README).

At start it asks the track for its state at t = 0 (a request stamped 0) and,
with ``initial_state: preloaded``, puts the vehicle in static equilibrium on the
track's static deflection (the Hertz deflection from ``hertz_constant``). It
writes ``t, contact_force, z_u, z_s`` to ``output_file`` (CSV, SI, downward
positive) and exits after ``duration``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from .parameters import ParameterError
from .vehicle import hold_propagator, load_vehicle, static_state

PARAMETERS: dict[str, tuple[Any, str]] = {
    "vehicle_file": ("", "vehicle YAML (vehicle: mapping); empty: the built-in example"),
    "communication_step": (1e-3, "communication step H, s (a whole number of track dt)"),
    "duration": (0.5, "simulated time to run, s; then the node exits"),
    "speed": (24.0, "vehicle speed, m/s (for the position in the messages)"),
    "start_position": (0.0, "position at t = 0, m"),
    "initial_state": ("preloaded", "rest (geometric contact) or preloaded (static equilibrium)"),
    "hertz_constant": (11.86e10, "C_H of the track's contact, N/m^1.5 (preloaded start)"),
    "output_file": ("", "CSV of t, contact_force, z_u, z_s; empty: none"),
    "response_timeout": (10.0, "seconds to wait for the track's answer before giving up"),
}


def _make_node_class():  # noqa: ANN202 - rclpy is imported only when the node runs
    from geometry_msgs.msg import PointStamped, WrenchStamped
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.time import Time

    class VehicleNode(Node):
        """Quarter vehicle, co-simulation master of a lockstep track_node."""

        def __init__(self) -> None:
            super().__init__("vehicle_node")
            for name, (default, text) in PARAMETERS.items():
                from rcl_interfaces.msg import ParameterDescriptor

                self.declare_parameter(
                    name, default, ParameterDescriptor(description=text, read_only=True)
                )
            p = {name: self.get_parameter(name).value for name in PARAMETERS}
            if p["initial_state"] not in ("rest", "preloaded"):
                raise ValueError(
                    f"initial_state must be rest or preloaded, got {p['initial_state']!r}"
                )
            if not (math.isfinite(p["communication_step"]) and p["communication_step"] > 0):
                raise ValueError("communication_step must be finite and > 0 s")
            self.vehicle = load_vehicle(p["vehicle_file"] or None)
            self.h = float(p["communication_step"])
            self.steps = max(1, round(p["duration"] / self.h))
            self.p = p
            self.propagate = hold_propagator(self.vehicle, self.h)
            self.state: np.ndarray | None = None
            self.force = 0.0
            self.k = 0
            self.rows: list[tuple[float, float, float, float]] = []
            self.done = False
            self.failure = ""
            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
            self.pub = self.create_publisher(PointStamped, "wheel_displacement", qos)
            self.create_subscription(WrenchStamped, "contact_force", self._on_force, qos)
            self.create_subscription(PointStamped, "rail_displacement", self._on_rail, qos)
            self._rail0: float | None = None
            self._time = Time
            self._last_send = self.get_clock().now()
            self.create_timer(0.2, self._watchdog)
            self.get_logger().info(
                f"vehicle_node: quarter vehicle, static load {self.vehicle.static_load:.1f} N, "
                f"H = {self.h:g} s, {self.steps} steps; waiting for track_node"
            )

        def _send(self, t: float, z_u: float) -> None:
            msg = PointStamped()
            msg.header.stamp = self._time(seconds=t).to_msg()
            msg.header.frame_id = "rail"
            msg.point.x = self.p["start_position"] + self.p["speed"] * t
            msg.point.z = -z_u  # REP 103: z up
            self.pub.publish(msg)
            self._last_send = self.get_clock().now()

        def _watchdog(self) -> None:
            if self.done:
                return
            if self.state is None:
                if self.count_subscribers("wheel_displacement") > 0:
                    self._send(0.0, 0.0)  # ask for the state at t = 0 (zero steps)
                return
            waited = (self.get_clock().now() - self._last_send).nanoseconds * 1e-9
            if self.state is not None and waited > self.p["response_timeout"]:
                self.failure = f"no contact_force from track_node for {waited:.1f} s"
                self.get_logger().error(self.failure)
                self.done = True

        def _on_rail(self, msg: Any) -> None:
            if self._rail0 is None:
                self._rail0 = -msg.point.z

        def _on_force(self, msg: Any) -> None:
            if self.done:
                return
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            if self.state is None:
                if abs(t) > 1e-12 or self._rail0 is None:
                    return
                # The track's state at t = 0: start the vehicle on it.
                if self.p["initial_state"] == "preloaded":
                    delta = (self.vehicle.static_load / self.p["hertz_constant"]) ** (2 / 3)
                    self.state = static_state(self.vehicle, self._rail0 + delta)
                else:
                    self.state = np.zeros(4)
                self.force = msg.wrench.force.z
                self._record(0.0)
                self._step()
                return
            if abs(t - self.k * self.h) > 1e-9:
                return  # not the answer to the last request
            self.force = msg.wrench.force.z
            if not math.isfinite(self.force):
                self.failure = f"non-finite contact force at t = {t:g} s"
                self.done = True
                return
            self._record(t)
            if self.k >= self.steps:
                self.done = True
                return
            self._step()

        def _record(self, t: float) -> None:
            z_s, _, z_u, _ = self.state
            self.rows.append((t, self.force, z_u, z_s))

        def _step(self) -> None:
            self.state = self.propagate(self.state, np.array([1.0, self.force]))
            self.k += 1
            self._send(self.k * self.h, float(self.state[2]))

    return VehicleNode


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ros2 run wheelrail_ros vehicle_node``; exits 0 after ``duration``."""
    import rclpy

    rclpy.init(args=list(sys.argv if argv is None else ["vehicle_node", *argv]))
    node = None
    try:
        try:
            node = _make_node_class()()
        except (ParameterError, ValueError, OSError) as exc:
            print(f"vehicle_node: error: {exc}", file=sys.stderr)
            return 1
        while rclpy.ok() and not node.done:
            rclpy.spin_once(node, timeout_sec=0.1)
        if node.p["output_file"] and node.rows:
            np.savetxt(
                node.p["output_file"],
                np.array(node.rows),
                delimiter=",",
                header="time_s,contact_force_n,wheel_displacement_m,sprung_displacement_m",
            )
        if node.failure:
            print(f"vehicle_node: error: {node.failure}", file=sys.stderr)
            return 1
        node.get_logger().info(f"vehicle_node: done, {len(node.rows)} samples")
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
