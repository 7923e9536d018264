"""vehicle_node's bogie: the bogie example driving a 2-wheel track_node in lockstep.

With ``vehicle_file: bogie`` (or a YAML file with a ``bogie:`` mapping) vehicle_node
is the master of a track_node with ``wheel_offsets: [0.0, L]`` (L the wheelbase),
in wheel coupling (the track owns the wheels: the stable choice, docs/coupling.md),
Gauss-Seidel order, the exchange of :mod:`wheelrail_ros.model.bogie_coupling`:

every communication step H the frame (:mod:`wheelrail_ros.model.bogie`, bounce and
pitch, a primary suspension per wheel) advances over H with the wheels'
displacements and velocities held; the master then sends each wheel's load
``M_u g + F_i`` on ``wheel_<i>/static_load_stamped`` (``force.z = -load``) stamped
with the new time, and waits for ``wheel_<i>/contact_force``,
``wheel_<i>/rail_displacement``, ``wheel_<i>/wheel_displacement`` and
``wheel_<i>/wheel_velocity`` of both wheels with that stamp. The track ramps each
wheel's load linearly over its sub-steps (at H = dt that is the load held, as in
:func:`~wheelrail_ros.model.bogie_coupling.cosimulate_bogie`). Divergence: the
criteria of the FMI master over both wheels, checked at the communication points.
It writes ``t, force_0, force_1, z_u0, z_u1, z_b, theta`` (SI, downward positive).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from ..model.bogie import N_WHEELS, Bogie, bogie_hold_propagator, static_state
from ..model.coupling import MAX_FORCE_RATIO, MAX_SEPARATION, _Recorder
from . import conversions as conv

HEADER = "time_s,force_0_n,force_1_n,wheel_0_displacement_m,wheel_1_displacement_m," \
    "frame_bounce_m,frame_pitch_rad"  # fmt: skip
_FIELDS = ("force", "rail", "z", "v")


class BogieMaster:
    """The bogie side of the exchange, run by a VehicleNode (``node``)."""

    def __init__(self, node: Any, p: dict[str, Any], bogie: Bogie) -> None:
        if p["coupling"] != "wheel":
            raise ValueError(
                "vehicle_node drives a bogie in wheel coupling only (coupling:=wheel, the "
                "track owns the wheels); displacement coupling over ROS: docs/ros.md"
            )
        self.node, self.p, self.bogie = node, p, bogie
        self.h = float(p["communication_step"])
        self.steps = max(1, round(p["duration"] / self.h))
        self.propagate = bogie_hold_propagator(bogie, self.h, wheel_inside=True)
        self.answers: dict[float, list[dict[str, float]]] = {}
        self.frame: np.ndarray | None = None
        self.z_u = self.v_u = np.zeros(N_WHEELS)
        self.k = 0
        self.rows: list[tuple[float, ...]] = []
        self.recorder = _Recorder(bogie.static_load, MAX_FORCE_RATIO, MAX_SEPARATION)
        self.last_send = time.monotonic()
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = []
        for i in range(N_WHEELS):
            pre = f"wheel_{i}/"
            self.pubs.append(node.create_publisher(WrenchStamped, pre + "static_load_stamped",
                                                   qos))  # fmt: skip
            for kind, topic, field in ((WrenchStamped, "contact_force", "force"),
                                       (PointStamped, "rail_displacement", "rail"),
                                       (PointStamped, "wheel_displacement", "z"),
                                       (TwistStamped, "wheel_velocity", "v")):  # fmt: skip
                callback = lambda m, i=i, f=field: self._on(m, i, f)  # noqa: E731
                node.create_subscription(kind, pre + topic, callback, qos)

    @property
    def started(self) -> bool:
        """Whether the track has answered the request for t = 0."""
        return self.frame is not None

    def ready_to_ask(self) -> bool:
        """Whether both wheels' load topics have the track as a subscriber."""
        return all(pub.get_subscription_count() > 0 for pub in self.pubs)

    def send(self, t: float, loads: np.ndarray) -> None:
        """Send both wheels' loads stamped t."""
        header = Header(stamp=conv.seconds_to_stamp(t), frame_id="rail")
        for pub, load in zip(self.pubs, loads, strict=True):
            pub.publish(conv.load_wrench(header, float(load)))
        self.last_send = time.monotonic()

    def ask_start(self) -> None:
        """Ask for the track's state at t = 0 (zero steps: the track changes nothing)."""
        self.send(0.0, self.bogie.static_loads)

    def _on(self, msg: Any, i: int, field: str) -> None:
        key = conv.stamp_key(msg.header.stamp)
        if field == "force":
            value = msg.wrench.force.z
        elif field == "v":
            value = conv.down_from_z_up(msg.twist.linear.z)
        else:
            value = conv.down_from_z_up(msg.point.z)
        self.answers.setdefault(key, [{} for _ in range(N_WHEELS)])[i][field] = value
        self._try_advance(key)

    def _try_advance(self, t: float) -> None:
        node = self.node
        answer = self.answers.get(t)
        if node.done or answer is None or any(len(a) < len(_FIELDS) for a in answer):
            return
        if self.frame is None:
            if abs(t) > 1e-12:
                return
        elif abs(t - self.k * self.h) > 1e-9:
            return  # not the answer to the last request
        del self.answers[t]
        force, rail, z_u, v_u = (np.array([a[f] for a in answer]) for f in _FIELDS)
        self.z_u, self.v_u = z_u, v_u
        if self.frame is None:
            self.frame = static_state(self.bogie, z_u, wheel_inside=True)
            node.get_logger().info("vehicle_node: track_node answered for both wheels; running")
        elif self.recorder.check(t, force, rail - z_u, *self.frame, *z_u, *v_u) or \
                self.recorder.contact(t, bool(np.any(force <= 0.0))):  # fmt: skip
            node.fail(f"the coupling diverged at t = {t:.6g} s: {self.recorder.reason} "
                      f"(communication_step {self.h:g} s)")  # fmt: skip
            return
        self.rows.append((t, *force, *z_u, self.frame[0], self.frame[2]))
        if self.k >= self.steps:
            node.done = True
            return
        self._step()

    def _step(self) -> None:
        self.k += 1
        u = np.array([1.0, self.z_u[0], self.v_u[0], self.z_u[1], self.v_u[1]])
        self.frame = self.propagate(self.frame, u)
        loads = self.bogie.wheel_loads(self.frame, self.z_u, self.v_u)
        if not all(math.isfinite(v) and v >= 0.0 for v in loads):
            self.node.fail(f"the coupling diverged at t = {self.k * self.h:.6g} s: load on a "
                           f"wheel {np.min(loads):.4g} N is not finite and >= 0")  # fmt: skip
            return
        self.send(self.k * self.h, loads)
