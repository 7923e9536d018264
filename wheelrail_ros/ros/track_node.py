"""ROS 2 node ``track_node``: the wheel/rail contact integration, one step per tick.

A thin adapter over :class:`wheelrail_ros.model.stepper.Stepper`. Conventions at the
boundary (REP 103: z up, SI; every sign flip is in :mod:`wheelrail_ros.ros.conversions`):
the package computes with vertical quantities positive downward (docs/model.md,
section 3); every message carries them with z up:

- ``roughness`` (std_msgs/Float64): the rail-surface elevation at the contact
  point, m, z up, so a dip is negative; internally ``z_r = -data``.
- ``wheel_displacement`` (geometry_msgs/PointStamped): ``point.z`` is the
  wheel's vertical displacement, m, z up (``z_w = -point.z``); ``point.x`` the
  contact position along the track, m. An input in displacement coupling, an
  output in wheel coupling.
- ``rail_displacement`` (PointStamped): ``point.z = -w``, the rail at the
  contact point, m, z up; ``point.x`` the contact position.
- ``contact_force`` (geometry_msgs/WrenchStamped): the contact force acting on
  the wheel, ``force.z = P >= 0`` N (the rail pushes the wheel up); the rail
  receives ``-P`` along z.
- ``static_load`` (std_msgs/Float64): the static wheel load P0, N, >= 0 (a
  downward load on the rail, the magnitude of the weight).
- ``static_load_stamped`` (geometry_msgs/WrenchStamped, wheel coupling): the load
  on the wheel from a vehicle model, ``force.z = -P0`` (it pushes the wheel down);
  in lockstep mode its stamp is the time to advance to, and P0 is interpolated
  linearly over the sub-steps from the previous value.
- ``wheel_velocity`` (geometry_msgs/TwistStamped, out in wheel coupling):
  ``twist.linear.z`` the wheel's vertical velocity, m/s, z up; ``linear.x`` = V.
- ``wheel_position`` (PointStamped): ``point.x`` the wheel position along the
  track, m. It checks that the vehicle runs at the Green matrix's speed and, in
  lockstep mode with wheel coupling, its stamp is the time to advance to.

Stepping modes:

``timer``
    A timer at ``tick_rate`` Hz; each tick advances ``steps_per_tick`` steps on
    the latest inputs (held), or, with ``use_sim_time``, the steps that cover
    the ``/clock`` advance since the previous ``/clock`` message (from t = 0; the
    node subscribes to ``/clock`` itself, one advance per message, whatever the
    jump, at most 10 s of simulated time per message). A clock that jumps back (a simulator
    reset, a looping bag) is followed from its new value with a warning: the
    simulation keeps its state and advances again as the clock advances.
    Switching ``use_sim_time`` at runtime restarts the count from the new clock.
``lockstep``
    Each stamped driving message (``wheel_position`` in wheel coupling,
    ``wheel_displacement`` in displacement coupling) advances the simulation to
    its stamp (simulated time, s, from 0), then the outputs are published
    stamped with the simulated time. Roughness and static load are held from
    their latest messages; the wheel displacement is interpolated linearly over
    the sub-steps from the previous driving message to the new one. A request
    more than ``max_lockstep_advance`` ahead is rejected (logged, counted); long
    advances are done in chunks between which the executor runs, so that
    parameters, diagnostics and shutdown stay responsive.

Several wheels (``wheel_offsets``, N > 1 offsets behind the leading wheel, m): the
wheels are coupled through the track (:class:`~wheelrail_ros.model.vehicle_stepper.VehicleStepper`
on the cross Green matrices of the offsets), every topic above exists per wheel under
``wheel_<i>/`` (``wheel_0/contact_force``, ...), and in lockstep a step is advanced
when every wheel's driving message with the same stamp has arrived
(:mod:`wheelrail_ros.ros.lockstep`; docs/ros.md). One wheel (``[0.0]``, the
default) keeps the topics above, unprefixed.

The irregularity profile (``irregularity_profile``, a CSV of x, z_r with z_r
positive for a dip, as everywhere in the package files) is evaluated at every
sub-step from the contact position and added to the ``roughness`` input.
"""

from __future__ import annotations

import collections
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Float64MultiArray, Header

