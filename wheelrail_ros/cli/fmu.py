"""The ``wheelrail fmu`` subcommand: build the WheelRailTrack co-simulation FMU.

Examples
--------
::

    wheelrail fmu -o WheelRailTrack.fmu                 # the cached 24 m/s default matrix
    wheelrail fmu --green g.npz -o WheelRailTrack.fmu   # a matrix from `wheelrail precompute`
    wheelrail fmu --speed 30 --dt 2.5e-5 --profile rail.csv -o fast.fmu
    wheelrail fmu --fmi-version 3 -o WheelRailTrack3.fmu  # FMI 3.0 Co-Simulation
    wheelrail fmu --precision mixed -o fast.fmu            # float32 far tail, ~1.6x faster
    wheelrail fmu --coupling displacement --initial rest --contact linear -o t.fmu
    wheelrail fmu --vehicle -o QuarterVehicle.fmu           # the quarter vehicle FMU
    wheelrail fmu --wheels 0,2.5 -o Bogie.fmu               # one track FMU for a bogie
    wheelrail fmu --speed-range 20,30 --speed 30 -o brake.fmu  # a speed input, 20-30 m/s
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..model import parameters
from ._util import (
    CLIError,
    file_size_mb,
    finite_float,
    positive_float,
    progress_bar,
    run_standalone,
)

Subparsers = Any  # argparse's _SubParsersAction (private type)

DESCRIPTION = (
    "Build WheelRailTrack.fmu, an FMI 2.0 or 3.0 Co-Simulation FMU of the wheel/rail contact on "
    "the track's Green matrix (native C, the same step as the Python stepper). Inputs: "
    "irregularity z_r (m, positive for a dip), static_load P0 (N) or wheel_displacement "
    "z_w (m); outputs: contact_force (N), displacements (m, positive downward), position, "
    "contact_loss. The matrix is --green FILE (from `wheelrail precompute`) or, without "
    "it, the cached default matrix for --speed/--dt (computed once if missing). --track "
    "gives the wheel mass, static load and Hertz constant defaults."
)


def _wheel_offsets(text: str) -> tuple[float, ...]:
    from ._vehicle import wheel_offsets  # numpy only when the option is used

    return wheel_offsets(text)


def _speed_range(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected VMIN,VMAX in m/s (e.g. 20,30), got {text!r}"
        ) from None
    if not (0.0 < lo <= hi < float("inf")):
        raise argparse.ArgumentTypeError(f"need 0 < VMIN <= VMAX (finite, m/s), got {text!r}")
    return lo, hi


def _configure(p: argparse.ArgumentParser) -> None:
    source = p.add_mutually_exclusive_group()
    source.add_argument(
        "--green", metavar="FILE.npz", default=None, help="Green matrix file (wheelrail precompute)"
    )
    source.add_argument(
        "--speed",
        type=finite_float,
        default=None,
        metavar="V",
        help="wheel speed, m/s, for the cached default matrix (default 24); with "
        "--speed-range the start value of the speed input (default the range's lowest)",
    )
    p.add_argument(
        "--speed-range", type=_speed_range, default=None, metavar="VMIN,VMAX",
        help="a varying-speed FMU: a speed input (m/s) over this range, the matrices at "
        "speeds --speed-step apart built from the cached Green-function table (as simulate "
        "--acceleration); a speed outside the range is refused (a warning) and counted in "
        "the output speed_rejections",
    )  # fmt: skip
    p.add_argument(
        "--speed-step", type=positive_float, default=None, metavar="DV",
        help="with --speed-range: spacing of the speed grid, m/s (default 2, as simulate)",
    )  # fmt: skip
    p.add_argument(
        "--dt",
        type=finite_float,
        default=25e-6,
        metavar="DT",
        help="time step, s, with --speed (25e-6); d / (V dt) must be a whole number",
    )
    p.add_argument(
        "--memory", type=positive_float, default=None, metavar="T",
        help="memory T of the cached matrix, s (0.1; as simulate --memory)",
    )  # fmt: skip
    p.add_argument(
        "--track",
        default=None,
        metavar="PRESET|FILE.yaml",
        help=f"track, wheel and contact parameters: a preset ({', '.join(parameters.PRESETS)}) "
        "or a YAML file (default uic60; with --green the file must match it when given)",
    )
    p.add_argument(
        "--profile",
        metavar="FILE.csv",
        default=None,
        help="a rail profile x, z_r (m) shipped in the FMU and added to the irregularity input",
    )
    p.add_argument(
        "--fmi-version",
        type=int,
        choices=(2, 3),
        default=2,
        help="FMI 2.0 or 3.0 Co-Simulation (default 2; FMI 3 holds the inputs over a "
        "communication step: it has no input derivatives)",
    )
    p.add_argument(
        "--precision",
        choices=("float64", "mixed", "shaped16", "decimated"),
        default=None,
        help="how the weight rows are held, as the Python stepper's weights=: float64 (exact), "
        "mixed (lags from 10 ms on in float32, Stepper(tail_float32_after=0.01); "
        "with --wheels VehicleStepper(precision='mixed')) or shaped16 (int16 with error "
        "feedback beyond 3.2 ms, Stepper(weights='shaped16')) or decimated (float32 "
        "coefficients on a coarser grid against the filtered force, Stepper(weights="
        "'decimated'); one wheel at one speed). Default: the Python "
        "stepper's own default (Stepper, VehicleStepper; with --speed-range speed_rows')",
    )
    p.add_argument(
        "--coupling", choices=("wheel", "displacement"), default=None,
        help="start value of coupling: wheel (the wheel mass inside, input static_load; the "
        "default) or displacement (a vehicle supplies wheel_displacement); with --vehicle: "
        "the vehicle's side of it (default displacement)",
    )  # fmt: skip
    p.add_argument(
        "--initial", choices=("preloaded", "rest"), default="preloaded",
        help="start value of initial_state: preloaded (static deflection under P0 at t = 0, "
        "the default) or rest (the paper's start, P = 0 at t = 0)",
    )  # fmt: skip
    p.add_argument(
        "--contact", choices=("hertz", "linear"), default="hertz",
        help="start value of contact_law (default hertz)",
    )  # fmt: skip
    p.add_argument(
        "--wheels", type=_wheel_offsets, default=None, metavar="A0,A1,...",
        help="several wheels on the rail in one FMU, coupled through the track: their offsets "
        "behind the leading wheel, m (one of them 0; e.g. 0,2.5 for a bogie; up to 9 wheels). "
        "Wheel i's variables are wheel_<i>.<name>; --green may be a vehicle matrix file "
        "(wheelrail precompute --wheels) or a single-wheel one",
    )  # fmt: skip
    p.add_argument(
        "--vehicle", nargs="?", const="", default=None, metavar="FILE.yaml",
        help="build QuarterVehicle.fmu instead (the default quarter vehicle, or a YAML file "
        "with a vehicle: mapping); --coupling wheel makes wheel_inside its start value",
    )  # fmt: skip
    p.add_argument(
        "-o", "--output", metavar="FILE.fmu", default=None,
        help="the FMU to write (default WheelRailTrack.fmu, QuarterVehicle.fmu with --vehicle); "
        "an existing directory gets the default name inside it",
    )  # fmt: skip
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(handler=_run_fmu)


def _add_fmu(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "fmu", help="build the WheelRailTrack co-simulation FMU", description=DESCRIPTION
    )
    _configure(p)


def _output_path(given: str | None, default: str) -> Path:
    """Return the FMU file to write, checked before any work (a directory gets ``default``)."""
    out = Path(given) if given else Path(default)
    if out.is_dir():
        out = out / default
    if not out.parent.is_dir():
        raise CLIError(f"-o {given!r}: no such directory {str(out.parent)!r}")
    if not os.access(out.parent, os.W_OK):
        raise CLIError(f"-o {given!r}: directory {str(out.parent)!r} is not writable")
    if out.is_dir():
        raise CLIError(f"-o {given!r}: {str(out)!r} is a directory")
    return out


def _run_vehicle(args: argparse.Namespace) -> int:
    from ..fmi import build as fmu_build
    from ..model.vehicle import load_vehicle

    if args.fmi_version != 2:
        raise CLIError("--vehicle builds an FMI 2.0 FMU only (drop --fmi-version 3)")
    for flag, given in (("--green", args.green), ("--speed", args.speed),
                        ("--profile", args.profile), ("--track", args.track)):  # fmt: skip
        if given is not None:
            raise CLIError(f"{flag} is a track option; it does not go with --vehicle")
    if args.vehicle and not Path(args.vehicle).is_file():
        raise CLIError(f"--vehicle {args.vehicle!r}: no such file")
    if args.memory is not None:
        raise CLIError("--memory is a track option; it does not go with --vehicle")
    output = _output_path(args.output, "QuarterVehicle.fmu")
    vehicle = load_vehicle(args.vehicle or None)
    coupling = args.coupling or "displacement"
    out = fmu_build.build_vehicle_fmu(output, vehicle,
                                      coupling=coupling)  # fmt: skip
    print(f"FMU (FMI 2.0 co-simulation) written: {out}, QuarterVehicle, coupling {coupling}")
    sys.stdout.flush()
    return 0


def _run_fmu(args: argparse.Namespace) -> int:
    from ..fmi import build as fmu_build
    from ..model import green_matrix

    if args.vehicle is not None:
        return _run_vehicle(args)

    spec = args.track or "uic60"
    if spec not in parameters.PRESETS and not Path(spec).exists():
        raise CLIError(
            f"--track {spec!r} is neither a preset ({', '.join(parameters.PRESETS)}) "
            "nor an existing YAML file"
        )
    model = parameters.load(spec)
    output = _output_path(args.output, "WheelRailTrack.fmu")
    if args.wheels is not None and len(args.wheels) > 9:
        raise CLIError(f"--wheels: an FMU takes up to 9 wheels, got {len(args.wheels)}")
    start = time.perf_counter()
    if args.speed_range is not None:
        return _run_speed(args, model, output, start)
    if args.speed_step is not None:
        raise CLIError("--speed-step needs --speed-range")
    if args.green is not None:
        if args.memory is not None:
            raise CLIError("--memory sets the cached matrix; a --green file has its own")
        matrix = _vehicle_file(args) if args.wheels and len(args.wheels) > 1 else None
        if matrix is None:
            matrix = green_matrix.load_green_matrix(
                args.green, model.track if args.track is not None else None
            )
    else:
        from ._options import matrix_settings

        ns = argparse.Namespace(
            speed=24.0 if args.speed is None else args.speed,
            dt=args.dt,
            memory=0.1 if args.memory is None else args.memory,
            fmax=2872.0,
            df=2.0,
            nodes=16,
        )
        settings = matrix_settings(ns, model.track.sleeper.spacing)
        with progress_bar(args.quiet, "green matrix") as progress:
            matrix, _ = green_matrix.cached_green_matrix(model.track, settings, progress=progress)
    wheels = args.wheels or (0.0,)
    if len(wheels) > 1:
        matrix = _vehicle_matrix(args, matrix, wheels)
    precision = args.precision or fmu_build.default_precision(matrix)
    out = fmu_build.build_fmu(
        matrix,
        output,
        wheel=model.wheel,
        contact=model.contact,
        profile=args.profile,
        fmi_version=args.fmi_version,
        precision=args.precision,
        coupling=args.coupling or "wheel",
        initial=args.initial,
        contact_law=args.contact,
    )
    s = matrix.settings
    n_g, n_t = matrix.shape if len(wheels) > 1 else matrix.rail.shape
    layout = f", {len(wheels)} wheels at {','.join(f'{a:g}' for a in wheels)} m" * (len(wheels) > 1)
    print(
        f"FMU (FMI {args.fmi_version}.0 co-simulation) written: {out}, "
        f"{file_size_mb(out):.1f} MB, matrix {n_g} x {n_t}{layout}, V = {s.speed:g} m/s, "
        f"dt = {s.dt:g} s, {precision} weights, {args.coupling or 'wheel'} coupling, "
        f"{args.initial} start, {args.contact} contact, {time.perf_counter() - start:.1f} s"
    )
    sys.stdout.flush()
    return 0


def _run_speed(args: argparse.Namespace, model: Any, output: Path, start: float) -> int:
    """``--speed-range``: a varying-speed FMU on SpeedRows (model/speed_rows.py)."""
    from ..fmi import build as fmu_build
    from ..model import speed_rows as sr
    from ..model import speed_simulation
    from ._guards import check_memory
    from ._speed import _settings

    if args.green is not None:
        raise CLIError("--green holds one speed; with --speed-range the matrices come from the "
                       "track's Green-function table (drop --green)")  # fmt: skip
    lo, hi = args.speed_range
    v0 = lo if args.speed is None else args.speed
    if not lo <= v0 <= hi:
        raise CLIError(f"--speed {v0:g} is outside --speed-range {lo:g},{hi:g}")
    ns = argparse.Namespace(dt=args.dt, memory=args.memory, fmax=None, df=None, nodes=None)
    settings = _settings(ns, hi, model.track.sleeper.spacing)
    offsets = args.wheels or (0.0,)
    step = args.speed_step if args.speed_step is not None else speed_simulation.DEFAULT_SPEED_STEP
    speeds = sr.speed_grid(lo, hi, step)
    n_lags = round(settings.memory / settings.dt) + 1
    estimate = 8.0 * speeds.size * (2 * len(offsets) - 1) * sr.DEFAULT_ROWS_PER_BAY * n_lags
    what = f"{speeds.size} speeds x {2 * len(offsets) - 1} offsets of Green matrices"
    check_memory(f"--speed-step {step:g}", estimate, what)
    # None: the varying-speed stepper's own default representation (SpeedRows')
    weights = None if args.precision is None else {"float64": "exact"}.get(args.precision,
                                                                           args.precision)
    with progress_bar(args.quiet, "green table") as progress:
        rows = speed_simulation.speed_rows(model.track, settings, offsets, (lo, hi),
                                           speed_step=step, weights=weights,
                                           progress=progress)  # fmt: skip
    precision = fmu_build.default_precision(rows)
    out = fmu_build.build_fmu(
        rows, output, wheel=model.wheel, contact=model.contact, profile=args.profile,
        fmi_version=args.fmi_version, coupling=args.coupling or "wheel", initial=args.initial,
        contact_law=args.contact, initial_speed=v0,
    )  # fmt: skip
    layout = f", {len(offsets)} wheels at {','.join(f'{a:g}' for a in offsets)} m" * (
        len(offsets) > 1
    )
    print(
        f"FMU (FMI {args.fmi_version}.0 co-simulation) written: {out}, "
        f"{file_size_mb(out):.1f} MB, speed input {lo:g} to {hi:g} m/s ({speeds.size} speeds, "
        f"start {v0:g} m/s){layout}, {precision} weights, dt = {settings.dt:g} s, "
        f"{args.coupling or 'wheel'} coupling, {args.initial} start, {args.contact} contact, "
        f"{time.perf_counter() - start:.1f} s"
    )
    sys.stdout.flush()
    return 0


def _vehicle_file(args: argparse.Namespace) -> Any:
    """``--green`` as a vehicle matrix file for ``--wheels``, or None if it is another kind."""
    from ..model import green_matrix, vehicle_green

    try:
        vehicle = vehicle_green.load_vehicle_green(args.green)
    except green_matrix.GreenMatrixFileError:
        return None  # another kind of file: read (and refused if bad) as a single wheel's
    if len(vehicle.offsets) == 1:
        return None  # a single-wheel file: the cross matrices are made from it
    if tuple(vehicle.offsets) != tuple(args.wheels):
        raise CLIError(
            f"--green {args.green}: stale, computed for offsets {list(vehicle.offsets)}, "
            f"not {list(args.wheels)}"
        )
    return vehicle


def _vehicle_matrix(args: argparse.Namespace, matrix: Any, wheels: tuple[float, ...]) -> Any:
    """Return the cross Green matrices of ``wheels`` for a single-wheel ``matrix`` (cached)."""
    from ..model import vehicle_green

    if isinstance(matrix, vehicle_green.VehicleGreen):
        return matrix
    with progress_bar(args.quiet, "cross matrices") as progress:
        vehicle, _ = vehicle_green.cached_vehicle_green(
            matrix.track, matrix.settings, wheels, green=matrix, progress=progress
        )
    return vehicle


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``wheelrail fmu`` on its own (the same as ``wheelrail fmu ARGS``)."""
    return run_standalone("fmu", DESCRIPTION, _configure, argv)
