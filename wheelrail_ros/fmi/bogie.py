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
    SubsystemError,
    _check,
    _check_offsets,
    run_master,
)
from ..model.coupling import DEFAULT_CONTACT, MAX_FORCE_RATIO, MAX_SEPARATION, _steps
from ..model.excitation import Excitation
from ..model.parameters import Contact, Wheel
from ..model.vehicle_green import VehicleGreen
from . import build as fmu_build
from .master import _Slave

BOGIE_MODEL_IDENTIFIER = "BogieVehicle"
BOGIE_COUPLINGS = {"displacement": 0, "wheel": 1}
TRACKS = ("fmu", "python")
_PARAMETERS = ("frame_mass", "frame_pitch_inertia", "wheelbase", "unsprung_mass", "stiffness",
               "damping", "body_load", "gravity")  # fmt: skip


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
        "bogie": [getattr(bogie, name) for name in _PARAMETERS],
        "coupling": coupling,
        "sources": [hashlib.sha256(p.read_bytes()).hexdigest() for p in files],
    }
    hash_ = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()
    values = {name.upper(): fmu_build._num(getattr(bogie, name)) for name in _PARAMETERS}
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


def _wheel(i: int, name: str) -> str:
    return f"wheel_{i}.{name}"


class FMUBogie:
    """The bogie side of the master on a ``BogieVehicle`` FMU."""

    def __init__(self, slave: _Slave, bogie: Bogie, coupling: str, z_u0: np.ndarray,
                 v_u0: np.ndarray | None = None) -> None:  # fmt: skip
        self.slave = slave
        v_u0 = np.zeros(2) if v_u0 is None else v_u0
        slave.set(coupling=BOGIE_COUPLINGS[coupling], initial_displacement_0=z_u0[0],
                  initial_displacement_1=z_u0[1], initial_velocity_0=v_u0[0],
                  initial_velocity_1=v_u0[1],
                  **{name: getattr(bogie, name) for name in _PARAMETERS})  # fmt: skip
        slave.fmu.enterInitializationMode()
        slave.fmu.exitInitializationMode()

    def set_wheels(self, z_u, v_u) -> None:  # noqa: ANN001
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        for i in range(2):
            self.slave.set(**{_wheel(i, "wheel_displacement_in"): z_u[i],
                              _wheel(i, "wheel_velocity_in"): v_u[i]})  # fmt: skip

    def set_forces(self, force) -> None:  # noqa: ANN001
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        self.slave.set(**{_wheel(i, "contact_force"): force[i] for i in range(2)})

    def step(self, t: float, h: float) -> None:
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        self.slave.fmu.doStep(t, h)

    def loads(self) -> np.ndarray:
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        return np.array(self.slave.get(_wheel(0, "wheel_load"), _wheel(1, "wheel_load")))

    def wheels(self) -> tuple[np.ndarray, np.ndarray]:
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        z = self.slave.get(*(_wheel(i, "wheel_displacement") for i in range(2)))
        v = self.slave.get(*(_wheel(i, "wheel_velocity") for i in range(2)))
        return np.array(z), np.array(v)

    def frame(self) -> np.ndarray:
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        return np.array(self.slave.get("frame_displacement", "frame_velocity", "frame_pitch",
                                       "frame_pitch_rate"))  # fmt: skip