from ..model.excitation import ExcitationError, Profile
from ..model.parameters import ParameterError
from . import batch
from . import conversions as conv
from .lockstep import StepGatherer
from .runtime import StartupError, check_value, declare_parameters, run, usage
from .track_inputs import TrackInputs
from .track_parameters import MODES, PARAMETERS
from .track_setup import build_wheels
from .track_status import diagnostics_message, status_line
from .wheels import topic_prefixes

__all__ = ["MODES", "PARAMETERS", "StartupError", "TrackNode", "main"]

MAX_STEPS_PER_TICK = 400_000  # 10 s at 25 us: a bound on one /clock jump
WORK_BUDGET_S = 0.3  # compute between two turns of the executor
CHUNK_S = 0.05  # target compute time of one stepper call


class _Job:
    """An advance of n steps, done in chunks; inputs ramp linearly over all n.

    ``wheel`` and ``load`` are per-wheel targets at the end (None: all held; NaN: that
    wheel's held); ``lead`` the leading contact point at the start and the end (a
    varying speed; None: the matrix's constant speed).
    """

    __slots__ = ("n", "done", "wheel", "load", "lead", "lockstep", "batch")  # batch: Batch

    def __init__(self, n: int, wheel: Any, load: Any, lockstep: bool,
                 lead: tuple[float, float] | None = None, batch: Any = None) -> None:  # fmt: skip
        self.n, self.done = n, 0
        self.wheel, self.load, self.lead = wheel, load, lead
        self.lockstep = lockstep
        self.batch = batch  # the rows of a lockstep_batch (ros/batch.py)


def _held(current: np.ndarray, target: Any) -> np.ndarray:
    """Return the per-wheel target, NaN (or None) meaning: keep the current value."""
    if target is None:
        return current
    return np.where(np.isnan(target), current, target)


