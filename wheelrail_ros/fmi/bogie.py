"""FMI co-simulation of the bogie on the two-wheel track: the bogie FMU and its master.

:func:`build_bogie_fmu` builds ``BogieVehicle.fmu`` (FMI 2.0 CS, ``fmu/bogie/model.c``
behind the common glue in ``fmu/src``): the bogie of :mod:`wheelrail_ros.model.bogie`,
integrated exactly over each ``fmi2DoStep`` with its inputs held.

:func:`cosimulate_bogie_fmi` runs :func:`wheelrail_ros.model.bogie_coupling.run_master`
(the very loop of the in-process co-simulation) with FMU-backed subsystems: the bogie
FMU, and the two-wheel track FMU (``wheelrail fmu --wheels 0,L``, variables
``wheel_<i>.*``) or, with ``track="python"``, the in-process 2-wheel stepper. Per wheel:

- wheel-inside coupling: the track's ``wheel_<i>.wheel_displacement_out``,
  ``wheel_<i>.wheel_velocity`` -> the bogie's ``wheel_<i>.wheel_displacement_in``,
  ``wheel_<i>.wheel_velocity_in`` (held); the bogie's ``wheel_<i>.wheel_load`` -> the
  track's ``wheel_<i>.static_load`` (held);
- displacement coupling: the track's ``wheel_<i>.contact_force`` -> the bogie's
  ``wheel_<i>.contact_force`` (held); the bogie's ``wheel_<i>.wheel_displacement`` -> the
  track's ``wheel_<i>.wheel_displacement`` with its slope by
  ``fmi2SetRealInputDerivatives``.

A rail irregularity goes to the track FMU as one profile CSV sampled at every contact
position of both wheels (the union of the two grids, so the FMU's interpolation
returns the very values the in-process stepper sees).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import uuid
from pathlib import Path

import numpy as np

from .. import __version__
from ..model.bogie import Bogie
from ..model.bogie_coupling import (
    BogieCosimResult,
    StepperTrack,
    _check,
    _check_offsets,
    run_master,
)
from ..model.coupling import DEFAULT_CONTACT, MAX_FORCE_RATIO, MAX_SEPARATION, _steps
from ..model.excitation import Excitation
from ..model.parameters import Contact, Wheel
from ..model.vehicle_green import VehicleGreen
from . import build as fmu_build
from .sides import BOGIE_COUPLINGS, BOGIE_PARAMETERS, FMUBogie, FMUTrack, Slave

BOGIE_MODEL_IDENTIFIER = "BogieVehicle"
TRACKS = ("fmu", "python")


def build_bogie_fmu(
    output_path: str | os.PathLike[str], bogie: Bogie | None = None, *,
    coupling: str = "wheel",
) -> Path:  # fmt: skip
    """Build ``BogieVehicle.fmu`` (FMI 2.0 CS) with ``bogie``'s parameters as start values.

    ``coupling`` is the start value of the ``coupling`` parameter ("wheel" for the
    wheels inside the track, or "displacement"); both can be chosen at run time.
    Raises ValueError for bad arguments and FMUBuildError (a RuntimeError) for
    compiler problems.
    """
    if coupling not in BOGIE_COUPLINGS:
        raise ValueError(f"coupling must be one of {', '.join(BOGIE_COUPLINGS)}, got {coupling!r}")
    bogie = bogie or Bogie()
    output = Path(output_path)
    if not output.parent.is_dir():
        raise ValueError(f"cannot write {output}: no such directory {output.parent}")
    src_root = fmu_build.fmu_source_dir()
    files = [src_root / "bogie" / "model.c"]
    files += [src_root / "src" / n for n in fmu_build._c_sources(2)[1:] + fmu_build._GLUE_HEADERS]
    identity = {
        "format": f"{BOGIE_MODEL_IDENTIFIER}/1",
        "version": __version__,
        "bogie": [getattr(bogie, name) for name in BOGIE_PARAMETERS],
        "coupling": coupling,
        "sources": [hashlib.sha256(p.read_bytes()).hexdigest() for p in files],
    }
    hash_ = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()
    values = {name.upper(): fmu_build._num(getattr(bogie, name)) for name in BOGIE_PARAMETERS}
    values.update({
        "GUID": "{" + str(uuid.UUID(hash_[:32])) + "}",
        "VERSION": __version__,
        "STATIC_LOAD": fmu_build._num(bogie.static_load),
        "COUPLING": str(BOGIE_COUPLINGS[coupling]),
        "WHEEL_INSIDE": fmu_build._bool(coupling == "wheel"),
        "MAX_CONTACT_FORCE": fmu_build._num(fmu_build.MAX_CONTACT_FORCE),
        "MAX_DISPLACEMENT": fmu_build._num(fmu_build.MAX_DISPLACEMENT),
        "MAX_WHEEL_VELOCITY": fmu_build._num(fmu_build.MAX_WHEEL_VELOCITY),
    })  # fmt: skip
    fmu_build._build(BOGIE_MODEL_IDENTIFIER, 2, values, {}, output)
    return output


def write_bogie_profile(path: str | os.PathLike[str], excitation: Excitation, step_length: float,
                        n_points: int, wheelbase: float) -> None:  # fmt: skip
    """Sample ``excitation`` at every contact position of both wheels as one profile CSV.

    The leading wheel is at ``k V dt``, the trailing one ``wheelbase`` behind:
    the union of both grids (sorted, duplicates within 1 nm merged).
    """
    k = np.arange(-1, n_points + 2) * step_length
    x = np.unique(np.round(np.concatenate([k, k - wheelbase]), 12))
    z = np.asarray(excitation(x), dtype=float)
    with open(path, "w") as fh:
        fh.write("x_m,z_r_m\n")
        fh.writelines(f"{a!r},{b!r}\n" for a, b in zip(x.tolist(), z.tolist(), strict=True))


def cosimulate_bogie_fmi(
    green: VehicleGreen,
    bogie: Bogie,
    duration: float,
    step: float,
    *,
    coupling: str = "wheel",
    order: str = "jacobi",
    excitation: Excitation | None = None,
    contact: Contact = DEFAULT_CONTACT,
    track: str = "fmu",
    track_fmu: str | os.PathLike[str] | None = None,
    vehicle_fmu: str | os.PathLike[str] | None = None,
    max_force_ratio: float = MAX_FORCE_RATIO,
    max_separation: float = MAX_SEPARATION,
) -> BogieCosimResult:
    """:func:`~wheelrail_ros.model.bogie_coupling.cosimulate_bogie` with the bogie FMU.

    ``track="fmu"``: against the two-wheel track FMU (``track_fmu``, or built from
    ``green`` in a temporary folder); ``track="python"``: against the in-process
    2-wheel stepper (the bogie FMU alone under test). ``vehicle_fmu``: a prebuilt
    ``BogieVehicle.fmu`` (else built). The parameters are set on the FMUs from
    ``bogie`` and ``contact`` in any case.
    """
    from fmpy import extract
    from fmpy.fmi1 import FMICallException

    _check(coupling, order)
    if track not in TRACKS:
        raise ValueError(f"track must be one of {', '.join(TRACKS)}, got {track!r}")
    dt = green.settings.dt
    n, sub = _steps(duration, dt, step)
    h = sub * dt
    wheel_inside = coupling == "wheel"
    wheel = Wheel(bogie.unsprung_mass, bogie.static_load)
    slaves: list[Slave] = []
    with tempfile.TemporaryDirectory(prefix="wheelrail-bogie-") as tmp:
        tmp_path = Path(tmp)
        if vehicle_fmu is None:
            vehicle_fmu = build_bogie_fmu(tmp_path / "BogieVehicle.fmu", bogie)
        try:
            if track == "python":
                _check_offsets(green, bogie)
                track_side = StepperTrack(green, wheel, contact, wheel_inside, excitation)
            else:
                if track_fmu is None:
                    track_fmu = fmu_build.build_fmu(
                        green, tmp_path / "WheelRailTrack.fmu",
                        wheel=wheel, contact=contact,
                    )  # fmt: skip
                profile = ""
                if excitation is not None:
                    profile = str(tmp_path / "profile.csv")
                    write_bogie_profile(profile, excitation, green.settings.speed * dt, n * sub,
                                        bogie.wheelbase)  # fmt: skip
                slaves.append(Slave(extract(str(track_fmu), unzipdir=str(tmp_path / "t")),
                                     "track"))  # fmt: skip
                track_side = FMUTrack(slaves[-1], bogie.offsets, wheel, contact, wheel_inside,
                                      profile, excitation)  # fmt: skip
            start = track_side.outputs()
            slaves.append(Slave(extract(str(vehicle_fmu), unzipdir=str(tmp_path / "v")),
                                 "bogie"))  # fmt: skip
            vehicle = FMUBogie(slaves[-1], bogie, coupling, start["wheel_displacement"],
                               start["wheel_velocity"])  # fmt: skip
            return run_master(
                track_side, vehicle, bogie.static_load, n, sub, h, coupling=coupling, order=order,
                max_force_ratio=max_force_ratio, max_separation=max_separation,
            )  # fmt: skip
        except FMICallException as exc:
            messages = "; ".join(m for s in slaves for m in s.messages) or str(exc)
            raise RuntimeError(f"FMU error: {messages}") from None
        finally:
            for s in slaves:
                s.close()


__all__ = ["BOGIE_MODEL_IDENTIFIER", "FMUBogie", "FMUTrack", "build_bogie_fmu",
           "cosimulate_bogie_fmi", "write_bogie_profile"]  # fmt: skip
