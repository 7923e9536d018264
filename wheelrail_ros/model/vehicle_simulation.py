"""Batch runs of N wheels on one rail (:class:`~.vehicle_stepper.VehicleStepper`).

:func:`simulate_vehicle` is :func:`~.simulation.simulate` for a vehicle: every
wheel's histories become a :class:`~.simulation.SimulationResult` of their own
(its positions are its contact point's, ``start - a_i + V t``), so each wheel
has the single-wheel statistics; :meth:`VehicleResult.summary` adds those of the
whole vehicle. A rail irregularity is seen by every wheel at its own position;
a wheel defect (``wheel_excitation``) only by its wheel, at that wheel's contact
position along the track.

:func:`run_vehicle` and :func:`vehicle_result` are the run and the result of
every N-wheel batch run, at one speed here and along a speed profile in
:func:`~.speed_simulation.simulate_speed`: the irregularities before any step,
the preloaded start on them, chunks of steps under the divergence watch.
"""

from __future__ import annotations

import dataclasses
import types
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from .divergence import DivergenceError, Watch
from .excitation import Excitation, ExcitationError, combine
from .green_matrix import GreenMatrixSettings
from .parameters import Contact, Wheel, parameter_hash
from .roughness import band_limit
from .simulation import MAX_STEPS, SimulationResult, describe, steps_for_duration
from .vehicle_green import VehicleGreen
from .vehicle_stepper import VehicleStepper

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
        Rail irregularity z_r(x), seen by every wheel at its own contact point
        (random roughness without its sinusoids shorter than V / f_max, as
        :func:`~.simulation.simulate`).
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

    Raises
    ------
    DivergenceError
        At the first step that diverges by the criteria of :mod:`~.divergence`
        (checked per wheel), with wheel 0's histories up to it.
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
    rail = rail_excitation(excitation, s.speed / min(s.fmax_hz, 0.5 / s.dt))
    per_wheel = wheel_excitations(rail, wheel_excitation, n)
    track_sha256 = parameter_hash(green.track) if defect_rows is None else defect_rows.hash

    def result(out: dict[str, Real]) -> VehicleResult:
        return vehicle_result(
            out, stepper, per_wheel, s, start=start,
            bay=green.track.sleeper.spacing, track_sha256=track_sha256, defect_rows=defect_rows,
        )  # fmt: skip

    inputs = {"static_load": static_load, "wheel_displacement": wheel_displacement}
    return run_vehicle(stepper, per_wheel, stepper.positions(n_steps), inputs, result,
                       start=start, progress=progress)  # fmt: skip


# ------------------------------------------------- the pieces of every N-wheel batch run


def rail_excitation(
    excitation: Excitation | Sequence[Excitation] | None, shortest_wavelength: float
) -> Excitation:
    """Return the rail irregularity of a run: one, the sum of several, or none (zero).

    Random roughness keeps only its sinusoids of at least ``shortest_wavelength`` (m):
    what the matrices' band and the time step resolve (:func:`~.roughness.band_limit`).
    """
    if not isinstance(excitation, Excitation):
        excitation = combine(() if excitation is None else list(excitation))
    return band_limit(excitation, shortest_wavelength)


def wheel_excitations(
    rail: Excitation, wheel_excitation: Mapping[int, Excitation] | None, n: int
) -> list[Excitation]:
    """Return what each of the ``n`` wheels rolls over: the rail's and its own defect."""
    own = dict(wheel_excitation or {})
    for i in own:
        if int(i) != i or not 0 <= i < n:
            raise ValueError(f"wheel excitation for wheel {i!r}: there are wheels 0..{n - 1}")
    return [combine([rail, own[i]]) if i in own else rail for i in range(n)]


