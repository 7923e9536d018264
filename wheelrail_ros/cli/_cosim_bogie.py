"""``wheelrail cosim --vehicle bogie``: the bogie on the two-wheel track.

The same options and output as the quarter vehicle (:mod:`.cosim`); the track is the
N-wheel stepper with the bogie's wheel offsets ``0, L`` (matrices from the cache, or
from ``--green``: a vehicle file of ``wheelrail precompute --wheels 0,L`` or a
single-wheel matrix file), the reference :func:`~wheelrail_ros.model.bogie_coupling.
monolithic_bogie`, and ``--fmi`` runs ``BogieVehicle.fmu`` against the two-wheel
``WheelRailTrack.fmu``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from ._util import CLIError, progress_bar
from .cosim import _guard_duration, case_excitation, check_steps, matrix, report

DEFAULT_DURATION = 0.25  # s: the flat 2.1 m ahead reaches the trailing wheel at 0.19 s


def _vehicle_green(args: argparse.Namespace, offsets: tuple[float, ...]) -> Any:
    from ..model import vehicle_green
    from ..model.green_matrix import GreenMatrixFileError

    if args.green is not None:
        if args.memory is not None:
            raise CLIError("--memory sets the cached matrix; a --green file has its own")
        try:
            found = vehicle_green.load_vehicle_green(args.green)
        except GreenMatrixFileError as exc:
            if "foreign file" not in str(exc):
                raise CLIError(f"--green: {exc}") from None
            found = None  # a single-wheel matrix file (an older format)
        if found is not None and len(found.offsets) > 1:
            if tuple(found.offsets) != tuple(offsets):
                raise CLIError(f"--green: {args.green} is for wheels at {list(found.offsets)} m, "
                               f"the bogie's are at {list(offsets)} m")  # fmt: skip
            return found
    green = matrix(args)  # a single-wheel file, or the cached default matrix
    with progress_bar(args.quiet or args.json, "vehicle matrices") as progress:
        vehicle, _ = vehicle_green.cached_vehicle_green(
            green.track, green.settings, offsets, green=green, progress=progress
        )
    return vehicle


def run_bogie(args: argparse.Namespace, bogie: Any) -> int:
    """Run the bogie case of ``wheelrail cosim``: the reference and a run per ``--step``."""
    from ..model import bogie_coupling, parameters

    steps = args.step or [1e-4]
    duration = DEFAULT_DURATION if args.duration is None else args.duration
    if args.green is None:  # the cached matrix has dt = 25 us: refuse before computing it
        _guard_duration(duration, 25e-6)
    green = _vehicle_green(args, bogie.offsets)
    dt = green.settings.dt
    check_steps(steps, dt, duration)
    contact = parameters.preset("uic60").contact
    excitation = case_excitation(args.case, green.track.sleeper.spacing)
    start = time.perf_counter()
    reference = bogie_coupling.monolithic_bogie(green, bogie, duration, excitation, contact)
    if not reference.stable:
        raise CLIError(f"the monolithic reference diverged: {reference.reason}")
    kwargs = dict(coupling=args.coupling, order=args.order, excitation=excitation,
                  contact=contact)  # fmt: skip
    if args.fmi:
        runs = _fmi_runs(green, bogie, duration, steps, kwargs)
    else:
        runs = [bogie_coupling.cosimulate_bogie(green, bogie, duration, h, **kwargs)
                for h in steps]  # fmt: skip
    elapsed = time.perf_counter() - start
    wheels = [
        {"offset_m": a, "max_force_N": float(reference.force[:, i].max()),
         "min_force_N": float(reference.force[:, i].min())}
        for i, a in enumerate(bogie.offsets)
    ]  # fmt: skip
    return report(args, "bogie", green.settings.speed, dt, duration, bogie.static_load,
                  reference, runs, elapsed, {"wheels": wheels})  # fmt: skip


def _fmi_runs(green: Any, bogie: Any, duration: float, steps: list, kwargs: dict) -> list:
    import tempfile
    from pathlib import Path

    from ..fmi import bogie as fmi_bogie
    from ..fmi import build as fmu_build
    from ..model.parameters import Wheel

    with tempfile.TemporaryDirectory(prefix="wheelrail-cosim-") as tmp:
        try:
            track_fmu = fmu_build.build_fmu(
                green, Path(tmp) / "WheelRailTrack.fmu",
                wheel=Wheel(bogie.unsprung_mass, bogie.static_load), contact=kwargs["contact"],
            )  # fmt: skip
        except (TypeError, AttributeError):
            raise CLIError(
                "--fmi with the bogie needs the two-wheel track FMU (wheelrail fmu --wheels), "
                "which this version cannot build"
            ) from None
        vehicle_fmu = fmi_bogie.build_bogie_fmu(Path(tmp) / "BogieVehicle.fmu", bogie)
        return [
            fmi_bogie.cosimulate_bogie_fmi(green, bogie, duration, h, track_fmu=track_fmu,
                                           vehicle_fmu=vehicle_fmu, **kwargs)  # fmt: skip
            for h in steps
        ]
