"""A vertical bogie: two wheels on one rail under a frame with bounce and pitch.

The other side of a co-simulation with the N-wheel track
(:class:`~wheelrail_ros.model.vehicle_stepper.VehicleStepper`, offsets ``0`` and
the wheelbase ``L``). What rides on one rail: the share of the frame on it (mass
``M_f``, pitch inertia ``J``) with bounce ``z_b`` and pitch ``theta`` (positive
nose down, so the frame's point above the leading wheel 0 moves by
``z_b + (L/2) theta`` and above the trailing wheel 1 by ``z_b - (L/2) theta``), a
primary suspension per wheel (spring ``k``, damper ``c``) and the wheels (unsprung
mass ``M_u`` each). The car body acts on the frame's centre as a constant load
``Q`` (``body_load``): its secondary suspension is soft (about 1 Hz), so at the
frequencies of the wheel/rail problem it passes a nearly constant force.

All positive downward, displacements from geometric contact with the springs at
the length they have under the static load. The suspension pushes wheel i down with

    F_i = F_0 + k (z_b + e_i theta - z_u,i) + c (v_b + e_i omega - v_u,i),
    F_0 = (M_f g + Q) / 2,  e_0 = L/2,  e_1 = -L/2,

and the equations of motion are

    M_f a_b     = M_f g + Q - F_0 - F_1
    J alpha     = -(e_0 F_0 + e_1 F_1)                (alpha = d omega / dt)
    M_u a_u,i   = M_u g + F_i - P_i                   (P_i: contact force on the rail)

so in static equilibrium the frame points sit on the wheels (``z_b + e_i theta =
z_u,i``) and each wheel carries ``P0 = M_u g + F_0``. The two couplings of the
quarter vehicle (:mod:`wheelrail_ros.model.vehicle`), per wheel:

- displacement: the vehicle owns the wheels (8 states), takes ``P_i`` and sends
  ``z_u,i``, ``v_u,i``;
- wheel inside: the track owns the wheels; the frame (4 states) takes ``z_u,i``,
  ``v_u,i`` and sends the loads on the wheels ``M_u g + F_i``.

Each communication step is integrated exactly with the inputs held
(:func:`~wheelrail_ros.model.vehicle.hold`).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .parameters import ParameterError
from .vehicle import (
    STANDARD_GRAVITY,
    HoldPropagator,
    QuarterVehicle,
    build_checked,
    hold,
    load_vehicle,
    read_section,
)

Real = npt.NDArray[np.float64]
N_WHEELS = 2
_POSITIVE = ("frame_mass", "frame_pitch_inertia", "wheelbase", "unsprung_mass")


@dataclasses.dataclass(frozen=True)
class Bogie:
    """Bogie parameters on one rail, SI units (the preset ``bogie.yaml``).

    The defaults: half of a 2.6 t frame (1300 kg, 1100 kg m^2), the paper's wheel
    (550 kg) on the quarter vehicle's primary suspension, 2.5 m wheelbase and a body
    load that makes each static wheel load 100 kN.
    """

    frame_mass: float = 1300.0  # kg, the frame's share on this rail
    frame_pitch_inertia: float = 1100.0  # kg m^2, about the frame's centre
    wheelbase: float = 2.5  # m
    unsprung_mass: float = 550.0  # kg, per wheel
    stiffness: float = 1.2e6  # N/m, primary suspension per wheel
    damping: float = 10e3  # N s/m, per wheel
    body_load: float = 2 * 100e3 - (1300.0 + 2 * 550.0) * STANDARD_GRAVITY  # N, car body
    gravity: float = STANDARD_GRAVITY  # m/s^2

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"bogie.{f.name} must be a number, got {value!r}")
            value = float(value)
            positive = f.name in _POSITIVE
            if not math.isfinite(value) or (value <= 0.0 if positive else value < 0.0):
                rule = "> 0" if positive else ">= 0"
                raise ParameterError(f"bogie.{f.name} must be finite and {rule}, got {value!r}")
            object.__setattr__(self, f.name, value)

    n_wheels = N_WHEELS

    @property
    def offsets(self) -> tuple[float, float]:
        """The wheels' distances behind the leading wheel, m (the track's offsets)."""
        return (0.0, self.wheelbase)

    @property
    def lever_arms(self) -> Real:
        """``e_i``: the wheels' positions ahead of the frame's centre, m."""
        return np.array([0.5 * self.wheelbase, -0.5 * self.wheelbase])

    @property
    def spring_preload(self) -> float:
        """``F_0``: the static force of each primary suspension, N."""
        return 0.5 * (self.frame_mass * self.gravity + self.body_load)

    @property
    def static_load(self) -> float:
        """The static load of each wheel ``M_u g + F_0``, N."""
        return self.unsprung_mass * self.gravity + self.spring_preload

    @property
    def static_loads(self) -> Real:
        """The static wheel loads, N, one per wheel."""
        return np.full(N_WHEELS, self.static_load)

    def suspension_forces(self, frame: Real, z_u: Real, v_u: Real) -> Real:
        """``F_i`` on the wheels, downward, N (frame: z_b, v_b, theta, omega)."""
        e = self.lever_arms
        z_b, v_b, theta, omega = frame[:4]
        return (
            self.spring_preload
            + self.stiffness * (z_b + e * theta - np.asarray(z_u))
            + self.damping * (v_b + e * omega - np.asarray(v_u))
        )

    def wheel_loads(self, frame: Real, z_u: Real, v_u: Real) -> Real:
        """Return the loads on the wheels' contacts ``M_u g + F_i``, N (the track's P0_i)."""
        return self.unsprung_mass * self.gravity + self.suspension_forces(frame, z_u, v_u)


def load_bogie(path: str | Path | None = None) -> Bogie:
    """Read bogie parameters from YAML (``bogie:`` mapping); None: the preset ``bogie.yaml``."""
    values, where = read_section(path, "bogie", "bogie")
    return build_checked(Bogie, values, where, "bogie")


VEHICLE_PRESETS = ("quarter", "bogie")


def load_any_vehicle(spec: str | Path | None) -> QuarterVehicle | Bogie:
    """Return the vehicle a name or file stands for.

    ``None`` or ``"quarter"``: the quarter-vehicle preset; ``"bogie"``: the bogie preset;
    otherwise a YAML file with a ``vehicle:`` (quarter vehicle) or ``bogie:`` mapping.
    """
    if spec is None or str(spec) == "quarter":
        return load_vehicle(None)
    if str(spec) == "bogie":
        return load_bogie(None)
    try:
        return load_bogie(spec)
    except ParameterError as exc:
        if "expected a 'bogie:' mapping" not in str(exc):
            raise
    try:
        return load_vehicle(spec)
    except ParameterError as exc:
        if "expected a 'vehicle:' mapping" not in str(exc):
            raise
    raise ParameterError(
        f"{spec}: expected a 'vehicle:' (quarter vehicle) or 'bogie:' mapping "
        f"(or a preset name: {', '.join(VEHICLE_PRESETS)})"
    )


def system(bogie: Bogie, wheel_inside: bool) -> tuple[Real, Real]:
    """Continuous system ``x' = A x + B u``.

    Wheel inside: x = (z_b, v_b, theta, omega), u = (1, z_u,0, v_u,0, z_u,1, v_u,1).
    Displacement coupling: x = (z_b, v_b, theta, omega, z_u,0, v_u,0, z_u,1, v_u,1),
    u = (1, P_0, P_1).
    """
    k, c, mu, g = bogie.stiffness, bogie.damping, bogie.unsprung_mass, bogie.gravity
    inertia = np.array([bogie.frame_mass, bogie.frame_pitch_inertia])
    e = bogie.lever_arms
    n = 4 if wheel_inside else 8
    a = np.zeros((n, n))
    b = np.zeros((n, 1 + 2 * N_WHEELS if wheel_inside else 1 + N_WHEELS))
    a[0, 1] = a[2, 3] = 1.0
    for i in range(N_WHEELS):
        t = np.array([1.0, e[i]])  # the frame point above wheel i: t . (z_b, theta)
        # F_i - F_0 = k (t.q - z_u,i) + c (t.q' - v_u,i), acting up on the frame
        for r in range(2):
            row = 2 * r + 1
            for s in range(2):
                a[row, 2 * s] -= k * t[r] * t[s] / inertia[r]
                a[row, 2 * s + 1] -= c * t[r] * t[s] / inertia[r]
            if wheel_inside:
                b[row, 1 + 2 * i] += k * t[r] / inertia[r]
                b[row, 2 + 2 * i] += c * t[r] / inertia[r]
            else:
                a[row, 4 + 2 * i] += k * t[r] / inertia[r]
                a[row, 5 + 2 * i] += c * t[r] / inertia[r]
        if not wheel_inside:
            zi, vi = 4 + 2 * i, 5 + 2 * i
            a[zi, vi] = 1.0
            for s in range(2):
                a[vi, 2 * s] += k * t[s] / mu
                a[vi, 2 * s + 1] += c * t[s] / mu
            a[vi, zi] -= k / mu
            a[vi, vi] -= c / mu
            b[vi, 0] = g + bogie.spring_preload / mu
            b[vi, 1 + i] = -1.0 / mu
    return a, b


def bogie_hold_propagator(bogie: Bogie, h: float, wheel_inside: bool = False) -> HoldPropagator:
    """Discretise the bogie over ``h`` seconds with the inputs held (matrix exponential)."""
    return hold(*system(bogie, wheel_inside), h)


def static_state(
    bogie: Bogie,
    wheel_displacement: npt.ArrayLike,
    wheel_inside: bool = False,
    wheel_velocity: npt.ArrayLike = 0.0,
) -> Real:
    """Return the static state with the wheels at ``wheel_displacement`` (m, 2 values).

    The frame sits on both wheels at rest: ``z_b`` their mean, ``theta = (z_u,0 - z_u,1) /
    L``. With the wheels in the state (displacement coupling) they move at
    ``wheel_velocity``: a preloaded track's wheels follow the static deflection line
    along the bay, and a vehicle started at rest on them would jolt the contact.
    """
    z = np.asarray(wheel_displacement, dtype=float).reshape(N_WHEELS)
    v = np.broadcast_to(np.asarray(wheel_velocity, dtype=float), (N_WHEELS,))
    frame = np.array([0.5 * (z[0] + z[1]), 0.0, (z[0] - z[1]) / bogie.wheelbase, 0.0])
    if wheel_inside:
        return frame
    return np.concatenate([frame, [z[0], v[0], z[1], v[1]]])