def run_vehicle(
    stepper: VehicleStepper,
    per_wheel: Sequence[Excitation],
    x: Real,
    inputs: Mapping[str, npt.ArrayLike | None],
    result: Callable[[dict[str, Real]], VehicleResult],
    *,
    start: float,
    progress: Any = None,
) -> VehicleResult:
    """Run ``stepper`` over the contact positions ``x`` (n_steps, N) of its wheels.

    The irregularities are evaluated (all, before any step); a preloaded stepper is
    reset onto them at ``start``; the steps go in chunks, each checked by a
    :class:`~.divergence.Watch` per wheel. ``inputs`` are more per-step arrays of
    :meth:`VehicleStepper.advance` (``position``, ``static_load``, ...; None: not
    given); ``result`` turns the concatenated histories into the run's result.

    Raises
    ------
    DivergenceError
        At the first step that diverges, with wheel 0's histories up to it.
    """
    n_steps, n = x.shape
    zr = np.empty((n_steps, n))
    for i, exc in enumerate(per_wheel):
        zr[:, i] = np.asarray(exc(x[:, i]), dtype=float)
        if not np.all(np.isfinite(zr[:, i])):
            k = int(np.flatnonzero(~np.isfinite(zr[:, i]))[0])
            raise ValueError(f"the excitation of wheel {i} is not finite at x = {x[k, i]:.6g} m")
    if stepper.initial == "preloaded":
        z0 = np.empty(n)
        for i, exc in enumerate(per_wheel):
            try:
                z0[i] = float(np.asarray(exc(np.array([start - stepper.offsets[i]])))[0])
            except ExcitationError:  # e.g. a profile that begins one step after the start
                z0[i] = zr[0, i]
        stepper.reset("preloaded", roughness=z0)
    given = {key: np.asarray(value) for key, value in inputs.items() if value is not None}
    p0 = given.get("static_load")
    watches = [
        _watch(stepper, i, zr[:, i], None if p0 is None else (p0[:, i] if p0.ndim == 2 else p0))
        for i in range(n)
    ]
    report = progress or (lambda stage, fraction: None)
    chunk = max(4000, -(-n_steps // 100))
    parts: dict[str, list[Real]] = {}
    report("simulate", 0.0)
    for lo in range(0, n_steps, chunk):
        hi = min(n_steps, lo + chunk)
        out = stepper.advance(roughness=zr[lo:hi], **{k: v[lo:hi] for k, v in given.items()})
        bad = _check(watches, out)
        for key, value in out.items():
            parts.setdefault(key, []).append(value if bad is None else value[: bad[0]])
        if bad is not None:
            done = result({key: np.concatenate(v) for key, v in parts.items()})
            raise DivergenceError(float(out["time"][bad[0]]), bad[1], done.wheels[0])
        report("simulate", hi / n_steps)
    return result({key: np.concatenate(values) for key, values in parts.items()})


def _watch(stepper: VehicleStepper, i: int, zr: Real, p0: Real | None) -> Watch:
    """Return the divergence criteria of wheel i (static compliance from the rows at t = 0)."""
    xs = np.concatenate([stepper._xs[:1], stepper._xs])
    compliance = float(stepper._row_sums(xs, 0)[0, i, i])
    green = types.SimpleNamespace(
        rail=np.array([[compliance / stepper.dt]]), settings=types.SimpleNamespace(dt=stepper.dt)
    )
    one = types.SimpleNamespace(hertz_deflection=lambda load: stepper.hertz_deflection(i, load))
    return Watch(green, stepper.wheels[i], one, zr, p0)  # type: ignore[arg-type]


def _check(watches: list[Watch], out: dict[str, Real]) -> tuple[int, str] | None:
    """Return (index, reason) of the chunk's first diverged step over all wheels, or None."""
    worst: tuple[int, str] | None = None
    for i, watch in enumerate(watches):
        one = {key: out[key][:, i] for key in ("force", "wheel_displacement", "rail_displacement")}
        bad = watch.check(one)
        if bad is not None and (worst is None or bad[0] < worst[0]):
            worst = (bad[0], bad[1] if len(watches) == 1 else f"wheel {i}: {bad[1]}")
    return worst


def vehicle_result(
    out: dict[str, Real],
    stepper: VehicleStepper,
    per_wheel: Sequence[Excitation],
    settings: GreenMatrixSettings,
    *,
    start: float,
    bay: float,
    track_sha256: str,
    defect_rows: Any = None,
    speed_history: Real | None = None,
) -> VehicleResult:
    """Return the :class:`VehicleResult` of the histories ``out`` of ``stepper``'s run.

    ``settings`` are the matrices' (at varying speed: the run's mean speed, with
    ``speed_history`` the speed at each step); ``defect_rows`` adds the support
    defects' receivers and summary.
    """
    n_steps = out["time"].size
    wheel_list, contact_list = stepper.wheels, stepper.contacts
    offsets = tuple(float(a) for a in stepper.offsets)
    results = []
    for i, a in enumerate(offsets):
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
                speed_m_s=settings.speed,
                dt_s=settings.dt,
                memory_s=settings.memory,
                bay_m=bay,
                start_m=float(start - a),
                initial=stepper.initial,
                coupling=stepper.coupling,
                contact_law=stepper.contact_law,
                sleeper=False,
                wheel_mass_kg=wheel_list[i].mass,
                static_load_n=wheel_list[i].static_load,
                hertz_constant=contact_list[i].hertz_constant,
                linear_stiffness_n_per_m=(
                    float(stepper.linear_stiffness[i]) if stepper.contact_law == "linear" else None
                ),
                excitation=describe(per_wheel[i]),
                track_sha256=track_sha256,
                green=settings,
                speed_history_m_s=(
                    None if speed_history is None else np.ascontiguousarray(speed_history)
                ),
            )
        )
    extra = None
    if defect_rows is not None:
        extra = {**defect_rows.summary(), **defect_rows.receivers(out), "rows": defect_rows}
    return VehicleResult(offsets, tuple(results), extra)
