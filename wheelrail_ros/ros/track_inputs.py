"""track_node's inputs: every message checked, and lockstep's per-wheel messages gathered.

A mixin of :class:`~wheelrail_ros.ros.track_node.TrackNode` (kept apart so that each
module stays readable): bad values are logged (once a second per kind), counted in
``/diagnostics`` and ignored; in lockstep mode the driving messages of every wheel
go through :class:`~wheelrail_ros.ros.lockstep.StepGatherer`, which says when a step
is complete.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped, WrenchStamped
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from . import conversions as conv
from .track_parameters import PARAMETERS

_TOPICS = {"position": "wheel_position", "load": "static_load_stamped",
           "displacement": "wheel_displacement"}  # fmt: skip


class TrackInputs:
    """The input callbacks of TrackNode (which provides the state they change)."""

    # Provided by TrackNode.
    wheels: Any
    gatherer: Any
    mode: str
    varying: bool
    stepper: Any
    _speed: float
    _stamped_position: np.ndarray
    position_tolerance: float
    _counts: dict[str, int]
    _logged: dict[str, float]
    _last_problem: str
    _roughness: np.ndarray
    _static_load: np.ndarray
    _wheel_in: np.ndarray
    _last_position: np.ndarray
    _syncing: bool

    def _name(self, i: int, topic: str) -> str:
        return topic if self.wheels.n == 1 else f"wheel_{i}/{topic}"

    # -- inputs ----------------------------------------------------------------------
    def _warn(self, kind: str, what: str) -> None:
        # At most one log line a second per kind of problem, so a faulty publisher
        # cannot flood the log and one problem cannot hide another.
        now = time.monotonic()
        if now - self._logged.get(kind, -math.inf) >= 1.0:
            self._logged[kind] = now
            self.get_logger().warning(what)

    def _reject(self, kind: str, what: str) -> None:
        self._counts["rejected"] += 1
        self._last_problem = what
        self._warn(kind, what)

    def _on_roughness(self, msg: Float64, i: int) -> None:
        if not math.isfinite(msg.data):
            self._reject("roughness", f"{self._name(i, 'roughness')} {msg.data!r} is not "
                         "finite: ignored")  # fmt: skip
            return
        self._roughness[i] = conv.roughness_from_elevation(msg.data)

    def _on_static_load(self, msg: Float64, i: int) -> None:
        name = self._name(i, "static_load")
        if not math.isfinite(msg.data) or msg.data < 0.0:
            self._reject("static_load", f"{name} {msg.data!r} N must be finite and >= 0: ignored")
            return
        if msg.data > PARAMETERS["static_load"][3][1]:
            self._reject("static_load", f"{name} {msg.data!r} N is too large: ignored")
            return
        self._static_load[i] = msg.data
        if self.wheels.n > 1:  # one wheel's load: the parameter stays every wheel's default
            self.wheels.set_parameters(self.wheels.wheel.mass, self._static_load,
                                       self.wheels.contact.hertz_constant)  # fmt: skip
            return
        # Keep the parameter in step with the topic (ros2 param get shows the load).
        self._syncing = True
        try:
            self.set_parameters([Parameter("static_load", value=float(msg.data))])
        finally:
            self._syncing = False

    def _on_static_load_stamped(self, msg: WrenchStamped, i: int) -> None:
        load = conv.load_from_wrench(msg)
        if not math.isfinite(load) or load < 0.0:
            self._reject(
                "static_load",
                f"{self._name(i, 'static_load_stamped')} force.z = {-load!r} N must be <= 0: "
                "ignored",
            )
            return
        if self.mode == "lockstep":
            self._gather(conv.stamp_seconds(msg.header.stamp), i, "load", load)
        else:
            self._static_load[i] = load

    def _check_position(self, x: float, t: float | None, i: int) -> bool:
        name = self._name(i, "wheel_position")
        if not math.isfinite(x):
            self._reject("position", f"{name} x = {x!r} is not finite: ignored")
            return False
        if self.varying:  # the contact point moves only with an accepted step (_move)
            return True
        last = self._last_position[i]
        if x < last:
            self._reject("backwards", f"{name} x = {x:.6g} m goes backwards (last {last:.6g}"
                         " m): ignored")  # fmt: skip
            return False
        self._last_position[i] = x
        w = self.wheels
        expected = w.start - w.offsets[i] + w.speed * (w.time if t is None else t)
        if abs(x - expected) > self.position_tolerance:
            self._counts["speed_mismatch"] += 1
            self._last_problem = (
                f"{name} {x:.6g} m, the track expects {expected:.6g} m at "
                f"{w.speed:g} m/s: speed mismatch with the Green matrix"
            )
            self._warn("speed", self._last_problem)
        return True

    def _on_position(self, msg: PointStamped, i: int) -> None:
        lockstep = self.mode == "lockstep" and self.wheels.coupling == "wheel"
        t = conv.stamp_seconds(msg.header.stamp) if lockstep else None
        if lockstep and not self._acceptable(t):
            return
        if not self._check_position(msg.point.x, t, i):
            return
        if lockstep:
            self._gather(t, i, "position", msg.point.x)
        elif self.varying:
            self._speed_from(conv.stamp_seconds(msg.header.stamp), msg.point.x, i)

    def _speed_from(self, t: float, x: float, i: int) -> None:
        """Timer mode, varying speed: the speed held is that between two stamped positions."""
        t0, x0 = self._stamped_position[i]
        if math.isfinite(t0) and t <= t0:
            self._reject("stamp", f"{self._name(i, 'wheel_position')} stamped t = {t:.9g} s "
                         f"is not after the previous one ({t0:.9g} s): ignored")  # fmt: skip
            return
        self._stamped_position[i] = t, x
        if not math.isfinite(t0):
            return
        v = (x - x0) / (t - t0)
        lo, hi = self.stepper.speed_range
        if not (lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9)):
            self._counts["speed_out_of_range"] += 1
            self._reject("speed_range", f"{self._name(i, 'wheel_position')} gives {v:.6g} "
                         f"m/s, outside speed_min, speed_max = [{lo:g}, {hi:g}] m/s: "
                         "ignored")  # fmt: skip
            return
        self._speed = v

    def _on_wheel_displacement(self, msg: PointStamped, i: int) -> None:
        z = msg.point.z
        if not math.isfinite(z):
            self._reject("wheel_displacement",
                         f"{self._name(i, 'wheel_displacement')} z = {z!r} is not finite: "
                         "ignored")  # fmt: skip
            return
        if self.mode == "lockstep":
            self._gather(conv.stamp_seconds(msg.header.stamp), i, "displacement",
                         conv.down_from_z_up(z))  # fmt: skip
        else:
            self._wheel_in[i] = conv.down_from_z_up(z)

    # -- lockstep: per-wheel messages to whole steps -------------------------------------
    def _gather(self, t: float, i: int, kind: str, value: float) -> None:
        if not self._acceptable(t):
            return
        out = self.gatherer.add(t, i, kind, value, time.monotonic())
        self._report_dropped(out.dropped)
        if out.late:
            self._reject("late", f"{self._name(i, _TOPICS[kind])} stamped t = {t:.9g}"
                         " s arrived after its step: ignored")  # fmt: skip
        elif out.alone:
            self._request(t, None, None)
        elif out.step is not None:
            step = out.step
            wheel = np.array(step.value("displacement"))
            load = np.array(step.value("load"))
            lead = self._lead_from(step.t, np.array(step.value("position")))
            if lead is False:
                return
            self._request(step.t, None if np.isnan(wheel).all() else wheel,
                          None if np.isnan(load).all() else load, lead)  # fmt: skip

    def _lead_from(self, t: float, x: np.ndarray) -> float | None | bool:
        """Return the leading contact point of the wheels' positions (None: none; False: refused).

        Only with a varying speed; the wheels must agree within position_tolerance.
        """
        given = ~np.isnan(x)
        if not self.varying or not given.any():
            return None
        leads = x[given] + self.wheels.offsets[given]
        if np.ptp(leads) > self.position_tolerance:
            self._counts["speed_mismatch"] += 1
            self._reject("positions", f"the step to t = {t:.9g} s: the wheel positions give "
                         f"leading contact points {np.ptp(leads):.6g} m apart, more than "
                         f"position_tolerance = {self.position_tolerance:g} m: "
                         "ignored")  # fmt: skip
            return False
        return float(leads[0])

    def _report_dropped(self, dropped: list[Any]) -> None:
        for d in dropped:
            self._counts["incomplete_steps"] += 1
            missing = ", ".join(f"wheel_{i}" for i in d.missing)
            self._last_problem = (f"lockstep step to t = {d.t:.9g} s dropped, no message from "
                                  f"{missing}: {d.reason}")  # fmt: skip
            # Throttled per cause: a timeout is not hidden by a superseded step.
            self._warn("incomplete " + d.reason.split()[0], self._last_problem)

    def _expire_steps(self) -> None:
        self._report_dropped(self.gatherer.expire(time.monotonic()))