class FMUTrack:
    """The track side of the master on a ``WheelRailTrack`` FMU with the vehicle's wheels.

    ``offsets``: the vehicle's wheel offsets (the FMU's ``wheel_<i>.offset`` must match;
    one wheel: the single-wheel FMU's unprefixed names). ``speed`` in :meth:`advance`
    goes to the FMU's ``speed`` input with its derivative.
    """

    def __init__(self, slave: _Slave, offsets: tuple[float, ...], wheel: Wheel,
                 contact: Contact, wheel_inside: bool, profile: str,
                 excitation: Excitation | None) -> None:  # fmt: skip
        self.slave, self.excitation, self.n = slave, excitation, len(offsets)
        names = slave.vr
        built = sum(1 for i in range(10) if _wheel(i, "contact_force") in names) or 1
        if built != self.n:
            raise ValueError(f"the track FMU is built for {built} wheel(s), the vehicle has "
                             f"{self.n} (wheelrail fmu --wheels "
                             f"{','.join(f'{a:g}' for a in offsets)})")  # fmt: skip
        if self.n > 1:
            got = [slave.get(self.name(i, "offset"))[0] for i in range(self.n)]
            if not np.allclose(got, offsets, rtol=0, atol=1e-9):
                raise ValueError(f"the track FMU's wheel offsets {got} m are not the "
                                 f"vehicle's {list(offsets)} m")  # fmt: skip
        per_wheel = {}
        for i in range(self.n):
            per_wheel[self.name(i, "wheel_mass")] = wheel.mass
            per_wheel[self.name(i, "hertz_constant")] = contact.hertz_constant
            per_wheel[self.name(i, "linear_stiffness")] = contact.linear_stiffness or 0.0
        slave.set(coupling=0 if wheel_inside else 1, initial_state=1, contact_law=0,
                  start_position=0.0, profile_file=profile, **per_wheel)  # fmt: skip
        slave.fmu.enterInitializationMode()
        for i in range(self.n):
            slave.set(**{self.name(i, "static_load"): wheel.static_load,
                         self.name(i, "irregularity"): 0.0,
                         self.name(i, "wheel_displacement"): 0.0})  # fmt: skip
        slave.fmu.exitInitializationMode()
        self.time = 0.0

    def name(self, i: int, base: str) -> str:
        """Return the FMU variable ``base`` of wheel i."""
        return base if self.n == 1 else _wheel(i, base)

    def _get(self, base: str) -> np.ndarray:
        return np.array(self.slave.get(*(self.name(i, base) for i in range(self.n))))

    def outputs(self) -> dict[str, np.ndarray]:
        """See :class:`~wheelrail_ros.model.bogie_coupling.Track`."""
        return {"force": self._get("contact_force"),
                "wheel_displacement": self._get("wheel_displacement_out"),
                "wheel_velocity": self._get("wheel_velocity"),
                "rail_displacement": self._get("rail_displacement")}  # fmt: skip

    def advance(self, sub, h, *, loads=None, wheel_displacement=None, slope=None, speed=None):  # noqa: ANN001, ANN201
        """See :class:`~wheelrail_ros.model.bogie_coupling.Track`."""
        from fmpy.fmi1 import FMICallException

        s = self.slave
        for i in range(self.n):
            if loads is not None:
                s.set(**{self.name(i, "static_load"): loads[i]})
            else:
                s.set(**{self.name(i, "wheel_displacement"): wheel_displacement[i]})
                s.slope(self.name(i, "wheel_displacement"), slope[i])
        if speed is not None:
            s.set(speed=speed[0])
            s.slope("speed", speed[1])
        try:
            s.fmu.doStep(self.time, h)
        except FMICallException:
            # the track FMU applies the library's divergence criteria: its reason is ours
            said = [m.split(" at t = ")[0] for m in s.messages if "diverged" in m]
            raise SubsystemError(said[0] if said else "track FMU error: "
                                  + "; ".join(s.messages)) from None
        self.time += h
        out = self.outputs()
        x = self._get("position")
        zr = np.zeros(self.n) if self.excitation is None else np.asarray(self.excitation(x), float)
        lost = any(bool(s.fmu.getBoolean([s.vr[self.name(i, "contact_loss")]])[0])
                   for i in range(self.n))  # fmt: skip
        return lost, out["rail_displacement"] + zr - out["wheel_displacement"]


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
    slaves: list[_Slave] = []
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
                slaves.append(_Slave(extract(str(track_fmu), unzipdir=str(tmp_path / "t")),
                                     "track"))  # fmt: skip
                track_side = FMUTrack(slaves[-1], bogie.offsets, wheel, contact, wheel_inside,
                                      profile, excitation)  # fmt: skip
            start = track_side.outputs()
            slaves.append(_Slave(extract(str(vehicle_fmu), unzipdir=str(tmp_path / "v")),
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
