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

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .divergence import MAX_POSITION_M
from .excitation import Excitation
from .green_matrix import GreenMatrixSettings
from .parameters import Contact, Track, Wheel, parameter_hash
from .simulation import MAX_STEPS, steps_for_duration
from .speed_profile import SpeedProfile
from .speed_rows import DEFAULT_BLOCKS, DEFAULT_ROWS_PER_BAY, SpeedRows, speed_grid
from .vehicle_green import DEFAULT_REACH_M, check_offsets
from .vehicle_simulation import (
    VehicleResult,
    rail_excitation,
    run_vehicle,
    vehicle_result,
    wheel_excitations,
)
from .vehicle_stepper import VehicleStepper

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
    weights: str | None = None,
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
    rail = rail_excitation(excitation, float(np.min(speed)) / min(rows.table.fmax_hz, 0.5 / dt))
    per_wheel = wheel_excitations(rail, wheel_excitation, n)
    table = rows.table
    track_sha256 = getattr(rows, "hash", None) or parameter_hash(table.track)

    def result(out: dict[str, Real]) -> VehicleResult:
        history = speed[: out["time"].size]  # v(t_n) of the profile (the stepper's: step means)
        mean = float(np.mean(history)) if history.size else float(stepper.speed)
        settings = GreenMatrixSettings(
            speed=mean, dt=table.dt, memory=table.memory, fmax_hz=table.fmax_hz,
            df_hz=table.df_hz, nodes=table.nodes,
        )  # fmt: skip
        return vehicle_result(
            {**out, "speed": history}, stepper, per_wheel, settings, start=start,
            bay=table.spacing, track_sha256=track_sha256, speed_history=history,
            defect_rows=rows if hasattr(rows, "receivers") else None,  # a DefectRows
        )  # fmt: skip

    x = lead[:, None] - np.asarray(offsets)[None, :]
    return run_vehicle(stepper, per_wheel, x, {"position": lead}, result, start=start,
                       progress=progress)  # fmt: skip
