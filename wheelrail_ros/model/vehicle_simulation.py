"""Batch runs of N wheels on one rail (:class:`~.vehicle_stepper.VehicleStepper`).

:func:`simulate_vehicle` is :func:`~.simulation.simulate` for a vehicle: every
wheel's histories become a :class:`~.simulation.SimulationResult` of their own
(its positions are its contact point's, ``start - a_i + V t``), so each wheel
has the single-wheel statistics; :meth:`VehicleResult.summary` adds those of the
whole vehicle. A rail irregularity is seen by every wheel at its own position;
a wheel defect (``wheel_excitation``) only by its wheel, at that wheel's contact
position along the track.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from .excitation import Excitation, ExcitationError, combine
from .parameters import Contact, Wheel, parameter_hash
from .simulation import MAX_STEPS, SimulationResult, describe, steps_for_duration
from .vehicle_green import VehicleGreen
from .vehicle_stepper import VehicleStepper, _per_wheel

Real = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True, eq=False)
class VehicleResult:
    """The run of N wheels: one :class:`SimulationResult` per wheel, in the order given.

    Attributes
    ----------
    offsets : tuple of float
        ``a_i``, m behind the leading wheel.
    wheels : tuple of SimulationResult
        Wheel i's histories (positions: its contact point).
    """

    offsets: tuple[float, ...]
    wheels: tuple[SimulationResult, ...]
    #: With support defects: ``DefectRows.receivers`` of the run and the rows' summary.
    defects: dict[str, Any] | None = None

    def summary(self, window: tuple[float, float] | None = None) -> dict[str, Any]:
        """Statistics of the whole vehicle, and ``wheels``: one summary per wheel.

        Per wheel: ``offset_m`` and every key of
        :meth:`SimulationResult.summary`. For the vehicle, over the same window:
        ``force_min_n`` / ``force_max_n`` over all wheels, ``force_mean_n`` and
        the displacement means averaged over the wheels, ``force_rms_dynamic_n``
        the RMS over all wheels of each one's dynamic force; over the whole run
        ``peak_force_n`` (with ``peak_time_s`` and ``peak_wheel``),
        ``contact_loss_s`` (intervals where some wheel has P = 0) and
        ``impacts`` (every wheel's, with ``wheel``, in time order).
        """
        per = [w.summary(window) for w in self.wheels]
        peak = int(np.argmax([s["peak_force_n"] for s in per]))
        impacts = sorted(
            ({**imp, "wheel": i} for i, s in enumerate(per) for imp in s["impacts"]),
            key=lambda imp: imp["time_s"],
        )
        top = {
            "n_wheels": len(self.wheels),
            "force_min_n": min(s["force_min_n"] for s in per),
            "force_max_n": max(s["force_max_n"] for s in per),
            "force_mean_n": float(np.mean([s["force_mean_n"] for s in per])),
            "force_rms_dynamic_n": float(
                np.sqrt(np.mean([s["force_rms_dynamic_n"] ** 2 for s in per]))
            ),
            "rail_displacement_mean_m": float(
                np.mean([s["rail_displacement_mean_m"] for s in per])
            ),
            "wheel_displacement_mean_m": float(
                np.mean([s["wheel_displacement_mean_m"] for s in per])
            ),
            "peak_force_n": per[peak]["peak_force_n"],
            "peak_time_s": per[peak]["peak_time_s"],
            "peak_wheel": peak,
            "window_s": per[0]["window_s"],
            "bays": per[0]["bays"],
            "contact_loss_s": self._any_loss(),
            "impacts": impacts,
        }
        wheels = [{"offset_m": a, **s} for a, s in zip(self.offsets, per, strict=True)]
        return {**top, "wheels": wheels}

    def _any_loss(self) -> list[list[float]]:
        """Intervals ``[start, end]`` (s) where at least one wheel has P == 0."""
        lost = np.any([w.force_n == 0.0 for w in self.wheels], axis=0)
        if not lost.any():
            return []
        t = self.wheels[0].time_s
        edges = np.diff(np.concatenate(([0], lost.astype(np.int8), [0])))
        first, after = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        return [
            [float(t[a]), float(t[b]) if b < t.size else float(t[-1])]
            for a, b in zip(first, after, strict=True)
        ]


def simulate_vehicle(
    green: VehicleGreen,
    wheels: Wheel | Sequence[Wheel],
    contacts: Contact | Sequence[Contact],
    duration: float,
    excitation: Excitation | Sequence[Excitation] | None = None,
    wheel_excitation: Mapping[int, Excitation] | None = None,
    *,
    start: float = 0.0,
    initial: str = "preloaded",
    coupling: str = "wheel",
    contact_law: str = "hertz",
    static_load: npt.ArrayLike | None = None,
    wheel_displacement: npt.ArrayLike | None = None,
    progress: Any = None,
    support_defects: Sequence[Any] = (),
    defect_rows: Any = None,
) -> VehicleResult:
    """Run N wheels on one rail for ``duration`` seconds.

    Parameters
    ----------
    green : VehicleGreen
        The wheels' matrices (fix V, dt, the memory and the offsets).
    wheels, contacts : Wheel / Contact, or one per wheel
        Mass and static load; Hertz constant (and linear k_H).
    duration : float
        Simulated time, s (``round(duration / dt)`` steps).
    excitation : Excitation or sequence of them, optional
        Rail irregularity z_r(x), seen by every wheel at its own contact point.
    wheel_excitation : mapping of int to Excitation, optional
        Wheel i's own defect (a flat: ``Indentation(..., circumference=C)``), at
        wheel i's contact position along the track.
    start : float
        The leading contact point at t = 0, m, a multiple of V dt.
    initial, coupling, contact_law
        As :class:`VehicleStepper`.
    static_load, wheel_displacement : array_like, shape (n_steps, N), optional
        P0 or z_w per step and wheel.
    progress : callable, optional
        Called as ``progress("simulate", fraction)``.
    support_defects : sequence of Defect, optional
        Local support defects of the track (``docs/defects.md``): their correction
        forces join the run as unknowns of :class:`~.defect_rows.DefectRows` (or give
        ``defect_rows``, made for ``green``).
    """
    s = green.settings
    duration, n_steps = steps_for_duration(duration, s.dt)
    n = len(green.offsets)
    if n_steps * n > MAX_STEPS:
        raise ValueError(f"duration {duration:g} s is {n_steps} steps of {n} wheels, too many")
    rows: Any = green
    if support_defects and defect_rows is None:
        from .defect_rows import DefectRows

        defect_rows = DefectRows.for_green(green, green.track, support_defects)
    if defect_rows is not None:
        rows = defect_rows
    stepper = VehicleStepper(
        rows, wheels, contacts, coupling=coupling, contact_law=contact_law, start=start,
        initial=initial, laws=() if defect_rows is None else defect_rows.laws,
    )  # fmt: skip
    if isinstance(excitation, Excitation) or excitation is None:
        rail = excitation if excitation is not None else combine(())
    else:
        rail = combine(list(excitation))
    own = dict(wheel_excitation or {})
    for i in own:
        if int(i) != i or not 0 <= i < n:
            raise ValueError(f"wheel excitation for wheel {i!r}: there are wheels 0..{n - 1}")
    per_wheel = [combine([rail, own[i]]) if i in own else rail for i in range(n)]
    x = stepper.positions(n_steps)
    zr = np.empty((n_steps, n))
    for i, exc in enumerate(per_wheel):
        zr[:, i] = np.asarray(exc(x[:, i]), dtype=float)
        if not np.all(np.isfinite(zr[:, i])):
            k = int(np.flatnonzero(~np.isfinite(zr[:, i]))[0])
            raise ValueError(f"the excitation of wheel {i} is not finite at x = {x[k, i]:.6g} m")
    if initial == "preloaded":
        z0 = np.empty(n)
        for i, exc in enumerate(per_wheel):
            try:
                z0[i] = float(np.asarray(exc(np.array([start - green.offsets[i]])))[0])
            except ExcitationError:  # e.g. a profile that begins one step after the start
                z0[i] = zr[0, i]
        stepper.reset("preloaded", roughness=z0)
    report = progress or (lambda stage, fraction: None)
    chunk = max(4000, -(-n_steps // 100))
    parts: dict[str, list[Real]] = {}
    report("simulate", 0.0)
    for lo in range(0, n_steps, chunk):
        hi = min(n_steps, lo + chunk)
        out = stepper.advance(
            roughness=zr[lo:hi],
            static_load=None if static_load is None else np.asarray(static_load)[lo:hi],
            wheel_displacement=(
                None if wheel_displacement is None else np.asarray(wheel_displacement)[lo:hi]
            ),
        )
        for key, value in out.items():
            parts.setdefault(key, []).append(value)
        report("simulate", hi / n_steps)
    out = {key: np.concatenate(values) for key, values in parts.items()}
    for key in ("force", "wheel_displacement", "rail_displacement"):
        bad = ~np.isfinite(out[key])
        if bad.any():
            k, i = np.argwhere(bad)[0]
            raise ValueError(
                f"the simulation diverged: {key} of wheel {i} is not finite at "
                f"t = {out['time'][k]:.6g} s"
            )
    wheel_list = _per_wheel("wheels", wheels, n)
    contact_list = _per_wheel("contacts", contacts, n)
    results = []
    for i in range(n):
        results.append(
            SimulationResult(
                time_s=out["time"],
                position_m=np.ascontiguousarray(out["position"][:, i]),
                roughness_m=np.ascontiguousarray(out["roughness"][:, i]),
                force_n=np.ascontiguousarray(out["force"][:, i]),
                wheel_displacement_m=np.ascontiguousarray(out["wheel_displacement"][:, i]),
                rail_displacement_m=np.ascontiguousarray(out["rail_displacement"][:, i]),
                sleeper_displacement_m=np.full(n_steps, np.nan),
                iterations=np.ascontiguousarray(out["iterations"][:, i]),
                speed_m_s=s.speed,
                dt_s=s.dt,
                memory_s=s.memory,
                bay_m=green.track.sleeper.spacing,
                start_m=float(start - green.offsets[i]),
                initial=initial,
                coupling=coupling,
                contact_law=contact_law,
                sleeper=False,
                wheel_mass_kg=wheel_list[i].mass,
                static_load_n=wheel_list[i].static_load,
                hertz_constant=contact_list[i].hertz_constant,
                linear_stiffness_n_per_m=(
                    float(stepper.linear_stiffness[i]) if contact_law == "linear" else None
                ),
                excitation=describe(per_wheel[i]),
                track_sha256=(parameter_hash(green.track) if defect_rows is None
                              else defect_rows.hash),  # fmt: skip
                green=s,
            )
        )
    extra = None
    if defect_rows is not None:
        extra = {**defect_rows.summary(), **defect_rows.receivers(out), "rows": defect_rows}
    return VehicleResult(tuple(green.offsets), tuple(results), extra)
