"""The FMU-backed sides of the co-simulation master (fmpy ``FMU2Slave``).

:func:`wheelrail_ros.model.bogie_coupling.run_master` is the one master loop of every
vehicle here; these are its track and vehicle sides on FMUs: :class:`FMUTrack` (a
``WheelRailTrack`` FMU with one wheel or several, ``wheel_<i>.`` names), :class:`FMUBogie`
(``BogieVehicle``), :class:`FMUQuarter` (``QuarterVehicle``), over :class:`Slave`, an
``FMU2Slave`` with a recording logger and variables by name.
"""

from __future__ import annotations

import numpy as np

from ..model.bogie import Bogie
from ..model.bogie_coupling import SubsystemError
from ..model.excitation import Excitation
from ..model.parameters import Contact, Wheel
from ..model.vehicle import QuarterVehicle
from .build import VEHICLE_COUPLINGS

BOGIE_COUPLINGS = {"displacement": 0, "wheel": 1}
BOGIE_PARAMETERS = ("frame_mass", "frame_pitch_inertia", "wheelbase", "unsprung_mass",
                    "stiffness", "damping", "body_load", "gravity")  # fmt: skip


class Slave:
    """An FMU2Slave with a recording logger and variables by name."""

    def __init__(self, unzipdir: str, name: str):
        import fmpy
        from fmpy import read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        md = read_model_description(unzipdir)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.messages: list[str] = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=self._callbacks)
        self.fmu.setupExperiment(startTime=0.0)

    def _log(self, env, name, status, category, message):  # noqa: ANN001, ANN202
        self.messages.append(message.decode(errors="replace"))

    def set(self, **values: float | int | str) -> None:
        """Set variables by name (Real, Integer/Enumeration, Boolean or String)."""
        for name, value in values.items():
            vr, kind = [self.vr[name]], self.types[name]
            if kind == "Real":
                self.fmu.setReal(vr, [float(value)])
            elif kind in ("Integer", "Enumeration"):
                self.fmu.setInteger(vr, [int(value)])
            elif kind == "Boolean":
                self.fmu.setBoolean(vr, [bool(value)])
            else:
                self.fmu.setString(vr, [str(value)])

    def get(self, *names: str) -> list[float]:
        """Return Real variables by name."""
        return list(self.fmu.getReal([self.vr[n] for n in names]))

    def lost(self) -> bool:
        """Return the track's contact_loss: P = 0 at a sub-step of the last step."""
        return bool(self.fmu.getBoolean([self.vr["contact_loss"]])[0])

    def slope(self, name: str, value: float) -> None:
        """Set the first derivative of a Real input over the next step."""
        self.fmu.setRealInputDerivatives([self.vr[name]], [1], [value])

    def close(self) -> None:
        """Terminate and free the instance."""
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()


def _wheel(i: int, name: str) -> str:
    return f"wheel_{i}.{name}"


class FMUTrack:
    """The track side of the master on a ``WheelRailTrack`` FMU with the vehicle's wheels.

    ``offsets``: the vehicle's wheel offsets (the FMU's ``wheel_<i>.offset`` must match;
    one wheel: the single-wheel FMU's unprefixed names). ``speed`` in :meth:`advance`
    goes to the FMU's ``speed`` input with its derivative (an FMU built for a speed
    range; ``initial_speed`` is the speed input at initialization).
    """

    def __init__(self, slave: Slave, offsets: tuple[float, ...], wheel: Wheel,
                 contact: Contact, wheel_inside: bool, profile: str,
                 excitation: Excitation | None,
                 initial_speed: float | None = None) -> None:  # fmt: skip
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
        if initial_speed is not None:  # a varying-speed FMU: its history is at this speed
            slave.set(speed=initial_speed)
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


class FMUBogie:
    """The bogie side of the master on a ``BogieVehicle`` FMU."""

    def __init__(self, slave: Slave, bogie: Bogie, coupling: str, z_u0: np.ndarray,
                 v_u0: np.ndarray | None = None) -> None:  # fmt: skip
        self.slave = slave
        v_u0 = np.zeros(2) if v_u0 is None else v_u0
        slave.set(coupling=BOGIE_COUPLINGS[coupling], initial_displacement_0=z_u0[0],
                  initial_displacement_1=z_u0[1], initial_velocity_0=v_u0[0],
                  initial_velocity_1=v_u0[1],
                  **{name: getattr(bogie, name) for name in BOGIE_PARAMETERS})  # fmt: skip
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


class FMUQuarter:
    """The vehicle side of the master on a ``QuarterVehicle`` FMU (arrays of one wheel).

    The FMU has no initial wheel velocity: its wheel starts at rest (as
    ``cosimulate_braking(..., start_at_rest=True)``).
    """

    def __init__(self, slave: Slave, vehicle: QuarterVehicle, coupling: str, z_u0: float):
        self.slave = slave
        slave.set(coupling=VEHICLE_COUPLINGS[coupling], sprung_mass=vehicle.sprung_mass,
                  unsprung_mass=vehicle.unsprung_mass, stiffness=vehicle.stiffness,
                  damping=vehicle.damping, gravity=vehicle.gravity,
                  initial_displacement=z_u0)  # fmt: skip
        slave.fmu.enterInitializationMode()
        slave.fmu.exitInitializationMode()

    def set_wheels(self, z_u, v_u) -> None:  # noqa: ANN001
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        self.slave.set(wheel_displacement_in=z_u[0], wheel_velocity_in=v_u[0])

    def set_forces(self, force) -> None:  # noqa: ANN001
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        self.slave.set(contact_force=force[0])

    def step(self, t: float, h: float) -> None:
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        self.slave.fmu.doStep(t, h)

    def loads(self) -> np.ndarray:
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        return np.array(self.slave.get("wheel_load"))

    def wheels(self) -> tuple[np.ndarray, np.ndarray]:
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        z, v = self.slave.get("wheel_displacement", "wheel_velocity")
        return np.array([z]), np.array([v])

    def frame(self) -> np.ndarray:
        """See :class:`~wheelrail_ros.model.bogie_coupling.Vehicle`."""
        return np.array(self.slave.get("sprung_displacement", "sprung_velocity"))
