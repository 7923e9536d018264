"""track_node's stepper from its parameters: wheels, speed range, support defects, matrices.

One place decides which stepper the node runs:

- one wheel at the matrix's constant speed, on the periodic track: the single-wheel
  :class:`~wheelrail_ros.model.stepper.Stepper` (the node as it always was);
- otherwise the one N-wheel :class:`~wheelrail_ros.model.vehicle_stepper.VehicleStepper`
  (also for one wheel) with the row provider the parameters need: the vehicle
  matrices of ``wheel_offsets`` (:mod:`~wheelrail_ros.model.green_rows`), the speed
  grid of ``speed_min``/``speed_max`` (:mod:`~wheelrail_ros.model.speed_rows`),
  wrapped by the rows of the ``support_defects`` (:mod:`~wheelrail_ros.model.defect_rows`).

Every refusal is a :class:`~wheelrail_ros.ros.runtime.StartupError` (one line, exit 1).
"""

from __future__ import annotations

from typing import Any

from ..model import parameters as params_mod
from ..model.parameters import Contact, Wheel
from ..model.stepper import Stepper
from ..model.vehicle_stepper import VehicleStepper
from .matrix_source import green_matrix_for, speed_rows_for, vehicle_green_for
from .runtime import StartupError
from .wheels import Wheels, check_wheel_offsets


def speed_range(p: dict[str, Any]) -> tuple[float, float] | None:
    """Return (speed_min, speed_max) of a varying speed, None for a constant one."""
    lo, hi = p["speed_min"], p["speed_max"]
    if lo == 0.0 and hi == 0.0:
        return None
    if not 0.0 < lo < hi:
        raise StartupError(
            f"parameters speed_min = {lo:g}, speed_max = {hi:g} m/s are not allowed: a varying "
            "speed needs 0 < speed_min < speed_max (both 0: the constant speed)"
        )
    if p["speed"] and not lo <= p["speed"] <= hi:
        raise StartupError(
            f"parameter speed = {p['speed']:g} m/s (the speed at t = 0) is outside speed_min, "
            f"speed_max = [{lo:g}, {hi:g}] m/s"
        )
    if p["coupling"] != "wheel":
        raise StartupError(
            "a varying speed (speed_min, speed_max) needs coupling wheel: the stamped "
            "wheel_position drives the contact point"
        )
    return lo, hi


def build_wheels(p: dict[str, Any], log: Any) -> Wheels:
    """Return the node's stepper behind :class:`~wheelrail_ros.ros.wheels.Wheels`."""
    try:
        offsets = check_wheel_offsets(p["wheel_offsets"])
    except ValueError as exc:
        raise StartupError(
            f"parameter wheel_offsets = {p['wheel_offsets']!r} is not allowed: {exc}"
        ) from None
    model = params_mod.load(p["track"])
    wheel = Wheel(mass=p["wheel_mass"], static_load=p["static_load"])
    contact = Contact(
        hertz_constant=p["hertz_constant"],
        linear_stiffness=p["linear_stiffness"] or None,
    )
    kwargs = {"coupling": p["coupling"], "contact_law": p["contact_law"],
              "start": p["start_position"], "initial": p["initial_state"]}  # fmt: skip
    vrange = speed_range(p)
    if vrange is not None:
        rows = speed_rows_for(p, offsets, vrange, model.track, log)
        stepper = VehicleStepper(rows, wheel, contact, speed=p["speed"] or vrange[0], **kwargs)
        return Wheels(stepper, offsets, varying=True)
    if len(offsets) == 1:
        green = green_matrix_for(p, model.track, log)
        return Wheels(Stepper(green, wheel, contact, **kwargs), offsets)
    vehicle = vehicle_green_for(p, offsets, model.track, log)
    return Wheels(VehicleStepper(vehicle, wheel, contact, **kwargs), offsets)
