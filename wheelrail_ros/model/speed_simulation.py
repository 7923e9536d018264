"""Batch runs at a speed that changes (issue 20): one wheel or N, braking or accelerating.

:func:`speed_rows` builds the row provider for a track, the step settings and a
speed range (:class:`~.speed_rows.SpeedRows`, from the cached speed-independent
Green-function table); :func:`simulate_speed` runs
:class:`~.vehicle_stepper.VehicleStepper` along a :class:`~.speed_profile.SpeedProfile`
and returns a :class:`~.vehicle_simulation.VehicleResult`: one
:class:`~.simulation.SimulationResult` per wheel with its speed history, so that the
statistics (by time, :func:`~.speed_profile.bay_window`) and the files are those of
a constant-speed run.
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .divergence import MAX_POSITION_M, DivergenceError, Watch
from .excitation import Excitation, ExcitationError, combine
from .parameters import Contact, Track, Wheel, parameter_hash
from .roughness import band_limit
from .simulation import MAX_STEPS, SimulationResult, describe, steps_for_duration
from .speed_profile import SpeedProfile
from .speed_rows import DEFAULT_BLOCKS, DEFAULT_ROWS_PER_BAY, SpeedRows, speed_grid
from .vehicle_green import DEFAULT_REACH_M, check_offsets
from .vehicle_simulation import VehicleResult
from .vehicle_stepper import VehicleStepper, _per_wheel

Real = npt.NDArray[np.float64]
Progress = Callable[[str, float], None]

DEFAULT_SPEED_STEP = 2.0
"""Spacing of the speed grid of a run, m/s (docs/variable_speed.md: its error)."""


def speed_rows(
    track: Track,
    settings: Any,
    offsets: Sequence[float],
    speed_range: tuple[float, float],
    *,
    speed_step: float = DEFAULT_SPEED_STEP,
    rows_per_bay: int = DEFAULT_ROWS_PER_BAY,
    blocks: Sequence[float] = DEFAULT_BLOCKS,
    weights: str = "mixed",
    precision: str | None = None,
    reach: float = DEFAULT_REACH_M,
    cache_dir: str | Path | None = None,
    progress: Progress | None = None,
) -> SpeedRows:
    """Build the row provider of ``offsets`` over ``speed_range`` (m/s) for ``settings``.

    ``settings`` holds dt, memory, fmax_hz, df_hz and nodes (a
    :class:`~.green_matrix.GreenMatrixSettings`; its speed is not used). The table
    comes from (or goes into) the cache, with the reach the wheels need.
    """
    from .green_table import green_table

    if precision is not None:
        weights = {"double": "exact"}.get(precision, precision)
    offsets = check_offsets(offsets)
    lo, hi = speed_range
    speeds = speed_grid(lo, hi, speed_step)
    s = settings
    span = min(max(offsets) - min(offsets), reach)
    table = green_table(
        track, s.dt, s.memory, s.fmax_hz, s.df_hz, s.nodes,
        span + hi * s.memory + track.sleeper.spacing, cache_dir, progress,
    )  # fmt: skip
    return SpeedRows(
        table, offsets, speeds, rows_per_bay=rows_per_bay, blocks=blocks, weights=weights,
        reach=reach,
    )  # fmt: skip


def simulate_speed(
    rows: Any,
    wheels: Wheel | Sequence[Wheel],
    contacts: Contact | Sequence[Contact],
    profile: SpeedProfile,
    duration: float,
    excitation: Excitation | Sequence[Excitation] | None = None,
    wheel_excitation: Mapping[int, Excitation] | None = None,
    *,
    start: float = 0.0,
    initial: str = "preloaded",
    coupling: str = "wheel",
    contact_law: str = "hertz",
    progress: Progress | None = None,
) -> VehicleResult:
    """Run N wheels (N >= 1) for ``duration`` s along the speed ``profile``.

    Parameters
    ----------
    rows : SpeedRows or another row provider
        From :func:`speed_rows`; its speed range must cover the profile's.
    wheels, contacts : Wheel / Contact, or one per wheel
        Mass and static load; Hertz constant (and linear k_H).
    profile : SpeedProfile
        The speed over time (covering ``[0, duration]``).
    duration : float
        Simulated time, s.
    excitation, wheel_excitation
        As :func:`~.vehicle_simulation.simulate_vehicle`: a rail irregularity under
        every wheel; wheel i's own defect at its contact position.
    start : float
        The leading contact point at t = 0, m (any position).
    initial, coupling, contact_law
        As :class:`VehicleStepper`; a preloaded start has rolled at the initial speed.

    Raises
    ------
    DivergenceError
        At the first step that diverges (the histories up to it in ``result``,
        for one wheel).
    """
    dt = float(rows.dt)
    duration, n_steps = steps_for_duration(duration, dt)
    offsets = tuple(float(a) for a in rows.offsets)
    n = len(offsets)
    if n_steps * n > MAX_STEPS:
        raise ValueError(f"duration {duration:g} s is {n_steps} steps of {n} wheels, too many")
    profile.check_duration(duration)
    times = (1 + np.arange(n_steps)) * dt
    lead = start + profile.distance(times)
    speed = profile.speed(times)
    v0 = float(profile.speed(0.0))
    far = float(max(abs(start), np.max(np.abs(lead))) + max(offsets))
    if far > MAX_POSITION_M:
        raise ValueError(f"the contact reaches x = {far:.6g} m, beyond +-{MAX_POSITION_M:g} m")
    stepper = VehicleStepper(
        rows, wheels, contacts, coupling=coupling, contact_law=contact_law, start=start,
        initial=initial, speed=v0, laws=getattr(rows, "laws", ()),  # support defects' laws
    )  # fmt: skip
    stepper.trajectory(n_steps, position=lead)  # the speed range, before any work
    if isinstance(excitation, Excitation) or excitation is None:
        rail = excitation if excitation is not None else combine(())
    else:
        rail = combine(list(excitation))
    rail = band_limit(rail, float(np.min(speed)) / min(rows.table.fmax_hz, 0.5 / dt))
    own = dict(wheel_excitation or {})
    for i in own:
        if int(i) != i or not 0 <= i < n:
            raise ValueError(f"wheel excitation for wheel {i!r}: there are wheels 0..{n - 1}")
    per_wheel = [combine([rail, own[i]]) if i in own else rail for i in range(n)]
    x = lead[:, None] - np.asarray(offsets)[None, :]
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
                z0[i] = float(np.asarray(exc(np.array([start - offsets[i]])))[0])
            except ExcitationError:
                z0[i] = zr[0, i]
        stepper.reset("preloaded", roughness=z0)
    wheel_list = _per_wheel("wheels", wheels, n)
    contact_list = _per_wheel("contacts", contacts, n)
    watches = [_watch(stepper, i, wheel_list[i], zr[:, i]) for i in range(n)]
    report = progress or (lambda stage, fraction: None)
    chunk = max(4000, -(-n_steps // 100))
    parts: dict[str, list[Real]] = {}
    report("simulate", 0.0)
    for lo in range(0, n_steps, chunk):
        hi = min(n_steps, lo + chunk)
        out = stepper.advance(position=lead[lo:hi], roughness=zr[lo:hi])
        bad = _check(watches, out)
        for key, value in out.items():
            parts.setdefault(key, []).append(value if bad is None else value[: bad[0]])
        if bad is not None:
            done = {key: np.concatenate(v) for key, v in parts.items()}
            done["speed"] = speed[: done["time"].size]
            result = _results(done, rows, offsets, wheel_list, contact_list, stepper, per_wheel,
                              start, initial, coupling, contact_law)  # fmt: skip
            raise DivergenceError(float(out["time"][bad[0]]), bad[1], result.wheels[0])
        report("simulate", hi / n_steps)
    done = {key: np.concatenate(v) for key, v in parts.items()}
    done["speed"] = speed  # v(t_n) of the profile (the stepper's is the step's mean)
    return _results(done, rows, offsets, wheel_list, contact_list, stepper, per_wheel, start,
                    initial, coupling, contact_law)  # fmt: skip


def _watch(stepper: VehicleStepper, i: int, wheel: Wheel, zr: Real) -> Watch:
    """Return the divergence criteria of wheel i (static compliance from the rows at t = 0)."""
    xs = np.concatenate([stepper._xs[:1], stepper._xs])
    compliance = float(stepper._row_sums(xs, 0)[0, i, i])
    green = types.SimpleNamespace(
        rail=np.array([[compliance / stepper.dt]]), settings=types.SimpleNamespace(dt=stepper.dt)
    )
    one = types.SimpleNamespace(hertz_deflection=lambda load: stepper.hertz_deflection(i, load))
    return Watch(green, wheel, one, zr, None)  # type: ignore[arg-type]


def _check(watches: list[Watch], out: dict[str, Real]) -> tuple[int, str] | None:
    worst: tuple[int, str] | None = None
    for i, watch in enumerate(watches):
        one = {key: out[key][:, i] for key in ("force", "wheel_displacement", "rail_displacement")}
        bad = watch.check(one)
        if bad is not None and (worst is None or bad[0] < worst[0]):
            worst = (bad[0], bad[1] if len(watches) == 1 else f"wheel {i}: {bad[1]}")
    return worst


def _results(
    out: dict[str, Real], rows: Any, offsets: tuple[float, ...], wheels: list[Wheel],
    contacts: list[Contact], stepper: VehicleStepper, per_wheel: list[Excitation],
    start: float, initial: str, coupling: str, contact_law: str,
) -> VehicleResult:  # fmt: skip
    from .green_matrix import GreenMatrixSettings

    table = rows.table
    n_steps = out["time"].size
    mean = float(np.mean(out["speed"])) if n_steps else float(stepper.speed)
    settings = GreenMatrixSettings(
        speed=mean, dt=table.dt, memory=table.memory, fmax_hz=table.fmax_hz,
        df_hz=table.df_hz, nodes=table.nodes,
    )  # fmt: skip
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
                sleeper_displacement_m=np.full(n_steps, math.nan),
                iterations=np.ascontiguousarray(out["iterations"][:, i]),
                speed_m_s=mean, dt_s=table.dt, memory_s=table.memory, bay_m=table.spacing,
                start_m=float(start - a), initial=initial, coupling=coupling,
                contact_law=contact_law, sleeper=False, wheel_mass_kg=wheels[i].mass,
                static_load_n=wheels[i].static_load, hertz_constant=contacts[i].hertz_constant,
                linear_stiffness_n_per_m=(
                    float(stepper.linear_stiffness[i]) if contact_law == "linear" else None
                ),
                excitation=describe(per_wheel[i]),
                track_sha256=getattr(rows, "hash", None) or parameter_hash(table.track),
                green=settings,
                speed_history_m_s=np.ascontiguousarray(out["speed"]),
            )  # fmt: skip
        )
    extra = None  # support defects (a DefectRows around the speed rows)
    if hasattr(rows, "receivers"):
        extra = {**rows.summary(), **rows.receivers(out), "rows": rows}
    return VehicleResult(offsets, tuple(results), extra)
