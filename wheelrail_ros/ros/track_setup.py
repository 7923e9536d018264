"""track_node's stepper from its parameters: wheels, speed range, support defects, matrices.

One place decides which stepper the node runs:

- one wheel at the matrix's constant speed, on the periodic track: the single-wheel
  :class:`~wheelrail_ros.model.stepper.Stepper` (the node as it always was);
- otherwise the one N-wheel :class:`~wheelrail_ros.model.vehicle_stepper.VehicleStepper`
  (also for one wheel) with the row provider the parameters need: the vehicle
  matrices of ``wheel_offsets`` (:mod:`~wheelrail_ros.model.green_rows`), the speed
  grid of ``speed_min``/``speed_max`` (:mod:`~wheelrail_ros.model.speed_rows`),
  wrapped by the rows of the ``support_defects`` (:mod:`~wheelrail_ros.model.defect_rows`):
  the correction forces of the defect sleepers are unknowns of the same step.

Every refusal is a :class:`~wheelrail_ros.ros.runtime.StartupError` (one line, exit 1).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..model import parameters as params_mod
from ..model.parameters import Contact, Wheel
from ..model.stepper import Stepper
from ..model.vehicle_stepper import VehicleStepper
from .matrix_source import check_settings, green_matrix_for, speed_rows_for, vehicle_green_for
from .runtime import StartupError
from .wheels import Wheels, check_defect_specs, check_wheel_offsets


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


def support_defects(p: dict[str, Any], track: Any) -> tuple[Any, ...]:
    """Return the parsed and checked ``support_defects`` (empty: the periodic track)."""
    from ..model import defect_sources, defects

    specs = check_defect_specs(p["support_defects"])
    if not specs:
        return ()
    try:
        return defect_sources.check_time_domain(track, [defects.parse(s) for s in specs])
    except defects.DefectError as exc:
        raise StartupError(f"parameter support_defects: {exc}") from None


def _defect_rows(inner: Any, p: dict[str, Any], track: Any, found: tuple, settings: Any,
                 data: Any = None) -> Any:  # fmt: skip
    """Wrap a wheels' row provider (or a VehicleGreen) in the defects' DefectRows."""
    from ..model import defect_rows, defects

    try:
        if settings is None:
            return defect_rows.DefectRows.for_green(inner, track, found, zone=p["defect_zone"],
                                                    data=data)  # fmt: skip
        s = settings
        return defect_rows.DefectRows(
            inner, track, found, (s.dt, s.fmax_hz, s.df_hz, int(inner.n_lags), s.nodes),
            zone=p["defect_zone"],
        )  # fmt: skip
    except defects.DefectError as exc:
        raise StartupError(f"parameter support_defects: {exc}") from None


def _defective_single(p: dict[str, Any], track: Any, found: tuple, log: Any) -> tuple[Any, Any]:
    """One wheel's VehicleGreen and its defect data: a defective file, or the cache."""
    from ..model import defect_rows, vehicle_green

    path = p["green_matrix_file"]
    if not path:
        return vehicle_green.single_wheel(green_matrix_for(p, track, log)), None
    green, data = defect_rows.load_defective_green(path, track, found, p["defect_zone"])
    check_settings(p, green.settings, path)
    log.info(f"Green matrix with the support defects loaded from {path}")
    return vehicle_green.single_wheel(green), data


def build_wheels(p: dict[str, Any], log: Any) -> Wheels:
    """Return the node's stepper behind :class:`~wheelrail_ros.ros.wheels.Wheels`, warmed up."""
    wheels = _build_wheels(p, log)
    _warm_up(wheels.stepper, log)
    return wheels


def _warm_up(stepper: Stepper | VehicleStepper, log: Any) -> None:
    """Take one step and go back: the kernel is compiled before the node says ready.

    numba compiles a stepping kernel on its first use after an install or an upgrade
    (25.6 s measured for the kernel with a support defect, load 5): inside the first
    request, past a master's response timeout (vehicle_node: 10 s) and deaf to Ctrl-C.
    """
    start = time.perf_counter()
    held = {}
    if stepper.coupling == "displacement":  # the wheels stay where they are
        zw = np.asarray(stepper.wheel_displacement, dtype=float)
        held["wheel_displacement"] = zw[None] if zw.ndim else zw.reshape(1)
    state = stepper.save_state()
    stepper.advance(1, **held)
    stepper.restore_state(state)
    elapsed = time.perf_counter() - start
    if elapsed > 1.0:
        log.info(f"stepping kernel compiled in {elapsed:.1f} s (first use after an install)")


def _build_wheels(p: dict[str, Any], log: Any) -> Wheels:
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
    found = support_defects(p, model.track)
    if vrange is not None:
        rows, settings = speed_rows_for(p, offsets, vrange, model.track, log)
        laws: Any = ()
        if found:
            rows = _defect_rows(rows, p, model.track, found, settings)
            laws = rows.laws
        stepper = VehicleStepper(rows, wheel, contact, speed=p["speed"] or vrange[0],
                                 laws=laws, **kwargs)  # fmt: skip
        return Wheels(stepper, offsets, varying=True)
    if found:
        if len(offsets) == 1:
            vehicle, data = _defective_single(p, model.track, found, log)
        elif p["green_matrix_file"]:
            raise StartupError(
                "support_defects with several wheels take the matrices from the cache: "
                "leave green_matrix_file empty"
            )
        else:
            vehicle, data = vehicle_green_for(p, offsets, model.track, log), None
        rows = _defect_rows(vehicle, p, model.track, found, None, data)
        log.info(f"support defects {', '.join(d.spec() for d in found)}: "
                 f"{rows.n_sources} correction forces, zone {p['defect_zone']:g} m")  # fmt: skip
        return Wheels(VehicleStepper(rows, wheel, contact, laws=rows.laws, **kwargs), offsets)
    if len(offsets) == 1:
        green = green_matrix_for(p, model.track, log)
        return Wheels(Stepper(green, wheel, contact, **kwargs), offsets)
    vehicle = vehicle_green_for(p, offsets, model.track, log)
    return Wheels(VehicleStepper(vehicle, wheel, contact, **kwargs), offsets)
