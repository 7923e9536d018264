"""A quarter vehicle on the track: the monolithic reference and in-process co-simulation.

Physics level (no ROS, no FMI). Two subsystems exchange values only at
communication points ``t_k = k H`` (``H`` a whole multiple of the track step dt):

- the **track** (:class:`wheelrail_ros.model.stepper.Stepper`, Green matrix, Hertz
  contact solved implicitly every dt);
- the **vehicle** (:class:`wheelrail_ros.model.vehicle.QuarterVehicle`, integrated over
  each communication step exactly with its inputs held, :func:`hold_propagator`).

Couplings (what is exchanged, all positive downward):

``"displacement"``
    The vehicle owns the wheel (4 states z_s, v_s, z_u, v_u). It takes the contact
    force P_k (held over the step) and sends z_u, v_u. The track (Stepper coupling
    ``"displacement"``) is driven by a wheel displacement that is linear over the step:

    - Jacobi (both advance from the values at t_k): ``z_w(t_k + j dt) = z_u,k +
      v_u,k j dt`` (first-order extrapolation with the exchanged wheel velocity);
      the vehicle holds ``P = P_k``;
    - Gauss-Seidel (vehicle first): the vehicle advances with ``P = P_k`` to
      ``z_u,k+1``; the track takes ``z_w(t_k + j dt) = z_u,k + (z_u,k+1 - z_u,k) / H
      j dt`` (linear interpolation between the exchanged values, ``j = 1 .. H/dt``).

``"wheel"`` (wheel inside the track)
    The track owns the wheel (Stepper coupling ``"wheel"``, mass M_u). The vehicle
    (sprung mass only, 2 states) takes z_u, v_u (held over the step) and sends the
    load on the wheel ``P0 = M_u g + F_s``, held over the step (the stepper ramps it
    from the previous value within the first dt):

    - Jacobi: the vehicle advances with ``z_u,k, v_u,k``; the track with ``P0_k =
      M_u g + F_s(z_s,k, v_s,k; z_u,k, v_u,k)``;
    - Gauss-Seidel (vehicle first): the vehicle advances with ``z_u,k, v_u,k`` and
      sends ``P0 = M_u g + F_s(z_s,k+1, v_s,k+1; z_u,k, v_u,k)`` for the track's step.

    With ``H = dt`` the Gauss-Seidel wheel-inside scheme is :func:`monolithic`.

Every run starts from the preloaded static state (track ``initial="preloaded"``
with ``P0 = (M_s + M_u) g``, the vehicle at rest with ``z_s = z_u`` = the track's
initial wheel displacement) and stops, with ``stable=False``, the time and a
reason, when the force exceeds ``max_force_ratio`` P0 (20), anything goes
non-finite, the static load on the wheel goes negative, or the wheel lifts off
the rail by more than ``max_separation`` (5 mm), checked at every communication
point (as an FMI master can), or the contact chatters (more than 3 lift-offs within
100 ms: the bounded limit cycle an unstable coupling settles into with the no-tension
Hertz law; a lift-off is a communication step with P = 0 at any sub-step, the track
FMU's ``contact_loss``): a divergence is reported, never a silent blow-up.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from .excitation import Excitation
from .green_matrix import GreenMatrix
from .parameters import Contact
from .vehicle import QuarterVehicle

Real = npt.NDArray[np.float64]

COUPLINGS = ("displacement", "wheel")
ORDERS = ("jacobi", "gauss-seidel")
DEFAULT_CONTACT = Contact(hertz_constant=11.86e10, linear_stiffness=None)
MAX_FORCE_RATIO = 20.0
MAX_SEPARATION = 5e-3  # m
MAX_LIFTOFFS = 3  # lift-offs within CHATTER_WINDOW: a bouncing limit cycle
CHATTER_WINDOW = 0.1  # s


STABLE_ERROR = 0.1
"""A co-simulation is called stable only if it stays bounded and its largest contact-force
error against the monolithic reference, max |P - P_ref| / P0, is below this."""


@dataclasses.dataclass
class CosimResult:
    """A coupled run sampled at its communication points (t = 0 included).

    ``force`` is the contact force P (N), ``wheel_displacement`` z_u,
    ``sprung_displacement`` z_s, ``rail_displacement`` w at the contact point (m),
    ``wheel_load`` the load on the wheel from the suspension M_u g + F_s (N), all
    downward. After a divergence the arrays end at the last good communication
    point, ``stable`` is False and ``diverged_at_s``/``reason`` say when and why.
    """

    time: Real
    force: Real
    wheel_displacement: Real
    sprung_displacement: Real
    rail_displacement: Real
    wheel_load: Real
    static_load: float
    step: float
    coupling: str
    order: str
    stable: bool = True
    diverged_at_s: float | None = None
    reason: str | None = None

    def error_against(self, reference: CosimResult) -> float:
        """Max |P - P_ref| / P0 over this run's communication points (inf if diverged).

        The reference (normally :func:`monolithic`, sampled every dt) is taken at
        the same times; its step must divide this run's times.
        """
        if not self.stable:
            return math.inf
        dt = reference.step
        idx = np.rint(self.time / dt).astype(np.int64)
        if np.any(np.abs(idx * dt - self.time) > 1e-6 * dt):
            raise ValueError("the reference is not sampled at this run's communication points")
        if idx[-1] >= reference.time.size:
            raise ValueError(
                f"the reference ends at {reference.time[-1]:.6g} s, before {self.time[-1]:.6g} s"
            )
        return float(np.max(np.abs(self.force - reference.force[idx])) / self.static_load)

    def summary(self) -> dict:
        """JSON-friendly scalars of the run."""
        return {
            "step_s": self.step,
            "coupling": self.coupling,
            "order": self.order,
            "stable": self.stable,
            "diverged_at_s": self.diverged_at_s,
            "reason": self.reason,
            "max_force_N": float(np.max(self.force)) if self.force.size else None,
            "min_force_N": float(np.min(self.force)) if self.force.size else None,
        }


class _Recorder:
    """Collects the samples and checks for divergence."""

    def __init__(self, static_load: float, max_force_ratio: float, max_separation: float):
        self.p0 = static_load
        self.max_force = max_force_ratio * static_load
        self.max_separation = max_separation
        self.reason: str | None = None
        self.diverged_at: float | None = None
        self.liftoffs: list[float] = []
        self._in_contact = True

    def check(
        self, t: float, forces: npt.ArrayLike, separation: npt.ArrayLike, *values: float
    ) -> bool:
        """Return True (and remember why) if the run diverged by time ``t``."""
        forces = np.asarray(forces, dtype=float)
        separation = np.asarray(separation, dtype=float)
        if not (np.all(np.isfinite(forces)) and np.all(np.isfinite(separation))) or not all(
            math.isfinite(v) for v in values
        ):
            self.reason = "non-finite value"
        elif np.max(np.abs(forces)) > self.max_force:
            self.reason = (
                f"contact force {np.max(np.abs(forces)):.4g} N exceeds "
                f"{self.max_force / self.p0:g} P0"
            )
        elif np.max(separation) > self.max_separation:
            self.reason = (
                f"wheel/rail gap {np.max(separation):.3g} m exceeds {self.max_separation:g} m"
            )
        else:
            return False
        self.diverged_at = t
        return True

    def contact(self, t: float, lost: bool) -> bool:
        """Count lift-offs (a step with P = 0 after one without); True: chatter, diverged.

        An unstable displacement coupling does not always blow up: with the Hertz law
        (no tension) it can settle into a bouncing limit cycle with bounded force and
        gap. More than MAX_LIFTOFFS lift-offs within CHATTER_WINDOW is reported as
        that (one wheel flat gives one or two).
        """
        if lost and self._in_contact:
            self.liftoffs.append(t)
        self._in_contact = not lost
        recent = [x for x in self.liftoffs if x > t - CHATTER_WINDOW - 1e-12]
        if len(recent) > MAX_LIFTOFFS:
            self.fail(t, f"loss-of-contact chatter: {len(recent)} lift-offs within "
                         f"{CHATTER_WINDOW:g} s (a bouncing limit cycle)")  # fmt: skip
            return True
        return False

    def fail(self, t: float, reason: str) -> None:
        self.reason, self.diverged_at = reason, t


def _steps(duration: float, dt: float, step: float | None = None) -> tuple[int, int]:
    """(communication steps, sub-steps per step) for ``duration`` and ``step``."""
    step = dt if step is None else step
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"the communication step must be finite and > 0 s, got {step!r}")
    sub = round(step / dt)
    if sub < 1 or abs(step / dt - sub) > 1e-9 * sub:
        raise ValueError(
            f"the communication step {step!r} s must be a whole multiple of dt = {dt!r} s"
        )
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be finite and > 0 s, got {duration!r}")
    n = math.floor(duration / (sub * dt) + 1e-9)
    if n < 1:
        raise ValueError(f"duration {duration!r} s is shorter than one step {step!r} s")
    return n, sub


def _one_wheel(run: CosimResult) -> CosimResult:
    """Return the quarter vehicle's result from the master loop's (columns of one wheel)."""
    return CosimResult(
        run.time, run.force[:, 0], run.wheel_displacement[:, 0], run.sprung_displacement,
        run.rail_displacement[:, 0], run.wheel_load[:, 0], run.static_load, run.step,
        run.coupling, run.order, run.stable, run.diverged_at_s, run.reason,
    )  # fmt: skip


def monolithic(
    green: GreenMatrix,
    vehicle: QuarterVehicle,
    duration: float,
    excitation: Excitation | None = None,
    contact: Contact = DEFAULT_CONTACT,
    *,
    max_force_ratio: float = MAX_FORCE_RATIO,
    max_separation: float = MAX_SEPARATION,
) -> CosimResult:
    """Run the reference: vehicle and track in one process, coupled at every dt.

    The track stepper runs in coupling ``"wheel"`` with the wheel mass M_u inside:
    the wheel and the Hertz contact are solved together, implicitly, in every track
    step (eqs. (38)-(40)), so the stiff part of the problem (contact stiffness
    ~1.7 GN/m on 550 kg, ~280 Hz; the wheel/rail resonance ~240 Hz) is never split.
    The sprung mass is advanced every dt with the exact hold propagator
    (``wheel_inside=True``) driven by the stepper's wheel state, and the load on the
    wheel for the next track step is ``P0(t_n+1) = M_u g + F_s`` from the new
    sprung-mass state (and the wheel state at t_n). The only explicit link is the
    soft suspension (k = 1.2 MN/m, c = 10 kN s/m: time scales of ~20 ms and more),
    lagged by dt = 25 us, far below every vehicle time scale; so this is the
    converged coupled solution that the co-simulations are measured against. It
    is :func:`cosimulate` with ``coupling="wheel"``, ``order="gauss-seidel"`` and
    ``step=dt``.

    Starts from the preloaded static state; returns every dt (t = 0 included).
    """
    run = cosimulate(green, vehicle, duration, green.settings.dt, coupling="wheel",
                     order="gauss-seidel", excitation=excitation, contact=contact,
                     max_force_ratio=max_force_ratio, max_separation=max_separation)  # fmt: skip
    run.coupling, run.order = "monolithic", "-"
    return run


def cosimulate(
    green: GreenMatrix,
    vehicle: QuarterVehicle,
    duration: float,
    step: float,
    *,
    coupling: str = "displacement",
    order: str = "jacobi",
    excitation: Excitation | None = None,
    contact: Contact = DEFAULT_CONTACT,
    max_force_ratio: float = MAX_FORCE_RATIO,
    max_separation: float = MAX_SEPARATION,
) -> CosimResult:
    """Co-simulate the vehicle and the track in-process, communication step ``step``.

    See the module docstring for exactly what is exchanged, held and interpolated.
    ``step`` must be a whole multiple of the Green matrix's dt; the run covers the
    whole communication steps within ``duration``. Returns the samples at the
    communication points; on divergence ``stable=False`` (not an exception). The
    loop is the one of every vehicle here
    (:func:`~wheelrail_ros.model.bogie_coupling.run_master`, through
    :func:`~wheelrail_ros.model.braking.cosimulate_braking` at the matrix's speed),
    the wheel of the vehicle starting at rest.
    """
    from .braking import cosimulate_braking  # the master loop; it imports this module
    from .vehicle_green import single_wheel

    if coupling not in COUPLINGS:
        raise ValueError(f"coupling must be one of {', '.join(COUPLINGS)}, got {coupling!r}")
    if order not in ORDERS:
        raise ValueError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")
    run = cosimulate_braking(single_wheel(green), vehicle, duration, step, coupling=coupling,
                             order=order, excitation=excitation, contact=contact,
                             start_at_rest=True, max_force_ratio=max_force_ratio,
                             max_separation=max_separation)  # fmt: skip
    return _one_wheel(run)
