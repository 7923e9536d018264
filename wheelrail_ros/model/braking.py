"""A quarter vehicle braking on the track: co-simulation at a varying speed (issue 20).

The quarter vehicle (:mod:`wheelrail_ros.model.vehicle`) and a one-wheel track
(:class:`~wheelrail_ros.model.vehicle_stepper.VehicleStepper`, which takes the speed
per step) exchange values at communication points ``t_k = k H`` in the master loop of
the bogie (:func:`~wheelrail_ros.model.bogie_coupling.run_master`): the same couplings
(displacement, wheel inside) and orders (Jacobi, Gauss-Seidel), the same divergence
checks. The speed is prescribed, a :class:`~wheelrail_ros.model.speed_profile.SpeedProfile`:
the master gives the track, per communication step, the speed linear between
``v(t_k)`` and ``v(t_k+1)`` (over FMI: the ``speed`` input and its derivative), so
the track's contact point follows ``x(t) = x_0 + int v dt`` exactly for a constant
acceleration, whatever H. The vehicle is vertical only: the speed does not enter it.

:func:`monolithic_braking` is the reference: wheel inside, Gauss-Seidel, H = dt.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from .bogie_coupling import BogieCosimResult, StepperTrack, _check, run_master
from .coupling import DEFAULT_CONTACT, MAX_FORCE_RATIO, MAX_SEPARATION, _steps
from .excitation import Excitation
from .parameters import Contact, Wheel
from .speed_profile import SpeedProfile
from .vehicle import QuarterVehicle, hold_propagator, static_state

Real = npt.NDArray[np.float64]


class PythonQuarter:
    """The quarter vehicle as the vehicle side of :func:`run_master` (one wheel)."""

    def __init__(
        self, vehicle: QuarterVehicle, h: float, wheel_inside: bool, z_u0: Real,
        v_u0: Real | float = 0.0,
    ) -> None:  # fmt: skip
        self.vehicle, self.wheel_inside = vehicle, wheel_inside
        self.prop = hold_propagator(vehicle, h, wheel_inside)
        self.x = static_state(vehicle, float(np.ravel(z_u0)[0]), wheel_inside)
        if not wheel_inside:  # the wheel moves with the track's preloaded wheel
            self.x[3] = float(np.ravel(v_u0)[0])
        self.u = np.array([1.0, 0.0, 0.0] if wheel_inside else [1.0, vehicle.static_load])

    def set_wheels(self, z_u: Real, v_u: Real) -> None:
        """Hold the wheel state."""
        self.u[1], self.u[2] = z_u[0], v_u[0]

    def set_forces(self, force: Real) -> None:
        """Hold the contact force."""
        self.u[1] = force[0]

    def step(self, t: float, h: float) -> None:
        """Advance over the step with the inputs held."""
        self.x = self.prop(self.x, self.u)

    def wheels(self) -> tuple[Real, Real]:
        """Return the wheel's displacement and velocity (arrays of one)."""
        if self.wheel_inside:
            return self.u[1:2].copy(), self.u[2:3].copy()
        return self.x[2:3].copy(), self.x[3:4].copy()

    def loads(self) -> Real:
        """Return the load on the wheel M_u g + F_s, N (an array of one)."""
        z, v = self.wheels()
        state = np.array([self.x[0], self.x[1], z[0], v[0]])
        return np.array([self.vehicle.unsprung_mass * self.vehicle.gravity
                         + self.vehicle.suspension_force(state)])  # fmt: skip

    def frame(self) -> Real:
        """Return z_s, v_s."""
        return self.x[:2].copy()


def cosimulate_braking(
    green: Any,
    vehicle: QuarterVehicle,
    duration: float,
    step: float,
    *,
    speed: SpeedProfile | None = None,
    coupling: str = "wheel",
    order: str = "jacobi",
    excitation: Excitation | None = None,
    contact: Contact = DEFAULT_CONTACT,
    start_at_rest: bool = False,
    max_force_ratio: float = MAX_FORCE_RATIO,
    max_separation: float = MAX_SEPARATION,
) -> BogieCosimResult:
    """Co-simulate the quarter vehicle and a one-wheel track at the speed profile ``speed``.

    ``green``: what :class:`VehicleStepper` takes for one wheel (a single-wheel
    :class:`~wheelrail_ros.model.vehicle_green.VehicleGreen` for one speed, or
    :func:`~wheelrail_ros.model.speed_simulation.speed_rows` for the profile's speed
    range); ``speed=None`` keeps the track's own speed. Per-wheel
    arrays of the result have one column. ``start_at_rest``: the vehicle's wheel starts
    at rest (as :func:`~wheelrail_ros.model.coupling.cosimulate`) rather than with the
    preloaded track wheel's velocity (displacement coupling only).
    """
    _check(coupling, order)
    dt = green.settings.dt if hasattr(green, "settings") else green.dt
    n, sub = _steps(duration, dt, step)
    v = None
    if speed is not None:
        speed.check_duration(n * sub * dt)
        v = lambda t: float(speed.speed(t))  # noqa: E731
    wheel_inside = coupling == "wheel"
    wheel = Wheel(vehicle.unsprung_mass, vehicle.static_load)
    track = StepperTrack(green, wheel, contact, wheel_inside, excitation,
                         initial_speed=None if v is None else v(0.0))  # fmt: skip
    v0 = 0.0 if start_at_rest else track.stepper.wheel_velocity
    side = PythonQuarter(vehicle, sub * dt, wheel_inside, track.stepper.wheel_displacement, v0)
    return run_master(
        track, side, vehicle.static_load, n, sub, sub * dt, coupling=coupling, order=order,
        speed=v, max_force_ratio=max_force_ratio, max_separation=max_separation,
    )  # fmt: skip


def monolithic_braking(
    green: Any,
    vehicle: QuarterVehicle,
    duration: float,
    *,
    speed: SpeedProfile | None = None,
    excitation: Excitation | None = None,
    contact: Contact = DEFAULT_CONTACT,
) -> BogieCosimResult:
    """Run the reference: wheel inside, Gauss-Seidel, coupled every dt."""
    dt = green.settings.dt if hasattr(green, "settings") else green.dt
    result = cosimulate_braking(green, vehicle, duration, dt, speed=speed, coupling="wheel",
                                order="gauss-seidel", excitation=excitation,
                                contact=contact)  # fmt: skip
    result.coupling, result.order = "monolithic", "-"
    return result