class TrackNode(TrackInputs, Node):
    """The track: takes roughness or wheel motion in, publishes contact force."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("track_node", **kwargs)
        p = declare_parameters(self, PARAMETERS)
        self.wheels = build_wheels(p, self.get_logger())
        self.stepper = self.wheels.stepper
        n = self.wheels.n
        self.varying = self.wheels.varying
        self._lead_end = self.wheels.lead_position  # at the end of the queued work
        self._speed = self.wheels.current_speed  # held between position messages
        self._stamped_position = np.full((n, 2), np.nan)  # timer mode: last (t, x) per wheel
        self.profile = self._load_profile(p["irregularity_profile"])
        self.mode = p["stepping_mode"]
        self.executor_kind = p["executor"]
        self.frame_id = p["frame_id"]
        self.hardware_id = p["hardware_id"]
        self.position_tolerance = p["position_tolerance"]
        self.steps_per_tick = int(p["steps_per_tick"])
        self.max_advance = float(p["max_lockstep_advance"])
        try:
            self.gatherer = StepGatherer(n, self.wheels.coupling, p["lockstep_trigger"],
                                         p["lockstep_timeout"])  # fmt: skip
        except ValueError as exc:
            raise StartupError(f"parameter {exc}") from None
        self.done = False
        self._roughness = np.zeros(n)  # internal z_r, m, downward positive (a dip)
        self._static_load = self.wheels.static_loads.copy()
        self._wheel_in = self.wheels.wheel_displacement  # displacement coupling
        self._last_position = np.full(n, -math.inf)
        self._counts = {"rejected": 0, "speed_mismatch": 0, "beyond_horizon": 0,
                        "clock_jumps_back": 0, "incomplete_steps": 0,
                        "speed_out_of_range": 0}  # fmt: skip
        self._last_problem = ""
        self._sim_advanced = 0.0
        self._cpu = 0.0
        self._wall0 = time.monotonic()
        self._status = [0.0, time.monotonic()]  # simulated s since the last line, wall t0
        self._logged: dict[str, float] = {}
        self._jobs: collections.deque[_Job] = collections.deque()
        self._queued = 0  # steps in self._jobs not yet done
        self._chunk = 2000  # steps per stepper call, adapted to CHUNK_S
        self._syncing = False
        # With use_sim_time the simulation follows /clock from 0 (its value until the
        # first message); a change of use_sim_time restarts the count from the new clock.
        self._last_clock = 0.0
        self._clock_restart = False
        self._remainder = 0.0
        self._halted = ""

        # Inputs: reliable and deep, so a lockstep master's requests are neither lost
        # nor reordered; outputs: reliable, keep last 10. One set per wheel.
        qin = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        qout = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_force, self.pub_rail, self.pub_wheel, self.pub_wheel_velocity = [], [], [], []
        sub = self.create_subscription
        for i, pre in enumerate(topic_prefixes(n)):
            sub(Float64, pre + "roughness", lambda m, i=i: self._on_roughness(m, i), qin)
            sub(Float64, pre + "static_load", lambda m, i=i: self._on_static_load(m, i), qin)
            sub(PointStamped, pre + "wheel_position", lambda m, i=i: self._on_position(m, i),
                qin)  # fmt: skip
            self.pub_force.append(self.create_publisher(WrenchStamped, pre + "contact_force",
                                                        qout))  # fmt: skip
            self.pub_rail.append(self.create_publisher(PointStamped, pre + "rail_displacement",
                                                       qout))  # fmt: skip
            if self.wheels.coupling == "displacement":
                sub(PointStamped, pre + "wheel_displacement",
                    lambda m, i=i: self._on_wheel_displacement(m, i), qin)  # fmt: skip
            else:
                sub(WrenchStamped, pre + "static_load_stamped",
                    lambda m, i=i: self._on_static_load_stamped(m, i), qin)  # fmt: skip
                self.pub_wheel.append(
                    self.create_publisher(PointStamped, pre + "wheel_displacement", qout))
                self.pub_wheel_velocity.append(
                    self.create_publisher(TwistStamped, pre + "wheel_velocity", qout))
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        if self.mode == "lockstep":
            sub(Float64MultiArray, "lockstep_batch", self._on_batch, qin)
            self.pub_batch = self.create_publisher(Float64MultiArray, "contact_force_batch", qout)
        self._timer = None
        if self.mode == "timer":
            self._timer = self.create_timer(1.0 / p["tick_rate"], self._on_tick)
        # Diagnostics and the status line run on wall time, whatever the ROS clock does.
        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p["diagnostics_period"], self._publish_diagnostics, clock=steady)
        if self.mode == "timer":
            # With use_sim_time the node steps on /clock itself: rcl timers stay silent
            # after a clock that jumps back, until it passes its old maximum.
            clock_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
            self.create_subscription(Clock, "/clock", self._on_clock, clock_qos)
        else:
            self.create_timer(0.25, self._expire_steps, clock=steady)
        if p["status_period"] > 0:
            self.create_timer(p["status_period"], self._log_status, clock=steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        rows, lags = self.wheels.shape
        wheels = "" if n == 1 else f", {n} wheels at {[float(a) for a in self.wheels.offsets]} m"
        speed = f"V = {self.wheels.speed:g} m/s"
        if self.varying:
            speed += " at t = 0, varying in [{:g}, {:g}] m/s".format(*self.stepper.speed_range)
        self.get_logger().info(
            f"{self.get_fully_qualified_name()} ready: {self.mode} mode, "
            f"{self.wheels.coupling} coupling, {speed}, "
            f"dt = {self.wheels.dt:g} s, {rows} x {lags} Green matrix{wheels}"
        )

    # -- set-up ----------------------------------------------------------------------
    def _load_profile(self, path: str) -> Profile | None:
        if not path:
            return None
        profile = Profile.from_csv(path)
        self.get_logger().info(
            f"irregularity profile {path}: {len(profile.x)} samples over "
            f"[{profile.x[0]:g}, {profile.x[-1]:g}] m"
        )
        return profile

    # -- stepping ----------------------------------------------------------------------
    def _steps_to(self, t: float) -> float:
        """Return the steps from the end of the queued work to simulated time t."""
        return t / self.wheels.dt - (self.wheels.n_steps + self._queued)

    def _acceptable(self, t: float) -> bool:
        w = self.wheels
        ahead = self._steps_to(t)
        queued_time = (w.n_steps + self._queued) * w.dt
        if not math.isfinite(t) or round(ahead) < 0:
            self._reject(
                "time",
                f"request for t = {t:.9g} s is before the simulated time "
                f"{queued_time:.9g} s: ignored",
            )
            return False
        if ahead * w.dt > self.max_advance:
            self._counts["beyond_horizon"] += 1
            self._reject(
                "horizon",
                f"request for t = {t:.9g} s is {ahead * w.dt:.6g} s ahead of the simulated "
                f"time {queued_time:.9g} s, more than max_lockstep_advance = "
                f"{self.max_advance:g} s (a wall-clock stamp?): ignored",
            )
            return False
        return True

    def _request(self, t: float, wheel: Any, load: Any, lead: float | None = None) -> None:
        """Queue a lockstep request: advance to t, then publish stamped t.

        ``lead``: the leading wheel's contact point at t (a varying speed; None: moved
        on at the speed held).
        """
        if not self._acceptable(t):
            return
        steps = self._steps_to(t)
        n = round(steps)
        if abs(steps - n) > 1e-6:
            self._last_problem = f"t = {t:.9g} s is not on the dt grid: rounded"
        span = None
        if self.varying and n > 0:
            span = self._move(n, lead, f"the step to t = {t:.9g} s")
            if span is None:
                return
        self._jobs.append(_Job(n, wheel, load, lockstep=True, lead=span))
        self._queued += n
        if len(self._jobs) == 1 and n <= self._chunk:
            self.work()  # a short request: answer it now (the lockstep round trip)

    def _on_batch(self, msg: Float64MultiArray) -> None:
        """Queue the rows of a lockstep_batch request (ros/batch.py); answer them at once."""
        w = self.wheels
        try:
            rows = batch.parse_request(msg, w.n, w.coupling)
            steps = np.round(rows[:, 0] / w.dt) - (w.n_steps + self._queued)
            if steps[0] < 1:
                raise batch.BatchError(
                    f"lockstep_batch starts at t = {rows[0, 0]:.9g} s, not after the simulated "
                    f"time {(w.n_steps + self._queued) * w.dt:.9g} s"
                )
            if np.any(np.diff(steps) < 1):
                raise batch.BatchError("lockstep_batch has two rows within one step dt")
            if steps[-1] * w.dt > self.max_advance:
                raise batch.BatchError(
                    f"lockstep_batch ends {steps[-1] * w.dt:.6g} s ahead of the simulated "
                    f"time, more than max_lockstep_advance = {self.max_advance:g} s"
                )
        except batch.BatchError as exc:
            self._reject("batch", f"{exc}: ignored")
            return
        n = int(steps[-1])
        span = None
        if self.varying:  # on at the speed held
            span = self._move(n, None, f"lockstep_batch to t = {rows[-1, 0]:.9g} s")
            if span is None:
                return
        last = rows[-1, 1:]
        job = _Job(n, last if w.coupling == "displacement" else None,
                   last if w.coupling == "wheel" else None, lockstep=True, lead=span,
                   batch=batch.Batch(rows, steps.astype(np.int64)))  # fmt: skip
        self._jobs.append(job)
        self._queued += n
        if len(self._jobs) == 1 and n <= self._chunk:
            self.work()  # answer it now, as a short single request

    def busy(self) -> bool:
        """Whether an advance is pending (the spin loop then polls without waiting)."""
        return bool(self._jobs)

    def work(self) -> None:
        """Do up to ~WORK_BUDGET_S of the queued advances; publish each finished one."""
        end = time.perf_counter() + WORK_BUDGET_S
        while self._jobs and time.perf_counter() < end:
            job = self._jobs[0]
            m = min(job.n - job.done, self._chunk)
            if m > 0 and not self._halted:
                self._advance_chunk(job, m)
            else:
                m = job.n - job.done
            job.done += m
            self._queued -= m
            if job.done >= job.n:
                self._jobs.popleft()
                # A request for the current time (n = 0) only re-publishes: inputs stay held.
                if job.n > 0:
                    self._wheel_in = _held(self._wheel_in, job.wheel)
                    self._static_load = _held(self._static_load, job.load)
                if job.batch is not None:
                    self.pub_batch.publish(batch.answer(job.batch.out, self.wheels.n))
                self._publish(None if job.lockstep else self.get_clock().now().to_msg())

    def _advance_chunk(self, job: _Job, m: int) -> None:
        w = self.wheels
        # Linear ramps over the whole job, whatever the chunking (the same numbers).
        frac = ((job.done + 1.0 + np.arange(m)) / job.n)[:, None]
        lead = None
        if job.lead is not None:
            lead = job.lead[0] + (job.lead[1] - job.lead[0]) * frac[:, 0]
            x = lead[:, None] - w.offsets[None, :]
        else:
            x = w.positions(m)
        try:
            zr = self._roughness[None, :] + (self.profile(x) if self.profile is not None
                                             else 0.0)  # fmt: skip
        except ExcitationError as exc:
            self._halted = f"{exc}; the simulation stops here"
            self.get_logger().error(self._halted)
            return
        wheel = None
        if w.coupling == "displacement":
            target = _held(self._wheel_in, job.wheel)
            wheel = self._wheel_in + (target - self._wheel_in) * frac
        load = _held(self._static_load, job.load)
        static_load = self._static_load + (load - self._static_load) * frac
        if job.batch is not None:  # piecewise linear through the rows
            held = self._wheel_in if w.coupling == "displacement" else self._static_load
            path = job.batch.inputs(held, job.done, m)
            wheel, static_load = (path, static_load) if wheel is not None else (None, path)
        cpu = time.perf_counter()
        out = w.advance(m, np.ascontiguousarray(np.broadcast_to(zr, (m, w.n))), static_load,
                        wheel, lead)  # fmt: skip
        if job.batch is not None:
            job.batch.collect(out, job.done, m)
        used = time.perf_counter() - cpu
        self._cpu += used
        self._sim_advanced += m * w.dt
        self._status[0] += m * w.dt
        if m >= 100:  # adapt the chunk to CHUNK_S of compute
            self._chunk = int(min(max(m * CHUNK_S / max(used, 1e-9), 1000), 1_000_000))

    def _on_clock(self, msg: Clock) -> None:
        if not self.get_parameter("use_sim_time").value:
            return
        now = conv.stamp_seconds(msg.clock)
        if self._clock_restart:
            n, self._remainder = 0, 0.0
            self._clock_restart = False
        elif now < self._last_clock:
            self._counts["clock_jumps_back"] += 1
            self._last_problem = (
                f"the clock jumped back from {self._last_clock:.6g} s to {now:.6g} s: "
                "the simulation keeps its state and follows the clock from here"
            )
            self._warn("clock_back", self._last_problem)
            n, self._remainder = 0, 0.0
        else:
            exact = (now - self._last_clock) / self.wheels.dt + self._remainder
            n = max(int(math.floor(exact + 1e-9)), 0)
            self._remainder = exact - n
        self._last_clock = now
        if n > MAX_STEPS_PER_TICK:
            self._warn(
                "clock",
                f"/clock jumped by {n * self.wheels.dt:.6g} s; advancing "
                f"{MAX_STEPS_PER_TICK * self.wheels.dt:.6g} s of it",
            )
            n, self._remainder = MAX_STEPS_PER_TICK, 0.0
        self._tick(n)

    def _on_tick(self) -> None:
        if not self.get_parameter("use_sim_time").value:
            self._tick(self.steps_per_tick)

    def _tick(self, n: int) -> None:
        if self.varying:  # at the speed held from the wheel_position messages
            span = None if n == 0 else self._move(n, None, "the tick")
            self._jobs.append(_Job(n, None, None, lockstep=False, lead=span))
        elif self._jobs:  # still busy with earlier ticks: do this one too, then publish
            self._jobs[-1].n += n
        else:
            self._jobs.append(_Job(n, None, None, lockstep=False))
        self._queued += n

    def _move(self, n: int, lead: float | None, what: str) -> tuple[float, float] | None:
        """Return the leading contact point's (start, end) over the next n queued steps.

        To ``lead`` if given, else on at the speed held; None (rejected, counted) when
        the speed that needs is outside [speed_min, speed_max].
        """
        x0 = self._lead_end
        x1 = x0 + self._speed * n * self.wheels.dt if lead is None else lead
        v = (x1 - x0) / (n * self.wheels.dt)
        lo, hi = self.stepper.speed_range
        if not (lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9)):
            self._counts["speed_out_of_range"] += 1
            self._reject("speed_range", f"{what} needs {v:.6g} m/s (from x = {x0:.6g} m to "
                         f"{x1:.6g} m in {n * self.wheels.dt:.6g} s), outside speed_min, "
                         f"speed_max = [{lo:g}, {hi:g}] m/s: ignored")  # fmt: skip
            return None
        self._lead_end, self._speed = x1, v
        return x0, x1

    # -- outputs -------------------------------------------------------------------------
    def _publish(self, stamp: Any | None) -> None:
        w = self.wheels
        if stamp is None:
            stamp = conv.seconds_to_stamp(w.time)
        header = Header(stamp=stamp, frame_id=self.frame_id)
        force, x, rail = w.force, w.position, w.rail_displacement
        # The forces first (what a master waits for); no message nobody listens to (each
        # costs tens of us of a lockstep round trip).
        for i, pub in enumerate(self.pub_force):
            pub.publish(conv.force_wrench(header, float(force[i])))
        for i, pub in enumerate(self.pub_rail):
            if pub.get_subscription_count():
                pub.publish(conv.displacement_point(header, float(x[i]), float(rail[i])))
        if self.pub_wheel:
            zw, vw = w.wheel_displacement, w.wheel_velocity
            for i, (pz, pv) in enumerate(zip(self.pub_wheel, self.pub_wheel_velocity,
                                             strict=True)):  # fmt: skip
                if pz.get_subscription_count():
                    pz.publish(conv.displacement_point(header, float(x[i]), float(zw[i])))
                if pv.get_subscription_count():
                    pv.publish(conv.velocity_twist(header, w.current_speed, float(vw[i])))

    def _log_status(self) -> None:
        advanced, t0 = self._status
        now = time.monotonic()
        self._status = [0.0, now]
        if advanced <= 0.0:
            return  # nothing happened (an idle lockstep node): stay quiet
        self.get_logger().info(status_line(self.wheels, advanced / max(now - t0, 1e-9)))

    def _publish_diagnostics(self) -> None:
        wall = time.monotonic() - self._wall0
        msg = diagnostics_message(self, wall)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)
        self._sim_advanced, self._cpu, self._wall0 = 0.0, 0.0, time.monotonic()
        self._last_problem = ""

    def _on_set_parameters(self, changes: list[Any]) -> SetParametersResult:
        # Validate everything first, then apply: a change is never half-applied.
        w = self.wheels
        values = {c.name: c.value for c in changes}
        try:
            for name, value in values.items():
                if name in PARAMETERS and not PARAMETERS[name][2]:
                    spec = PARAMETERS[name]
                    values[name] = check_value(name, value, spec[0], spec[3])
            loads = w.static_loads
            if "static_load" in values:
                loads = np.full(w.n, float(values["static_load"]))
            w.set_parameters(values.get("wheel_mass", w.wheel.mass), loads,
                             values.get("hertz_constant", w.contact.hertz_constant))  # fmt: skip
        except (ParameterError, ValueError, StartupError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if "static_load" in values:
            self._static_load = w.static_loads.copy()
        if "steps_per_tick" in values:
            self.steps_per_tick = int(values["steps_per_tick"])
        if "frame_id" in values:
            self.frame_id = str(values["frame_id"])
        if "hardware_id" in values:
            self.hardware_id = str(values["hardware_id"])
        if "position_tolerance" in values:
            self.position_tolerance = float(values["position_tolerance"])
        if "max_lockstep_advance" in values:
            self.max_advance = float(values["max_lockstep_advance"])
        if "lockstep_timeout" in values:
            self.gatherer.timeout = float(values["lockstep_timeout"])
        if "tick_rate" in values and self._timer is not None:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(1.0 / values["tick_rate"], self._on_tick)
        if "use_sim_time" in values:
            self._clock_restart = True  # count from the new clock's value at the next tick
        if not self._syncing:
            for c in changes:
                self.get_logger().info(f"parameter {c.name} set to {c.value!r}")
        return SetParametersResult(successful=True)

    def finish(self, interrupted: bool) -> int:  # noqa: ARG002 - the same for both
        """End the run (the spin loop calls it): nothing to write; exit status 0."""
        self.get_logger().info(f"{self.get_fully_qualified_name()}: shutting down")
        return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the node: ``ros2 run wheelrail_ros track_node [--ros-args ...]``.

    Returns the exit status: 0 after a clean shutdown (SIGINT, SIGTERM), 1 when
    the node cannot start (one line on stderr: the reason).
    """
    text = usage(
        "track_node",
        "The wheel/rail contact on the Green matrix of a track (one wheel or several, "
        "coupled through the rail), stepped in timer or lockstep mode (see docs/ros.md).",
        PARAMETERS,
    )
    return run("track_node", argv, TrackNode, text)


if __name__ == "__main__":
    raise SystemExit(main())
