"""A vertical quarter vehicle: the other side of a co-simulation with the track.

Sprung mass ``M_s`` on a primary suspension (spring ``k``, damper ``c``) on the
unsprung mass ``M_u`` (wheel and axle share), all moving vertically, positive
downward, displacements measured from the position of geometric contact with
the suspension at its static length. The suspension pushes the wheel down with

    F_s = M_s g + k (z_s - z_u) + c (v_s - v_u)

so in static equilibrium ``z_s = z_u`` and the wheel load is
``P0 = (M_s + M_u) g``. The equations of motion are

    M_s a_s = M_s g - F_s
    M_u a_u = M_u g + F_s - P          (P: contact force on the rail, downward)

Two ways to couple it to the track (:mod:`wheelrail_ros.model.stepper`):

- displacement coupling: the vehicle owns the wheel, sends ``z_u`` and takes
  the contact force P;
- wheel-inside coupling: the track owns the wheel (mass ``M_u``); the vehicle
  sends the load on the wheel, ``P0(t) = M_u g + F_s``, and takes ``z_u, v_u``.

:func:`advance` integrates over a communication step with the exchanged input
held (zero-order hold) by the matrix exponential, so for a held input it is
exact: what a co-simulation loses is the coupling, not the integration.
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt
import scipy.linalg
import yaml

from .parameters import ParameterError

Real = npt.NDArray[np.float64]
STANDARD_GRAVITY = 9.80665


@dataclasses.dataclass(frozen=True)
class QuarterVehicle:
    """Quarter-vehicle parameters, SI units.

    The defaults carry the paper's wheel (550 kg, P0 = 100 kN) under a sprung
    mass that makes the static load 100 kN, on a typical primary suspension.
    """

    sprung_mass: float = 100e3 / STANDARD_GRAVITY - 550.0  # kg
    unsprung_mass: float = 550.0  # kg
    stiffness: float = 1.2e6  # N/m, primary suspension
    damping: float = 10e3  # N s/m
    gravity: float = STANDARD_GRAVITY  # m/s^2

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"vehicle.{f.name} must be a number, got {value!r}")
            value = float(value)
            positive = f.name in ("sprung_mass", "unsprung_mass")
            if not math.isfinite(value) or (value <= 0.0 if positive else value < 0.0):
                rule = "> 0" if positive else ">= 0"
                raise ParameterError(f"vehicle.{f.name} must be finite and {rule}, got {value!r}")
            object.__setattr__(self, f.name, value)

    @property
    def static_load(self) -> float:
        """Static wheel load ``(M_s + M_u) g``, N."""
        return (self.sprung_mass + self.unsprung_mass) * self.gravity

    def suspension_force(self, state: Real) -> float:
        """Force of the suspension on the wheel, downward, N (state: z_s, v_s, z_u, v_u)."""
        z_s, v_s, z_u, v_u = state
        return (
            self.sprung_mass * self.gravity
            + self.stiffness * (z_s - z_u)
            + self.damping * (v_s - v_u)
        )


def load_vehicle(path: str | Path | None = None) -> QuarterVehicle:
    """Read vehicle parameters from YAML (``vehicle:`` mapping); None: the default file."""
    values, where = read_section(path, "vehicle", "quarter_vehicle")
    return build_checked(QuarterVehicle, values, where, "vehicle")


def read_section(path: str | Path | None, section: str, preset: str) -> tuple[dict, str]:
    """Return a YAML file's ``section:`` mapping (None: the packaged ``preset``) and its name."""
    if path is None:
        text = resources.files("wheelrail_ros.model").joinpath("presets", f"{preset}.yaml")
        data, where = yaml.safe_load(text.read_text()), f"preset {preset}"
    else:
        where = str(path)
        try:
            data = yaml.safe_load(Path(path).read_text())
        except OSError as exc:
            raise ParameterError(f"{where}: cannot read: {exc.strerror}") from None
        except yaml.YAMLError as exc:
            raise ParameterError(f"{where}: not valid YAML: {exc}") from None
    values = (data or {}).get(section) if isinstance(data, dict) else None
    if not isinstance(values, dict):
        raise ParameterError(f"{where}: expected a '{section}:' mapping")
    return values, where


def build_checked(cls: type, values: dict, where: str, section: str):  # noqa: ANN201
    """Return ``cls(**values)``, unknown fields and bad values refused with ``where`` named."""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(str(k) for k in set(values) - names)
    if unknown:
        raise ParameterError(f"{where}: unknown {section} field(s) {', '.join(unknown)}")
    try:
        return cls(**values)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def _system(vehicle: QuarterVehicle, wheel_inside: bool) -> tuple[Real, Real]:
    """Continuous system x' = A x + B u.

    Displacement coupling: x = (z_s, v_s, z_u, v_u), u = (1, P).
    Wheel inside: x = (z_s, v_s), u = (1, z_u, v_u) (the wheel is the track's).
    """
    ms, mu, k, c, g = (
        vehicle.sprung_mass,
        vehicle.unsprung_mass,
        vehicle.stiffness,
        vehicle.damping,
        vehicle.gravity,
    )
    if wheel_inside:
        a = np.array([[0.0, 1.0], [-k / ms, -c / ms]])
        b = np.array([[0.0, 0.0, 0.0], [0.0, k / ms, c / ms]])
        return a, b
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-k / ms, -c / ms, k / ms, c / ms],
            [0.0, 0.0, 0.0, 1.0],
            [k / mu, c / mu, -k / mu, -c / mu],
        ]
    )
    b = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [g * (1.0 + ms / mu), -1.0 / mu]])
    return a, b


@dataclasses.dataclass(frozen=True)
class HoldPropagator:
    """Exact zero-order-hold map over a step h: ``x(t + h) = F x(t) + G u``."""

    F: Real
    G: Real
    h: float

    def __call__(self, state: Real, inputs: Real) -> Real:
        """Return the state after one step with ``inputs`` held."""
        return self.F @ state + self.G @ inputs


def hold_propagator(
    vehicle: QuarterVehicle, h: float, wheel_inside: bool = False
) -> HoldPropagator:
    """Discretise the vehicle over ``h`` seconds with the inputs held (matrix exponential)."""
    return hold(*_system(vehicle, wheel_inside), h)


def hold(a: Real, b: Real, h: float) -> HoldPropagator:
    """Exact zero-order hold of ``x' = A x + B u`` over ``h``: expm([[A, B], [0, 0]] h)."""
    if not (math.isfinite(h) and h > 0.0):
        raise ValueError(f"the step must be finite and > 0 s, got {h!r}")
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a
    big[:n, n:] = b
    e = scipy.linalg.expm(big * h)
    return HoldPropagator(e[:n, :n], e[:n, n:], h)


def static_state(
    vehicle: QuarterVehicle, wheel_displacement: float, wheel_inside: bool = False
) -> Real:
    """Return the equilibrium state with the wheel at ``wheel_displacement`` (m), at rest."""
    if wheel_inside:
        return np.array([wheel_displacement, 0.0])
    return np.array([wheel_displacement, 0.0, wheel_displacement, 0.0])
