"""FMI co-simulation of the braking quarter vehicle (issue 20).

``QuarterVehicle.fmu`` on a one-wheel ``WheelRailTrack.fmu`` built for a speed range,
with the master of :func:`wheelrail_ros.model.braking.cosimulate_braking`.

The loop is :func:`wheelrail_ros.model.bogie_coupling.run_master` with FMU-backed sides:
:class:`FMUQuarter` (the ``QuarterVehicle`` FMU) and
:class:`~wheelrail_ros.fmi.bogie.FMUTrack` (one wheel, unprefixed names). Per
communication step the track gets the speed ``v(t_k)`` on its ``speed`` input and the
slope ``(v(t_k+1) - v(t_k)) / H`` by ``fmi2SetRealInputDerivatives``; the in-process
stepper gets the same speed at its sub-steps, so both integrate the same contact
positions. A rail irregularity is given to both as the same profile (the FMU's
``profile_file``; in-process a :class:`~wheelrail_ros.model.excitation.Profile` of the
same samples), so both see the same interpolated values at any position.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..model.bogie_coupling import BogieCosimResult, _check, run_master
from ..model.coupling import DEFAULT_CONTACT, MAX_FORCE_RATIO, MAX_SEPARATION, _steps
from ..model.excitation import Excitation, Profile
from ..model.parameters import Contact, Wheel
from ..model.speed_profile import SpeedProfile
from ..model.vehicle import QuarterVehicle
from .sides import FMUQuarter, FMUTrack, Slave


def sampled_profile(
    excitation: Excitation, start: float, end: float, spacing: float = 1e-4
) -> Profile:
    """Return ``excitation`` sampled every ``spacing`` m over [start, end] as a profile."""
    x = np.arange(start - 2 * spacing, end + 2 * spacing, spacing)
    return Profile(x, np.asarray(excitation(x), dtype=float))


def write_profile_csv(path: str | os.PathLike[str], profile: Profile) -> None:
    """Write a profile as the track FMU's CSV (x_m, z_r_m), every digit kept."""
    with open(path, "w") as fh:
        fh.write("x_m,z_r_m\n")
        fh.writelines(f"{a!r},{b!r}\n" for a, b in zip(profile.x, profile.z, strict=True))


def _refused(rejections: int) -> None:
    """Raise if the track FMU refused speeds (outside its range: it kept the last one)."""
    if rejections:
        raise RuntimeError(f"the track FMU refused {rejections} speed(s) outside its speed "
                           "range (built with wheelrail fmu --speed-range): the run is not the "
                           "profile's")  # fmt: skip


def cosimulate_braking_fmi(
    green: Any,
    vehicle: QuarterVehicle,
    duration: float,
    step: float,
    *,
    track_fmu: str | os.PathLike[str],
    speed: SpeedProfile | None = None,
    coupling: str = "wheel",
    order: str = "jacobi",
    profile: Profile | None = None,
    contact: Contact = DEFAULT_CONTACT,
    vehicle_fmu: str | os.PathLike[str] | None = None,
    max_force_ratio: float = MAX_FORCE_RATIO,
    max_separation: float = MAX_SEPARATION,
) -> BogieCosimResult:
    """:func:`~wheelrail_ros.model.braking.cosimulate_braking` over FMI (fmpy).

    ``green``: the track's rows (for dt and the run's length; the FMU holds its own);
    ``track_fmu``: a one-wheel ``WheelRailTrack.fmu`` built for the speed range;
    ``profile``: the rail irregularity as samples (:func:`sampled_profile`), written to
    the FMU's ``profile_file``. Compare with ``cosimulate_braking(...,
    excitation=profile, start_at_rest=True)``.
    """
    from fmpy import extract
    from fmpy.fmi1 import FMICallException

    from .master import build_vehicle_fmu

    _check(coupling, order)
    dt = green.settings.dt if hasattr(green, "settings") else green.dt
    n, sub = _steps(duration, dt, step)
    h = sub * dt
    v = None
    if speed is not None:
        speed.check_duration(n * h)
        v = lambda t: float(speed.speed(t))  # noqa: E731
    wheel = Wheel(vehicle.unsprung_mass, vehicle.static_load)
    slaves: list[Slave] = []
    with tempfile.TemporaryDirectory(prefix="wheelrail-braking-") as tmp:
        tmp_path = Path(tmp)
        if vehicle_fmu is None:
            vehicle_fmu = build_vehicle_fmu(tmp_path / "QuarterVehicle.fmu", vehicle)
        profile_file = ""
        if profile is not None:
            profile_file = str(tmp_path / "profile.csv")
            write_profile_csv(profile_file, profile)
        try:
            slaves.append(Slave(extract(str(track_fmu), unzipdir=str(tmp_path / "t")), "track"))
            track = FMUTrack(slaves[0], (0.0,), wheel, contact, coupling == "wheel",
                             profile_file, profile, None if v is None else v(0.0))  # fmt: skip
            z0 = float(track.outputs()["wheel_displacement"][0])
            slaves.append(Slave(extract(str(vehicle_fmu), unzipdir=str(tmp_path / "v")), "car"))
            side = FMUQuarter(slaves[1], vehicle, coupling, z0)
            result = run_master(
                track, side, vehicle.static_load, n, sub, h, coupling=coupling, order=order,
                speed=v, max_force_ratio=max_force_ratio, max_separation=max_separation,
            )  # fmt: skip
            if "speed_rejections" in slaves[0].vr:
                _refused(int(slaves[0].fmu.getInteger([slaves[0].vr["speed_rejections"]])[0]))
            return result
        except FMICallException as exc:
            messages = "; ".join(m for s in slaves for m in s.messages) or str(exc)
            raise RuntimeError(f"FMU error: {messages}") from None
        finally:
            for s in slaves:
                s.close()


