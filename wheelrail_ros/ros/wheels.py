"""track_node's wheels: one interface over the one-wheel and the N-wheel stepper.

With ``wheel_offsets = [0.0]`` (the default) the node steps
:class:`~wheelrail_ros.model.stepper.Stepper`, exactly as before there were several
wheels; with N > 1 offsets (or a feature only the N-wheel stepper has) it steps
:class:`~wheelrail_ros.model.vehicle_stepper.VehicleStepper`, on the cross Green
matrices of those offsets. :class:`Wheels` gives both the same shape: every input
per step and wheel, ``(m, N)``, every output per wheel, ``(N,)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from ..model.parameters import Contact, Wheel
from ..model.stepper import Stepper
from ..model.vehicle_stepper import VehicleStepper

Real = npt.NDArray[np.float64]

MAX_WHEELS = 16
MAX_OFFSET_M = 1000.0


def check_wheel_offsets(value: Any) -> list[float]:
    """Return the ``wheel_offsets`` parameter as floats, or raise ValueError (the reason).

    The offsets are the distances behind the leading wheel, m: the first is 0, the
    others strictly increasing, at most MAX_WHEELS of them, each at most MAX_OFFSET_M.
    """
    if value is None:  # -p wheel_offsets:=[] (an empty list has no type in ROS 2)
        raise ValueError("it must hold at least one offset, 0.0 for the leading wheel")
    if isinstance(value, str | bytes | int | float) or not hasattr(value, "__len__"):
        raise ValueError(
            "it must be a list of offsets behind the leading wheel, m, e.g. [0.0, 2.5]"
        )
    value = list(value)  # a list, a tuple, rclpy's array.array
    if not value:
        raise ValueError("it must hold at least one offset, 0.0 for the leading wheel")
    if len(value) > MAX_WHEELS:
        raise ValueError(f"it holds {len(value)} offsets; at most {MAX_WHEELS} wheels")
    out = []
    for a in value:
        if isinstance(a, bool) or not isinstance(a, int | float) or not math.isfinite(a):
            raise ValueError(f"every offset must be a finite number of m, got {a!r}")
        out.append(float(a))
    if out[0] != 0.0:
        raise ValueError("the first offset must be 0.0 (the leading wheel; offsets are behind it)")
    for a, b in zip(out, out[1:], strict=False):
        if b <= a:
            raise ValueError(
                "offsets must increase strictly (no duplicate, no negative, sorted): "
                f"{b:g} after {a:g}"
            )
    if out[-1] > MAX_OFFSET_M:
        raise ValueError(f"offset {out[-1]:g} m is beyond {MAX_OFFSET_M:g} m")
    return out


def check_defect_specs(value: Any) -> list[str]:
    """Return the ``support_defects`` parameter as strings, or raise ValueError (the reason)."""
    if value is None:  # -p support_defects:=[] (an empty list has no type in ROS 2)
        return []
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        raise ValueError(
            'it must be a list of strings X:KEY=VALUE[,KEY=VALUE...], e.g. ["0.6:voided"]'
        )
    items = list(value)
    if not all(isinstance(v, str) for v in items):
        raise ValueError(f"every support defect must be a string X:KEY=VALUE, got {items!r}")
    return items


def topic_prefixes(n: int) -> list[str]:
    """Topic prefix of each wheel: none for one wheel, ``wheel_<i>/`` for several."""
    return [""] if n == 1 else [f"wheel_{i}/" for i in range(n)]


class Wheels:
    """The stepper of N >= 1 wheels behind one interface (arrays over the wheels)."""

    def __init__(self, stepper: Stepper | VehicleStepper, offsets: list[float],
                 varying: bool = False) -> None:  # fmt: skip
        self.stepper = stepper
        self.varying = varying  # the wheel_position messages drive the contact point
        self.single = isinstance(stepper, Stepper)  # else VehicleStepper, for any N
        self.n = len(offsets)
        self.offsets = np.asarray(offsets, dtype=float)
        self.coupling = stepper.coupling
        self.dt = stepper.dt
        self.speed = stepper.speed
        self.start = stepper.start
        green = getattr(stepper, "green", None)
        if self.single:
            self.shape = (green.n_positions, green.n_lags)
        elif green is not None and hasattr(green, "shape"):
            self.shape = green.shape
        else:  # a row provider (a varying speed, support defects)
            self.shape = (getattr(stepper.rows, "rows_per_bay", 0), stepper.rows.n_lags)
        self.defects = getattr(getattr(stepper, "rows", None), "defects", ())

    # -- state -----------------------------------------------------------------------
    @property
    def n_steps(self) -> int:
        """Steps taken since t = 0."""
        return self.stepper.n_steps

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self.stepper.time

    def _array(self, name: str) -> Real:
        value = getattr(self.stepper, name)
        return np.atleast_1d(np.asarray(value, dtype=float))

    @property
    def lead_position(self) -> float:
        """Track position of the leading wheel's contact point, m."""
        if self.single:
            return float(self.stepper.position)
        return self.stepper.lead_position

    @property
    def current_speed(self) -> float:
        """The speed of the last step, m/s (the constant speed of one matrix)."""
        return self.speed if self.single else self.stepper.current_speed

    @property
    def position(self) -> Real:
        """Contact positions of the wheels, m, (N,)."""
        return self._array("position")

    @property
    def force(self) -> Real:
        """Contact forces P, N, (N,)."""
        return self._array("force")

    @property
    def rail_displacement(self) -> Real:
        """Rail displacements at the contact points, m, downward, (N,)."""
        return self._array("rail_displacement")

    @property
    def wheel_displacement(self) -> Real:
        """Wheel displacements, m, downward, (N,)."""
        return self._array("wheel_displacement")

    @property
    def wheel_velocity(self) -> Real:
        """Wheel velocities, m/s, downward, (N,)."""
        return self._array("wheel_velocity")

    @property
    def in_contact(self) -> npt.NDArray[np.bool_]:
        """Whether each wheel touches the rail, (N,)."""
        return np.atleast_1d(np.asarray(self.stepper.in_contact, dtype=bool))

    @property
    def static_loads(self) -> Real:
        """The wheels' P0, N, (N,)."""
        if self.single:
            return np.array([self.stepper.wheel.static_load])
        return self.stepper.static_loads

    @property
    def wheel(self) -> Wheel:
        """The first wheel's parameters (every wheel gets the node's mass and contact)."""
        return self.stepper.wheel if self.single else self.stepper.wheels[0]

    @property
    def contact(self) -> Contact:
        """The first wheel's contact (every wheel has the node's Hertz constant)."""
        return self.stepper.contact if self.single else self.stepper.contacts[0]

    # -- stepping ----------------------------------------------------------------------
    def positions(self, m: int) -> Real:
        """Contact positions of the next m steps, (m, N)."""
        x = self.stepper.positions(m)
        return x[:, None] if self.single else x

    def advance(self, m: int, roughness: Real, static_load: Real, wheel_displacement: Real | None,
                position: Real | None = None) -> dict[str, Real]:  # fmt: skip
        """Advance m steps; every input (m, N); ``position``: the leading wheel's, (m,).

        Returns the stepper's per-step outputs, each (m, N).
        """
        kwargs: dict[str, Any] = {} if position is None else {"position": position}
        if self.single:
            if wheel_displacement is not None:
                kwargs["wheel_displacement"] = wheel_displacement[:, 0]
            out = self.stepper.advance(m, roughness=roughness[:, 0],
                                       static_load=static_load[:, 0], **kwargs)  # fmt: skip
            return {k: (v[:, None] if np.ndim(v) == 1 else v) for k, v in out.items()}
        if wheel_displacement is not None:
            kwargs["wheel_displacement"] = wheel_displacement
        return self.stepper.advance(m, roughness=roughness, static_load=static_load, **kwargs)

    def set_parameters(self, mass: float, static_loads: Real, hertz_constant: float) -> None:
        """Set the mass and Hertz constant of every wheel and each wheel's P0 (checked)."""
        s = self.stepper
        linear = self.contact.linear_stiffness
        contact = Contact(hertz_constant=hertz_constant, linear_stiffness=linear)
        wheels = [Wheel(mass=mass, static_load=float(p)) for p in static_loads]
        if self.single:
            s.set_parameters(wheels[0], contact)
        else:
            s.set_parameters(wheels, contact)
