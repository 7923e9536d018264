"""ROS 2 node ``vehicle_node``: an example vehicle model driving track_node in lockstep.

A quarter vehicle (:mod:`wheelrail_ros.model.vehicle`), the co-simulation master, in
the Gauss-Seidel order (vehicle first), with either coupling:

``displacement``
    The vehicle owns the wheel. Every communication step H it integrates itself
    over H with the last contact force held, publishes the new wheel
    displacement on ``wheel_displacement`` stamped with the new simulated time,
    and waits for ``contact_force`` with that stamp from a track_node in
    lockstep mode and displacement coupling (which interpolates the wheel
    displacement linearly over its sub-steps).
``wheel``
    The track owns the wheel (mass M_u inside, track_node in wheel coupling).
    The vehicle advances its sprung mass over H with the wheel's displacement
    and velocity held, publishes the load on the wheel ``M_u g + F_s`` on
    ``static_load_stamped`` (``force.z = -P0``) stamped with the new time, and
    waits for ``contact_force``, ``wheel_displacement`` and ``wheel_velocity``
    with that stamp (the track interpolates P0 over its sub-steps).

With ``vehicle_file: bogie`` (or a YAML file with a ``bogie:`` mapping) it is the
master of a 2-wheel track_node instead (:mod:`wheelrail_ros.ros.bogie_master`).

Replace this node by your own vehicle: the protocol is just these topics
(REP 103, z up; see the README).

At start it asks the track for its state at t = 0 (a request stamped 0) and,
with ``initial_state: preloaded``, puts the vehicle in static equilibrium on the
track's static deflection (the Hertz deflection from ``hertz_constant``). It
writes ``t, contact_force, z_u, z_s`` to ``output_file`` (CSV, SI, downward
positive; a relative path is relative to the working directory) and exits after
``duration``, and writes it too when stopped early (SIGINT, SIGTERM, failure).

It fails with one line and exit status 1 when no track answers within
``track_timeout`` (enough for a first matrix compute), when an answer takes longer
than ``response_timeout``, or when the coupling diverges: the criteria of the FMI
master and the in-process co-simulation (:mod:`wheelrail_ros.model.coupling`):
force over 20 P0, a non-finite value, a negative wheel load, a wheel/rail gap over
5 mm, or contact chatter (over 3 lift-offs within 100 ms). Over ROS the vehicle
sees the track at the communication points only: a lift-off is P = 0 there, and
the gap is ``w - z_u`` (without the track's roughness).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from ..model.bogie import Bogie, load_any_vehicle
from ..model.coupling import MAX_FORCE_RATIO, MAX_SEPARATION, _Recorder
from ..model.vehicle import hold_propagator, static_state
from . import conversions as conv
from .bogie_master import HEADER as BOGIE_HEADER
from .bogie_master import BogieMaster
from .runtime import declare_parameters, run, usage
from .track_parameters import EXECUTORS

__all__ = ["PARAMETERS", "VehicleNode", "main"]

# name: (default, description, read_only, range | choices | None)
PARAMETERS: dict[str, tuple[Any, str, bool, Any]] = {
    "vehicle_file": ("", "vehicle YAML (vehicle: a quarter vehicle, or bogie: a bogie for a "
                     "2-wheel track_node), or a preset: quarter, bogie; empty: quarter",
                     True, None),
    "coupling": ("displacement", "displacement (the vehicle owns the wheel) or wheel", True,
                 ("displacement", "wheel")),
    "communication_step": (1e-3, "communication step H, s (a whole number of track dt)", True,
                           (1e-7, 10.0)),
    "duration": (0.5, "simulated time to run, s; then the node exits", True, (0.0, 1e6)),
    "speed": (24.0, "vehicle speed, m/s (for the position in the messages)", True,
              (0.0, 1000.0)),
    "start_position": (0.0, "position at t = 0, m", True, (-1e6, 1e6)),
    "initial_state": ("preloaded", "rest (geometric contact) or preloaded (static equilibrium)",
                      True, ("rest", "preloaded")),
    "hertz_constant": (11.86e10, "C_H of the track's contact, N/m^1.5 (preloaded start)", True,
                       (1e6, 1e14)),
    "output_file": ("", "CSV of t, contact_force, z_u, z_s (relative to the working "
                    "directory); empty: none", True, None),
    "track_timeout": (120.0, "seconds to wait for track_node to answer at start (a first "
                      "Green matrix compute takes ~15 s)", True, (0.1, 1e5)),
    "response_timeout": (10.0, "seconds to wait for each answer of the track before giving up",
                         True, (0.01, 1e5)),
    "executor": ("events", "rclpy executor: events (experimental, faster) or single_threaded",
                 True, EXECUTORS),
}  # fmt: skip


class VehicleNode(Node):
    """Quarter vehicle, co-simulation master of a lockstep track_node."""

    def __init__(self) -> None:
        super().__init__("vehicle_node")
        p = declare_parameters(self, PARAMETERS)
        vehicle = load_any_vehicle(p["vehicle_file"] or None)
        self.bogie: BogieMaster | None = None
        if isinstance(vehicle, Bogie):
            self._init_bogie(p, vehicle)
            return
        self.vehicle = vehicle
        self.h = float(p["communication_step"])
        self.steps = max(1, round(p["duration"] / self.h))
        self.p = p
        self.executor_kind = p["executor"]
        self.wheel_inside = p["coupling"] == "wheel"
        self.propagate = hold_propagator(self.vehicle, self.h, self.wheel_inside)
        self._wheel: dict[float, list[float | None]] = {}  # stamp -> [z_u, v_u]
        self._forces: dict[float, float] = {}
        self._rails: dict[float, float] = {}
        self.state: np.ndarray | None = None
        self.force = 0.0
        self.wheel_state: list[float | None] = [None, None]
        self.k = 0
        self.rows: list[tuple[float, float, float, float]] = []
        self.done = False
        self.failure = ""
        self.recorder = _Recorder(self.vehicle.static_load, MAX_FORCE_RATIO, MAX_SEPARATION)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        if self.wheel_inside:
            self.pub = self.create_publisher(WrenchStamped, "static_load_stamped", qos)
            self.create_subscription(PointStamped, "wheel_displacement", self._on_z, qos)
            self.create_subscription(TwistStamped, "wheel_velocity", self._on_v, qos)
        else:
            self.pub = self.create_publisher(PointStamped, "wheel_displacement", qos)
        self.create_subscription(WrenchStamped, "contact_force", self._on_force, qos)
        self.create_subscription(PointStamped, "rail_displacement", self._on_rail, qos)
        self._started = time.monotonic()
        self._last_send = time.monotonic()
        self.create_timer(0.2, self._watchdog)
        self.get_logger().info(
            f"vehicle_node: quarter vehicle, static load {self.vehicle.static_load:.1f} N, "
            f"H = {self.h:g} s, {self.steps} steps; waiting for track_node"
        )

    def _init_bogie(self, p: dict[str, Any], bogie: Bogie) -> None:
        self.p, self.executor_kind, self.done, self.failure = p, p["executor"], False, ""
        self.bogie = BogieMaster(self, p, bogie)
        self._started = time.monotonic()
        self.create_timer(0.2, self._watchdog)
        self.get_logger().info(
            f"vehicle_node: bogie, wheelbase {bogie.wheelbase:g} m, static wheel loads "
            f"{bogie.static_load:.1f} N, H = {self.bogie.h:g} s, {self.bogie.steps} steps; "
            "waiting for a track_node with wheel_offsets [0.0, "
            f"{bogie.wheelbase:g}] (wheel coupling)"
        )

    # The spin loop's interface (runtime.run): all work is done in the callbacks.
    def busy(self) -> bool:
        """No queued work: the callbacks do it all."""
        return False

    def work(self) -> None:
        """Nothing to do between callbacks."""

    def _send(self, t: float, value: float) -> None:
        """Send the wheel displacement (displacement) or the wheel load (wheel) at t."""
        header = Header(stamp=conv.seconds_to_stamp(t), frame_id="rail")
        if self.wheel_inside:
            msg = conv.load_wrench(header, value)
        else:
            x = self.p["start_position"] + self.p["speed"] * t
            msg = conv.displacement_point(header, x, value)
        self.pub.publish(msg)
        self._last_send = time.monotonic()

    def _on_z(self, msg: Any) -> None:
        key = conv.stamp_key(msg.header.stamp)
        self._wheel.setdefault(key, [None, None])[0] = conv.down_from_z_up(msg.point.z)
        self._try_advance(key)

    def _on_v(self, msg: Any) -> None:
        key = conv.stamp_key(msg.header.stamp)
        self._wheel.setdefault(key, [None, None])[1] = conv.down_from_z_up(msg.twist.linear.z)
        self._try_advance(key)

    def fail(self, what: str) -> None:
        """Stop with a failure: ``what`` is the one line printed, exit status 1."""
        self._fail(what)

    def _fail(self, what: str) -> None:
        self.failure = what
        self.get_logger().error(what)
        self.done = True

    def _watchdog(self) -> None:
        if self.done:
            return
        now = time.monotonic()
        if self.bogie is not None:
            self._watch_bogie(now)
            return
        if self.state is None:
            if now - self._started > self.p["track_timeout"]:
                self._fail(
                    f"no track_node answered within track_timeout = {self.p['track_timeout']:g}"
                    f" s (is a track_node running in lockstep mode, "
                    f"{'wheel' if self.wheel_inside else 'displacement'} coupling, "
                    "on this ROS_DOMAIN_ID and namespace?)"
                )
            elif self.pub.get_subscription_count() > 0:
                # Ask for the state at t = 0 (zero steps: the track changes nothing).
                self._send(0.0, self.vehicle.static_load if self.wheel_inside else 0.0)
            return
        waited = now - self._last_send
        if waited > self.p["response_timeout"]:
            self._fail(f"no answer from track_node for {waited:.1f} s (response_timeout)")

    def _watch_bogie(self, now: float) -> None:
        b = self.bogie
        if not b.started:
            if now - self._started > self.p["track_timeout"]:
                self._fail(
                    f"no track_node answered within track_timeout = {self.p['track_timeout']:g}"
                    " s (is a track_node running in lockstep mode, wheel coupling, with "
                    "wheel_offsets [0.0, wheelbase], on this ROS_DOMAIN_ID and namespace?)"
                )
            elif b.ready_to_ask():
                b.ask_start()
            return
        waited = now - b.last_send
        if waited > self.p["response_timeout"]:
            self._fail(f"no answer from track_node for {waited:.1f} s (response_timeout)")

    def _on_rail(self, msg: Any) -> None:
        key = conv.stamp_key(msg.header.stamp)
        self._rails[key] = conv.down_from_z_up(msg.point.z)
        self._try_advance(key)

    def _on_force(self, msg: Any) -> None:
        key = conv.stamp_key(msg.header.stamp)
        self._forces[key] = msg.wrench.force.z
        self._try_advance(key)

    def _try_advance(self, t: float) -> None:
        """Take the track's answer at t once every part of it has arrived."""
        if self.done or t not in self._forces or t not in self._rails:
            return
        wheel = self._wheel.get(t, [None, None])
        if self.wheel_inside and None in wheel:
            return
        if self.state is None:
            if abs(t) > 1e-12:
                return
            # The track's state at t = 0: start the vehicle on it.
            if self.wheel_inside:
                z_u = wheel[0]
            elif self.p["initial_state"] == "preloaded":
                delta = (self.vehicle.static_load / self.p["hertz_constant"]) ** (2 / 3)
                z_u = self._rails[t] + delta
            else:
                z_u = 0.0
            self.state = static_state(self.vehicle, z_u, self.wheel_inside)
            self.get_logger().info("vehicle_node: track_node answered; running")
        elif abs(t - self.k * self.h) > 1e-9:
            return  # not the answer to the last request
        self.force = self._forces.pop(t)
        rail = self._rails.pop(t)
        self.wheel_state = self._wheel.pop(t, wheel)
        z_s = float(self.state[0])
        z_u = self.wheel_state[0] if self.wheel_inside else float(self.state[2])
        if self.k > 0 and (
            self.recorder.check(t, [self.force], [rail - z_u], z_u, z_s)
            or self.recorder.contact(t, self.force <= 0.0)
        ):
            self._fail(
                f"the coupling diverged at t = {t:.6g} s: {self.recorder.reason} "
                f"(communication_step {self.h:g} s; a smaller step or coupling:=wheel is "
                "stable)"
            )
            return
        self.rows.append((t, self.force, z_u, z_s))
        if self.k >= self.steps:
            self.done = True
            return
        self._step()

    def _step(self) -> None:
        self.k += 1
        if self.wheel_inside:
            z_u, v_u = self.wheel_state
            self.state = self.propagate(self.state, np.array([1.0, z_u, v_u]))
            z_s, v_s = self.state
            full = np.array([z_s, v_s, z_u, v_u])
            load = self.vehicle.unsprung_mass * self.vehicle.gravity
            load += self.vehicle.suspension_force(full)
            if not (math.isfinite(load) and load >= 0.0):
                self._fail(f"the coupling diverged at t = {self.k * self.h:.6g} s: load on "
                           f"the wheel {load:.4g} N is not finite and >= 0")  # fmt: skip
                return
            self._send(self.k * self.h, load)
        else:
            self.state = self.propagate(self.state, np.array([1.0, self.force]))
            self._send(self.k * self.h, float(self.state[2]))

    def finish(self, interrupted: bool) -> int:
        """Write the CSV (whatever was run, also when stopped early); the exit status."""
        log = self.get_logger()
        out = self.p["output_file"]
        rows = self.rows if self.bogie is None else self.bogie.rows
        if out and rows:
            path = Path(out).resolve()
            header = "time_s,contact_force_n,wheel_displacement_m,sprung_displacement_m"
            np.savetxt(path, np.array(rows), delimiter=",",
                       header=header if self.bogie is None else BOGIE_HEADER)  # fmt: skip
            log.info(f"vehicle_node: wrote {len(rows)} rows to {path}")
        if self.failure:
            print(f"vehicle_node: error: {self.failure}", file=sys.stderr)
            return 1
        if interrupted:
            k, h = (self.k, self.h) if self.bogie is None else (self.bogie.k, self.bogie.h)
            log.info(f"vehicle_node: stopped at t = {k * h:.6g} s")
        else:
            log.info(f"vehicle_node: done, {len(rows)} samples")
        return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ros2 run wheelrail_ros vehicle_node``; exits 0 after ``duration``."""
    text = usage(
        "vehicle_node",
        "An example quarter vehicle, the co-simulation master of a lockstep track_node.",
        PARAMETERS,
    )
    return run("vehicle_node", argv, VehicleNode, text)


if __name__ == "__main__":
    raise SystemExit(main())
