"""``wheelrail cosim --acceleration A``: the quarter vehicle braking (or accelerating).

The speed is ``--speed`` (default 24 m/s) + A t; the track is the one-wheel stepper on
the speed rows of the run's speed range (from the cache, dt 25 us, ``--memory``; weights
"mixed", float64 to 10 ms and a float32 tail, which the track FMU mirrors), the
reference :func:`~wheelrail_ros.model.braking.monolithic_braking`, the runs
:func:`~wheelrail_ros.model.braking.cosimulate_braking` or, with ``--fmi``,
``QuarterVehicle.fmu`` on the track FMU with a ``speed`` input
(:func:`~wheelrail_ros.fmi.braking.cosimulate_braking_fmi`). The rail irregularity is
sampled every 0.25 mm into one profile that the in-process runs and the FMU share.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from ._util import CLIError, progress_bar
from .cosim import _guard_duration, case_excitation, check_steps, report

DT = 25e-6
PROFILE_SPACING = 2.5e-4  # m
# float64 to 10 ms, a float32 tail, for both the in-process track and its FMU (which holds any
# representation); kept so that the measured figures of docs/coupling.md stand
WEIGHTS = "mixed"


def run_braking(args: argparse.Namespace, vehicle: Any) -> int:
    """Run the varying-speed case of ``wheelrail cosim``."""
    from ..model import green_matrix, parameters, speed_simulation
    from ..model.braking import cosimulate_braking, monolithic_braking
    from ..model.speed_profile import SpeedProfile

    if args.green is not None:
        raise CLIError("--acceleration builds the speed rows from the cache; --green is a "
                       "matrix for one speed")  # fmt: skip
    steps = args.step or [1e-4]
    duration = 0.12 if args.duration is None else args.duration
    _guard_duration(duration, DT)
    check_steps(steps, DT, duration)
    v0 = 24.0 if args.speed is None else args.speed
    try:
        profile = SpeedProfile.constant_acceleration(v0, args.acceleration, duration)
    except ValueError as exc:
        raise CLIError(f"--acceleration: {exc}") from None
    model = parameters.preset("uic60")
    settings = green_matrix.GreenMatrixSettings(
        speed=v0, dt=DT, memory=0.1 if args.memory is None else args.memory
    )
    with progress_bar(args.quiet or args.json, "speed rows") as progress:
        rows = speed_simulation.speed_rows(model.track, settings, (0.0,),
                                           profile.range(duration), weights=WEIGHTS,
                                           progress=progress)  # fmt: skip
    excitation = case_excitation(args.case, model.track.sleeper.spacing)
    samples = None
    if excitation is not None:
        from ..fmi.braking import sampled_profile

        end = float(profile.distance(duration))
        samples = sampled_profile(excitation, -1.0, end + 1.0, PROFILE_SPACING)
    kw = dict(speed=profile, contact=model.contact)
    start = time.perf_counter()
    reference = monolithic_braking(rows, vehicle, duration, excitation=samples, **kw)
    if not reference.stable:
        raise CLIError(f"the monolithic reference diverged: {reference.reason}")
    kw.update(coupling=args.coupling, order=args.order)
    if args.fmi:
        runs = _fmi_runs(rows, vehicle, duration, steps, samples, v0, kw)
    else:
        runs = [cosimulate_braking(rows, vehicle, duration, h, excitation=samples,
                                   start_at_rest=True, **kw) for h in steps]  # fmt: skip
    elapsed = time.perf_counter() - start
    lo, hi = profile.range(duration)
    extra = {"acceleration_m_s2": args.acceleration, "speed_range_m_s": [lo, hi]}
    return report(args, "quarter", v0, DT, duration, vehicle.static_load, reference, runs,
                  elapsed, extra)  # fmt: skip


def _fmi_runs(rows: Any, vehicle: Any, duration: float, steps: list, samples: Any, v0: float,
              kw: dict) -> list:  # fmt: skip
    import tempfile
    from pathlib import Path

    from ..fmi import build as fmu_build
    from ..fmi.braking import cosimulate_braking_fmi
    from ..fmi.master import build_vehicle_fmu
    from ..model.parameters import Wheel

    with tempfile.TemporaryDirectory(prefix="wheelrail-cosim-") as tmp:
        track_fmu = fmu_build.build_fmu(
            rows, Path(tmp) / "WheelRailTrack.fmu", contact=kw["contact"], initial_speed=v0,
            wheel=Wheel(vehicle.unsprung_mass, vehicle.static_load), precision=WEIGHTS,
        )  # fmt: skip
        vehicle_fmu = build_vehicle_fmu(Path(tmp) / "QuarterVehicle.fmu", vehicle)
        return [cosimulate_braking_fmi(rows, vehicle, duration, h, track_fmu=track_fmu,
                                       vehicle_fmu=vehicle_fmu, profile=samples, **kw)
                for h in steps]  # fmt: skip
