"""FMI co-simulation of the quarter vehicle on the track: an fmpy master.

The two FMUs are built by :mod:`wheelrail_ros.fmi.build` (:func:`build_fmu`,
:func:`build_vehicle_fmu`, re-exported here).

:func:`cosimulate_fmi` is a fixed-step master on fmpy's ``FMU2Slave`` coupling
``WheelRailTrack.fmu`` (:func:`wheelrail_ros.fmi.build.build_fmu`) and the vehicle
FMU: the very loop of :func:`wheelrail_ros.model.coupling.cosimulate`
(:func:`wheelrail_ros.model.bogie_coupling.run_master`) with the FMU-backed sides of
:mod:`wheelrail_ros.fmi.sides` (Jacobi / Gauss-Seidel, displacement / wheel-inside
coupling, the same divergence detection at the communication points), returning the
same :class:`~wheelrail_ros.model.coupling.CosimResult`:

- displacement coupling: ``contact_force`` track -> vehicle (held); the vehicle's
  ``wheel_displacement`` -> the track's ``wheel_displacement`` with the slope set by
  ``fmi2SetRealInputDerivatives`` (Jacobi: the vehicle's ``wheel_velocity`` at t_k;
  Gauss-Seidel: (z_u,k+1 - z_u,k) / H after the vehicle's step);
- wheel-inside coupling: the track's ``wheel_displacement_out``, ``wheel_velocity``
  -> the vehicle (held); the vehicle's ``wheel_load`` -> the track's
  ``static_load`` (held; Jacobi: read before the vehicle's step, Gauss-Seidel: after).

An irregularity is given to the track FMU as a profile CSV sampled at every
contact position k V dt (passed by absolute path in ``profile_file``), so the
track sees at every sub-step exactly the values the in-process stepper sees.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from ..model.bogie_coupling import run_master
from ..model.coupling import (
    COUPLINGS,
    DEFAULT_CONTACT,
    MAX_FORCE_RATIO,
    MAX_SEPARATION,
    ORDERS,
    CosimResult,
    _one_wheel,
    _steps,
)
from ..model.excitation import Excitation
from ..model.green_matrix import GreenMatrix
from ..model.parameters import Contact, Wheel
from ..model.vehicle import QuarterVehicle
from .build import VEHICLE_COUPLINGS, VEHICLE_MODEL_IDENTIFIER, build_fmu, build_vehicle_fmu
from .sides import FMUQuarter, FMUTrack, Slave

__all__ = ["VEHICLE_COUPLINGS", "VEHICLE_MODEL_IDENTIFIER", "build_vehicle_fmu", "cosimulate_fmi",
           "write_profile"]  # fmt: skip

_Slave = Slave  # the name the importer tests use


def write_profile(
    path: str | os.PathLike[str], excitation: Excitation, step_length: float, n_points: int
) -> None:
    """Sample ``excitation`` at x = k V dt, k = -1 .. n_points + 1, as a profile CSV."""
    x = np.arange(-1, n_points + 2) * step_length
    z = np.asarray(excitation(x), dtype=float)
    with open(path, "w") as fh:
        fh.write("x_m,z_r_m\n")
        fh.writelines(f"{a!r},{b!r}\n" for a, b in zip(x.tolist(), z.tolist(), strict=True))


def cosimulate_fmi(
    green: GreenMatrix,
    vehicle: QuarterVehicle,
    duration: float,
    step: float,
    *,
    coupling: str = "displacement",
    order: str = "jacobi",
    excitation: Excitation | None = None,
    contact: Contact = DEFAULT_CONTACT,
    track_fmu: str | os.PathLike[str] | None = None,
    vehicle_fmu: str | os.PathLike[str] | None = None,
    max_force_ratio: float = MAX_FORCE_RATIO,
    max_separation: float = MAX_SEPARATION,
) -> CosimResult:
    """:func:`wheelrail_ros.model.coupling.cosimulate` over FMI (two FMUs, fmpy FMU2Slave).

    ``track_fmu``/``vehicle_fmu``: prebuilt FMUs (built from ``green``/``vehicle``
    with :func:`build_fmu`/:func:`build_vehicle_fmu`); None builds them in a
    temporary folder (the default 24 m/s matrix takes a few seconds). The
    parameters (masses, stiffness, Hertz constant, coupling) are set on the FMUs
    from ``vehicle`` and ``contact`` in any case.
    """
    from fmpy import extract
    from fmpy.fmi1 import FMICallException

    if coupling not in COUPLINGS:
        raise ValueError(f"coupling must be one of {', '.join(COUPLINGS)}, got {coupling!r}")
    if order not in ORDERS:
        raise ValueError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")
    dt = green.settings.dt
    n, sub = _steps(duration, dt, step)
    h = sub * dt
    wheel = Wheel(vehicle.unsprung_mass, vehicle.static_load)
    slaves: list[Slave] = []
    with tempfile.TemporaryDirectory(prefix="wheelrail-cosim-") as tmp:
        tmp_path = Path(tmp)
        if track_fmu is None:
            track_fmu = build_fmu(green, tmp_path / "WheelRailTrack.fmu", wheel=wheel,
                                  contact=contact)  # fmt: skip
        if vehicle_fmu is None:
            vehicle_fmu = build_vehicle_fmu(tmp_path / "QuarterVehicle.fmu", vehicle)
        profile = ""
        if excitation is not None:
            profile = str(tmp_path / "profile.csv")
            write_profile(profile, excitation, green.settings.speed * dt, n * sub)
        try:
            slaves.append(Slave(extract(str(track_fmu), unzipdir=str(tmp_path / "track")),
                                "track"))  # fmt: skip
            track = FMUTrack(slaves[0], (0.0,), wheel, contact, coupling == "wheel", profile,
                             excitation)  # fmt: skip
            z0 = float(track.outputs()["wheel_displacement"][0])
            slaves.append(Slave(extract(str(vehicle_fmu), unzipdir=str(tmp_path / "vehicle")),
                                "vehicle"))  # fmt: skip
            side = FMUQuarter(slaves[1], vehicle, coupling, z0)
            run = run_master(track, side, vehicle.static_load, n, sub, h, coupling=coupling,
                             order=order, max_force_ratio=max_force_ratio,
                             max_separation=max_separation)  # fmt: skip
        except FMICallException as exc:
            messages = "; ".join(m for s in slaves for m in s.messages) or str(exc)
            raise RuntimeError(f"FMU error: {messages}") from None
        finally:
            for s in slaves:
                s.close()
    return _one_wheel(run)