def braking_in_libcosim(
    track_fmu: str | os.PathLike[str],
    vehicle_fmu: str | os.PathLike[str],
    speed: SpeedProfile,
    duration: float,
    step: float,
    *,
    initial_displacement: float,
    profile_file: str | os.PathLike[str] | None = None,
) -> dict[str, np.ndarray]:
    """Run the braking quarter vehicle, wheel inside the track, in OSP libcosim.

    The second importer: ``libcosimpy``'s fixed-step master (Jacobi: both FMUs step
    from the values of t_k, then the connections carry the outputs) with the connections
    of ``wheelrail ssp`` (the track's ``wheel_displacement_out``, ``wheel_velocity`` to
    the vehicle, the vehicle's ``wheel_load`` to the track's ``static_load``) and the
    track's ``speed`` set before every step by an override manipulator. libcosim holds
    inputs over a step (it sets no input derivatives), so the speed given is the step's
    mean speed ``(x(t_k+1) - x(t_k)) / H``, which brings the contact point to the exact
    position at t_k+1 up to the stepper's start of a call from the last speed (about
    ``a dt / 2`` per step of the speed's change, ``|a| T dt / 2`` over T s).
    ``initial_displacement``: the track's preloaded wheel displacement at t = 0 (the
    vehicle's start). ``profile_file``: the track FMU's irregularity CSV (absolute path).
    Returns ``time`` (t_1 .. t_n), ``force``, ``position``, ``wheel_displacement``,
    ``sprung_displacement`` at the communication points. Raises ValueError unless
    ``duration`` is a whole number of steps, RuntimeError when libcosim refuses a call or
    the track FMU refused a speed (outside its range), ImportError without libcosimpy.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    n = int(round(duration / step)) if step > 0 and math.isfinite(step) else 0
    if n < 1 or not math.isclose(n * step, duration, rel_tol=1e-9):
        raise ValueError(f"duration {duration:g} s must be a whole number (>= 1) of steps "
                         f"{step:g} s")  # fmt: skip
    speed.check_duration(n * step)
    log_output_level(CosimLogLevel.ERROR)  # it warns that FMI 2 enumerations are ignored
    ex = CosimExecution.from_step_size(step_size=int(round(step * 1e9)))

    def add(path: str | os.PathLike[str], name: str) -> tuple[int, dict[str, int]]:
        index = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
        return index, {v.name.decode(): v.reference for v in ex.slave_variables(index)}

    (t, tr), (v, vr) = add(track_fmu, "track"), add(vehicle_fmu, "vehicle")

    def check(ok: object, what: str) -> None:
        if ok is False or (isinstance(ok, int) and not isinstance(ok, bool) and ok < 0):
            raise RuntimeError(f"libcosim refused {what}")

    for index, refs, name, value in ((t, tr, "wheel_inside", True), (t, tr, "preloaded", True),
                                     (v, vr, "wheel_inside", True)):  # fmt: skip
        check(ex.boolean_initial_value(index, refs[name], value), name)
    check(ex.real_initial_value(t, tr["speed"], float(speed.speed(0.0))), "speed")
    check(ex.real_initial_value(v, vr["initial_displacement"], initial_displacement),
          "initial_displacement")  # fmt: skip
    if profile_file is not None:
        check(ex.string_initial_value(t, tr["profile_file"], str(profile_file)), "profile_file")
    for a, ra, b, rb in ((t, tr["wheel_displacement_out"], v, vr["wheel_displacement_in"]),
                         (t, tr["wheel_velocity"], v, vr["wheel_velocity_in"]),
                         (v, vr["wheel_load"], t, tr["static_load"])):  # fmt: skip
        check(ex.connect_real_variables(a, ra, b, rb), "a connection")
    manipulator = CosimManipulator.create_override()
    check(ex.add_manipulator(manipulator), "the override manipulator")
    observer = CosimObserver.create_last_value()
    check(ex.add_observer(observer), "the observer")
    x = np.asarray(speed.distance(np.arange(n + 1) * step), dtype=float)
    track_out = [tr[name] for name in ("contact_force", "position", "wheel_displacement_out")]
    rows = []
    for k in range(n):
        check(manipulator.slave_real_values(t, [tr["speed"]], [(x[k + 1] - x[k]) / step]),
              "the speed")  # fmt: skip
        check(ex.step(), f"step {k}")
        rows.append(observer.last_real_values(t, track_out)
                    + observer.last_real_values(v, [vr["sprung_displacement"]]))  # fmt: skip
    _refused(int(observer.last_integer_values(t, [tr["speed_rejections"]])[0]))
    out = np.array(rows, dtype=float).reshape(n, 4)
    return {"time": np.arange(1, n + 1) * step, "force": out[:, 0], "position": out[:, 1],
            "wheel_displacement": out[:, 2], "sprung_displacement": out[:, 3]}  # fmt: skip
