"""A bogie on the track: the monolithic reference and the co-simulation, one master loop.

The bogie (:mod:`wheelrail_ros.model.bogie`, two wheels ``L`` apart under a frame
with bounce and pitch) and the track with both wheels on it
(:class:`~wheelrail_ros.model.vehicle_stepper.VehicleStepper`, offsets ``0, L``,
coupled through the rail) exchange values at communication points ``t_k = k H``
(``H`` a whole multiple of dt), per wheel, exactly as the quarter vehicle does
(:mod:`wheelrail_ros.model.coupling`):

``"wheel"`` (the wheels inside the track)
    The frame takes ``z_u,i, v_u,i`` (held); the track takes the loads on the wheels
    ``P0_i = M_u g + F_i`` (held). Jacobi: both from the values at ``t_k``;
    Gauss-Seidel (vehicle first): the track gets the loads of the frame's new state.
``"displacement"``
    The vehicle owns the wheels, takes ``P_i`` (held) and sends ``z_u,i``; the track is
    driven by ``z_w,i`` linear over the step (Jacobi: extrapolated with ``v_u,i``;
    Gauss-Seidel: interpolated to the vehicle's new ``z_u,i``).

:func:`run_master` is the loop, written once against two small subsystem interfaces
(:class:`StepperTrack`, :class:`PythonBogie` here; FMU-backed ones in
:mod:`wheelrail_ros.fmi.master`), so the in-process and the FMI co-simulation run
the same algorithm. :func:`monolithic_bogie` is the reference: the bogie and the
2-wheel stepper in one step loop, the frame advanced every dt (Gauss-Seidel, wheels
inside), so only the soft primary suspension (~7-9 Hz) is lagged, by dt.
Divergence is detected as in :mod:`~wheelrail_ros.model.coupling`, over both wheels.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Protocol

import numpy as np
import numpy.typing as npt

from .bogie import Bogie, bogie_hold_propagator, static_state
from .coupling import (
    COUPLINGS,
    DEFAULT_CONTACT,
    MAX_FORCE_RATIO,
    MAX_SEPARATION,
    ORDERS,
    CosimResult,
    _Recorder,
    _steps,
)
from .excitation import Excitation
from .parameters import Contact, Wheel
from .vehicle_green import VehicleGreen
from .vehicle_stepper import VehicleStepper

Real = npt.NDArray[np.float64]


@dataclasses.dataclass
class BogieCosimResult(CosimResult):
    """A bogie run at its communication points: per-wheel arrays have shape (n, 2).

    ``force``, ``wheel_displacement``, ``rail_displacement``, ``wheel_load`` per wheel;
    ``sprung_displacement`` is the frame's bounce z_b (m) and ``frame_pitch`` its pitch
    (rad, nose down). ``error_against`` is max |P_i - P_ref,i| / P0 over both wheels.
    """

    frame_pitch: Real | None = None


class SubsystemError(RuntimeError):
    """A subsystem refused a step (an FMU's own divergence check): the run stops there."""


class Track(Protocol):
    """The track side of :func:`run_master` (N wheels, values per wheel)."""

    def outputs(self) -> dict[str, Real]:
        """``force``, ``wheel_displacement``, ``wheel_velocity``, ``rail_displacement``."""

    def advance(
        self,
        sub: int,
        h: float,
        *,
        loads: Real | None = None,
        wheel_displacement: Real | None = None,
        slope: Real | None = None,
        speed: tuple[float, float] | None = None,
    ) -> tuple[bool, Real]:
        """One communication step; return (a wheel lost contact in it, gap per wheel, m)."""


class Vehicle(Protocol):
    """The vehicle side of :func:`run_master` (the bogie, or a quarter vehicle)."""

    def set_wheels(self, z_u: Real, v_u: Real) -> None:
        """Hold the wheel displacements and velocities (wheel inside)."""

    def set_forces(self, force: Real) -> None:
        """Hold the contact forces (displacement coupling)."""

    def step(self, t: float, h: float) -> None:
        """Advance from t over h with the inputs held."""

    def loads(self) -> Real:
        """Return the loads on the wheels M_u g + F_i, N."""

    def wheels(self) -> tuple[Real, Real]:
        """Return the wheels' displacements and velocities."""

    def frame(self) -> Real:
        """Return z_b, v_b, theta, omega (a quarter vehicle: z_s, v_s)."""


class StepperTrack:
    """The in-process track: a :class:`VehicleStepper` with the vehicle's wheels.

    ``green``: the matrices of the wheel offsets (or a row provider, e.g. for a varying
    speed); ``wheel``: mass and static load of every wheel. ``advance(..., speed=(v, a))``
    drives the contact points at the speed ``v + a tau`` over the step (tau the time since
    its start) instead of the present speed held.
    """

    def __init__(
        self, green: VehicleGreen, wheel: Wheel, contact: Contact, wheel_inside: bool,
        excitation: Excitation | None = None,
        wheel_excitation: Mapping[int, Excitation] | None = None,
        initial_speed: float | None = None,
    ) -> None:  # fmt: skip
        self.stepper = VehicleStepper(
            green, wheel, contact, coupling="wheel" if wheel_inside else "displacement",
            initial="preloaded", speed=initial_speed,
        )  # fmt: skip
        self.n = self.stepper.n_wheels
        self.excitation, self.wheel_excitation = excitation, dict(wheel_excitation or {})
        x = self.stepper.position
        zr = np.zeros(self.n) if excitation is None else np.asarray(excitation(x), dtype=float)
        for i, exc in self.wheel_excitation.items():
            zr[int(i)] += float(exc(np.array([x[int(i)]]))[0])
        self.stepper.reset("preloaded", roughness=zr)

    def outputs(self) -> dict[str, Real]:
        """Return the track's outputs per wheel (see :class:`Track`)."""
        s = self.stepper
        return {
            "force": s.force,
            "wheel_displacement": s.wheel_displacement,
            "wheel_velocity": s.wheel_velocity,
            "rail_displacement": s.rail_displacement,
        }

    def advance(self, sub, h, *, loads=None, wheel_displacement=None, slope=None, speed=None):  # noqa: ANN001, ANN201
        """Advance ``sub`` track steps (see :class:`Track`)."""
        kwargs: dict = {"excitation": self.excitation, "wheel_excitation": self.wheel_excitation}
        tau = np.arange(1, sub + 1) * self.stepper.dt
        if loads is not None:
            kwargs["static_load"] = np.broadcast_to(loads, (sub, self.n))
        else:
            z, rate = wheel_displacement[None, :], slope[None, :]
            kwargs["wheel_displacement"] = z + rate * tau[:, None]
        if speed is not None:  # the stepper integrates it (trapezoid), as the track FMU
            kwargs["speed"] = speed[0] + speed[1] * tau
        r = self.stepper.advance(sub, **kwargs)
        gap = r["rail_displacement"][-1] + r["roughness"][-1] - r["wheel_displacement"][-1]
        return bool(np.any(r["force"] == 0.0)), gap


def _check_offsets(green: VehicleGreen, bogie: Bogie) -> None:
    if tuple(green.offsets) != tuple(bogie.offsets):
        raise ValueError(
            f"the track's wheel offsets {tuple(green.offsets)} m are not the bogie's "
            f"{bogie.offsets} m (wheelbase {bogie.wheelbase:g} m)"
        )


class PythonBogie:
    """The in-process bogie: exact hold over each communication step."""

    def __init__(
        self, bogie: Bogie, h: float, wheel_inside: bool, z_u0: Real, v_u0: Real | float = 0.0
    ) -> None:
        self.bogie, self.wheel_inside = bogie, wheel_inside
        self.prop = bogie_hold_propagator(bogie, h, wheel_inside)
        self.x = static_state(bogie, z_u0, wheel_inside, v_u0)
        self.u = np.zeros(5 if wheel_inside else 3)
        self.u[0] = 1.0
        if not wheel_inside:
            self.u[1:] = bogie.static_loads

    def set_wheels(self, z_u: Real, v_u: Real) -> None:
        """Hold the wheel states."""
        self.u[1::2], self.u[2::2] = z_u, v_u

    def set_forces(self, force: Real) -> None:
        """Hold the contact forces."""
        self.u[1:] = force

    def step(self, t: float, h: float) -> None:
        """Advance over the step with the inputs held."""
        self.x = self.prop(self.x, self.u)

    def wheels(self) -> tuple[Real, Real]:
        """Return the wheels' displacements and velocities."""
        if self.wheel_inside:
            return self.u[1::2].copy(), self.u[2::2].copy()
        return self.x[4::2].copy(), self.x[5::2].copy()

    def loads(self) -> Real:
        """Return the loads on the wheels M_u g + F_i, N."""
        return self.bogie.wheel_loads(self.x, *self.wheels())

    def frame(self) -> Real:
        """Return z_b, v_b, theta, omega."""
        return self.x[:4].copy()


def run_master(
    track: Track, vehicle: Vehicle, static_load: float, n: int, sub: int, h: float, *,
    coupling: str, order: str, speed: Callable[[float], float] | None = None,
    max_force_ratio: float = MAX_FORCE_RATIO, max_separation: float = MAX_SEPARATION,
) -> BogieCosimResult:  # fmt: skip
    """Run ``n`` communication steps of ``h`` (``sub`` track steps each); see the module doc.

    ``static_load``: the P0 of the wheels (the unit of the errors). ``speed``: a speed
    profile v(t), m/s; the track then gets, per communication step, the speed linear
    between ``v(t_k)`` and ``v(t_k+1)`` (over FMI: the value and its derivative).
    """
    p0 = static_load
    rec = _Recorder(p0, max_force_ratio, max_separation)
    rows: list[tuple] = []
    wheel_inside, gauss_seidel = coupling == "wheel", order == "gauss-seidel"

    def record(t: float, out: dict, load: Real) -> None:
        f = vehicle.frame()
        rows.append((t, out["force"], out["wheel_displacement"], f[0],
                     f[2] if f.size > 2 else 0.0, out["rail_displacement"], load))  # fmt: skip

    out = track.outputs()
    if wheel_inside:
        vehicle.set_wheels(out["wheel_displacement"], out["wheel_velocity"])
    record(0.0, out, vehicle.loads())
    load = vehicle.loads()
    for k in range(n):
        t, t_next = k * h, (k + 1) * h
        v = None if speed is None else (speed(t), (speed(t_next) - speed(t)) / h)
        try:
            stop, out, load = _exchange(track, vehicle, rec, sub, h, t, out, load, wheel_inside,
                                        gauss_seidel, v)  # fmt: skip
        except SubsystemError as exc:
            rec.fail(t_next, str(exc))
            break
        if stop:
            break
        record(t_next, out, load)
    cols = [np.array([r[q] for r in rows], dtype=float) for q in range(7)]
    return BogieCosimResult(
        cols[0], cols[1], cols[2], cols[3], cols[5], cols[6], p0, h, coupling, order,
        rec.reason is None, rec.diverged_at, rec.reason, frame_pitch=cols[4],
    )  # fmt: skip


def _exchange(track, vehicle, rec, sub, h, t, out, load, wheel_inside, gauss_seidel, speed):  # noqa: ANN001, ANN202
    """One communication step [t, t + h]; return (diverged, track outputs, wheel loads)."""
    t_next = t + h
    if wheel_inside:
        vehicle.step(t, h)  # the frame over the step with the wheel states held
        if gauss_seidel:
            load = vehicle.loads()
        if not np.all(np.isfinite(load) & (load >= 0.0)):
            rec.fail(t_next, f"load on a wheel {np.min(load):.4g} N is not finite and >= 0")
            return True, out, load
        lost, gap = track.advance(sub, h, loads=load, speed=speed)
    else:
        z_old, v_old = vehicle.wheels()
        vehicle.set_forces(out["force"])
        vehicle.step(t, h)
        slope = (vehicle.wheels()[0] - z_old) / h if gauss_seidel else v_old
        if not (np.all(np.isfinite(z_old)) and np.all(np.isfinite(slope))):
            rec.fail(t_next, "non-finite value")
            return True, out, load
        lost, gap = track.advance(sub, h, wheel_displacement=z_old, slope=slope, speed=speed)
    out = track.outputs()
    if wheel_inside:
        vehicle.set_wheels(out["wheel_displacement"], out["wheel_velocity"])
    values = [*vehicle.frame(), *out["wheel_displacement"], *out["wheel_velocity"]]
    if rec.check(t_next, out["force"], gap, *values) or rec.contact(t_next, lost):
        return True, out, load
    if not wheel_inside or not gauss_seidel:
        load = vehicle.loads()
    return False, out, load


def _check(coupling: str, order: str) -> None:
    if coupling not in COUPLINGS:
        raise ValueError(f"coupling must be one of {', '.join(COUPLINGS)}, got {coupling!r}")
    if order not in ORDERS:
        raise ValueError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")


def cosimulate_bogie(
    green: VehicleGreen,
    bogie: Bogie,
    duration: float,
    step: float,
    *,
    coupling: str = "wheel",
    order: str = "jacobi",
    excitation: Excitation | None = None,
    wheel_excitation: Mapping[int, Excitation] | None = None,
    contact: Contact = DEFAULT_CONTACT,
    max_force_ratio: float = MAX_FORCE_RATIO,
    max_separation: float = MAX_SEPARATION,
) -> BogieCosimResult:
    """Co-simulate the bogie and the 2-wheel track in-process, communication step ``step``.

    ``green``: the track's matrices for the bogie's offsets ``(0, L)``
    (:func:`~wheelrail_ros.model.vehicle_green.cached_vehicle_green`). ``excitation``:
    a rail irregularity (seen by both wheels); ``wheel_excitation``: defects of single
    wheels (``{0: flat}``). On divergence ``stable=False`` (not an exception).
    """
    _check(coupling, order)
    dt = green.settings.dt
    n, sub = _steps(duration, dt, step)
    wheel_inside = coupling == "wheel"
    _check_offsets(green, bogie)
    wheel = Wheel(bogie.unsprung_mass, bogie.static_load)
    track = StepperTrack(green, wheel, contact, wheel_inside, excitation, wheel_excitation)
    vehicle = PythonBogie(bogie, sub * dt, wheel_inside, track.stepper.wheel_displacement,
                          track.stepper.wheel_velocity)  # fmt: skip
    return run_master(
        track, vehicle, bogie.static_load, n, sub, sub * dt, coupling=coupling, order=order,
        max_force_ratio=max_force_ratio, max_separation=max_separation,
    )  # fmt: skip


def monolithic_bogie(
    green: VehicleGreen,
    bogie: Bogie,
    duration: float,
    excitation: Excitation | None = None,
    contact: Contact = DEFAULT_CONTACT,
    *,
    wheel_excitation: Mapping[int, Excitation] | None = None,
    max_force_ratio: float = MAX_FORCE_RATIO,
    max_separation: float = MAX_SEPARATION,
) -> BogieCosimResult:
    """Run the reference: the bogie and the 2-wheel track in one loop, coupled every dt.

    The wheels and their Hertz contacts are inside the track's implicit step (the
    coupled N-wheel solve of eqs. (38)-(40)); the frame is advanced every dt with the
    exact hold propagator driven by the wheel states at t_n, and the next track step
    gets the loads of the new frame state. The only explicit link is the primary
    suspension (frame bounce ~7 Hz, pitch ~9 Hz, M_u / c = 55 ms), lagged by dt:
    the converged coupled solution the co-simulations are measured against.
    """
    result = cosimulate_bogie(
        green, bogie, duration, green.settings.dt, coupling="wheel", order="gauss-seidel",
        excitation=excitation, wheel_excitation=wheel_excitation, contact=contact,
        max_force_ratio=max_force_ratio, max_separation=max_separation,
    )  # fmt: skip
    result.coupling, result.order = "monolithic", "-"
    return result
