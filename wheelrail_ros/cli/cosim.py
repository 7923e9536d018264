"""The ``wheelrail cosim`` subcommand: a quarter vehicle co-simulated with the track.

Runs the monolithic reference (vehicle and track coupled every dt) and a
co-simulation per ``--step``, in-process (default, :mod:`wheelrail_ros.model.coupling`)
or over FMI (``--fmi``, :mod:`wheelrail_ros.fmi.master`), and prints for each step the
maximum contact-force error against the reference (relative to P0) and whether
the coupling stayed stable.

Examples
--------
::

    wheelrail cosim --case flat --green g.npz --step 2.5e-5 --step 1e-4 --step 1e-3
    wheelrail cosim --coupling wheel --order gauss-seidel --step 1e-2 --json
    wheelrail cosim --fmi --case flat --step 1e-4
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from typing import Any

from ._util import (
    CLIError,
    positive_float,
    print_json,
    progress_bar,
    run_standalone,
)

Subparsers = Any  # argparse's _SubParsersAction (private type)

FLAT_DEPTH, FLAT_LENGTH, FLAT_BAYS = 0.35e-3, 0.06, 3.5  # the flat at mid span, 3 bays ahead
CORRUGATION = (0.06, 12e-6)  # wavelength, amplitude, m
CASES = ("smooth", "flat", "corrugation")

DESCRIPTION = (
    "Co-simulate a quarter vehicle (sprung mass, primary suspension, wheel) with the track "
    "(Green matrix, Hertz contact) at communication step(s) --step and compare the contact "
    "force with the monolithic reference (coupled every dt). Couplings: displacement (the "
    "vehicle owns the wheel, sends z_u, takes P) or wheel (the track owns the wheel, the "
    "vehicle sends the load M_u g + F_s); orders jacobi or gauss-seidel (vehicle first). "
    "Case smooth: a smooth rail; flat: a 0.35 mm x 60 mm indentation (wheel flat) at mid "
    "span 3 bays ahead; corrugation: 60 mm / 12 um. --vehicle bogie: two wheels 2.5 m apart "
    "on the two-wheel track; --acceleration: braking or traction. SI units, positive "
    "downward. Errors are max |P - P_ref| / P0 at the communication points; a diverging run "
    "is stopped and reported as unstable."
)


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--case", choices=CASES, default="smooth",
                   help="excitation: smooth rail, a 0.35 mm x 60 mm dip 2.1 m ahead, or a "
                        "60 mm / 12 um corrugation")  # fmt: skip
    p.add_argument("--acceleration", type=float, default=None, metavar="A",
                   help="m/s^2 (braking: < 0): the quarter vehicle at the speed --speed + A t, "
                        "on the speed rows of its range from the cache (issue 20)")  # fmt: skip
    p.add_argument(
        "--step",
        type=positive_float,
        action="append",
        metavar="H",
        default=None,
        help="communication step, s, a whole multiple of dt; repeat for a sweep (default 1e-4)",
    )
    p.add_argument(
        "--coupling", choices=("displacement", "wheel"), default="displacement",
        help="displacement (vehicle owns the wheel) or wheel (wheel inside the track)",
    )  # fmt: skip
    p.add_argument("--order", choices=("jacobi", "gauss-seidel"), default="jacobi")
    p.add_argument("--fmi", action="store_true", help="co-simulate the two FMUs (fmpy master)")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--green", metavar="FILE.npz", default=None,
                        help="Green matrix file (wheelrail precompute)")  # fmt: skip
    source.add_argument("--speed", type=positive_float, default=None, metavar="V",
                        help="speed, m/s, cached default matrix (24; dt 25 us)")  # fmt: skip
    p.add_argument("--memory", type=positive_float, default=None, metavar="T",
                   help="memory T of the cached matrix, s (0.1; as simulate --memory)")  # fmt: skip
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="simulated time, s (default 0.12)")  # fmt: skip
    p.add_argument("--vehicle", metavar="quarter|bogie|FILE.yaml", default=None,
                   help="the vehicle: the quarter-vehicle preset (default), the bogie preset "
                        "(two wheels 2.5 m apart on the two-wheel track), or a YAML file with a "
                        "vehicle: or bogie: mapping")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(handler=_run_cosim)


def _add_cosim(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "cosim", help="co-simulate a quarter vehicle with the track (stability, accuracy)",
        description=DESCRIPTION,
    )  # fmt: skip
    _configure(p)


def matrix(args: argparse.Namespace):  # noqa: ANN201
    """Return the single-wheel Green matrix of ``--green`` or the cached default one."""
    from ..model import green_matrix, parameters

    track = parameters.preset("uic60").track
    if args.green is not None:
        if args.memory is not None:
            raise CLIError("--memory sets the cached matrix; a --green file has its own")
        return green_matrix.load_green_matrix(args.green)
    from ._options import matrix_settings

    ns = argparse.Namespace(speed=24.0 if args.speed is None else args.speed, dt=25e-6,
                            memory=0.1 if args.memory is None else args.memory,
                            fmax=2872.0, df=2.0, nodes=16)  # fmt: skip
    settings = matrix_settings(ns, track.sleeper.spacing)
    with progress_bar(args.quiet or args.json, "green matrix") as progress:
        green, _ = green_matrix.cached_green_matrix(track, settings, progress=progress)
    return green


def _guard_duration(duration: float, dt: float) -> None:
    """Refuse a run whose steps or histories would not fit (or never end), before any work."""
    from ._guards import check_run

    check_run(duration, dt)


def check_steps(steps: Sequence[float], dt: float, duration: float) -> float:
    """Refuse steps that are not whole multiples of dt and a duration shorter than a step."""
    for h in steps:
        q = h / dt
        if abs(q - round(q)) > 1e-9 * max(round(q), 1) or round(q) < 1:
            raise CLIError(f"--step {h!r} s must be a whole multiple of dt = {dt!r} s")
    _guard_duration(duration, dt)
    if duration < max(steps):
        raise CLIError(f"--duration {duration!r} s is shorter than a step {max(steps)!r} s")
    return duration


def case_excitation(case: str, spacing: float) -> Any:
    """Return the rail irregularity of ``--case`` (None for a smooth rail)."""
    from ..model.excitation import Indentation, Sine

    if case == "flat":
        return Indentation(FLAT_DEPTH, FLAT_LENGTH, FLAT_BAYS * spacing)
    if case == "corrugation":
        return Sine(wavelength=CORRUGATION[0], amplitude=CORRUGATION[1])
    return None


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def _run_cosim(args: argparse.Namespace) -> int:
    from ..model import coupling, parameters
    from ..model.bogie import Bogie, load_any_vehicle

    vehicle = load_any_vehicle(args.vehicle)
    if args.acceleration is not None:
        if isinstance(vehicle, Bogie):
            raise CLIError("--acceleration runs the quarter vehicle only, not --vehicle bogie")
        from ._cosim_braking import run_braking

        return run_braking(args, vehicle)
    if isinstance(vehicle, Bogie):
        from ._cosim_bogie import run_bogie

        return run_bogie(args, vehicle)
    steps = args.step or [1e-4]
    if args.green is None:  # the cached matrix has dt = 25 us: refuse before computing it
        _guard_duration(0.12 if args.duration is None else args.duration, 25e-6)
    green = matrix(args)
    dt = green.settings.dt
    duration = check_steps(steps, dt, 0.12 if args.duration is None else args.duration)
    contact = parameters.preset("uic60").contact
    excitation = case_excitation(args.case, green.track.sleeper.spacing)
    start = time.perf_counter()
    reference = coupling.monolithic(green, vehicle, duration, excitation, contact)
    if not reference.stable:
        raise CLIError(f"the monolithic reference diverged: {reference.reason}")
    kwargs = dict(coupling=args.coupling, order=args.order, excitation=excitation,
                  contact=contact)  # fmt: skip
    runs = []
    if args.fmi:
        import tempfile
        from pathlib import Path

        from ..fmi import build as fmu_build
        from ..fmi import master as cosim
        from ..model.parameters import Wheel

        with tempfile.TemporaryDirectory(prefix="wheelrail-cosim-") as tmp:
            track_fmu = fmu_build.build_fmu(green, Path(tmp) / "WheelRailTrack.fmu",
                                            wheel=Wheel(vehicle.unsprung_mass,
                                                        vehicle.static_load),
                                            contact=contact)  # fmt: skip
            vehicle_fmu = cosim.build_vehicle_fmu(Path(tmp) / "QuarterVehicle.fmu", vehicle)
            for h in steps:
                runs.append(cosim.cosimulate_fmi(green, vehicle, duration, h,
                                                 track_fmu=track_fmu, vehicle_fmu=vehicle_fmu,
                                                 **kwargs))  # fmt: skip
    else:
        runs = [coupling.cosimulate(green, vehicle, duration, h, **kwargs) for h in steps]
    elapsed = time.perf_counter() - start
    return report(args, "quarter", green.settings.speed, dt, duration, vehicle.static_load,
                  reference, runs, elapsed)  # fmt: skip


def report(
    args: argparse.Namespace, kind: str, speed: float, dt: float, duration: float,
    static_load: float, reference: Any, runs: list, elapsed: float,
    extra: dict[str, Any] | None = None,
) -> int:  # fmt: skip
    """Print the runs against the reference: the table, or one JSON object with ``--json``."""
    from ..model import coupling

    rows = []
    for run in runs:
        row = run.summary()
        row["error"] = _finite_or_none(run.error_against(reference))
        # Stable: bounded and accurate; a bounded limit cycle far from the reference is not.
        row["bounded"] = row["stable"]
        row["stable"] = bool(
            row["bounded"] and row["error"] is not None and row["error"] < coupling.STABLE_ERROR
        )
        rows.append(row)
    if args.json:
        print_json({
            "case": args.case,
            "vehicle": kind,
            "coupling": args.coupling,
            "order": args.order,
            "fmi": bool(args.fmi),
            "speed_m_s": speed,
            "dt_s": dt,
            "duration_s": duration,
            "static_load_N": static_load,
            "reference": {"max_force_N": float(reference.force.max()),
                          "min_force_N": float(reference.force.min())},
            **(extra or {}),
            "stable_error_threshold": coupling.STABLE_ERROR,
            "runs": rows,
            "elapsed_s": elapsed,
        })  # fmt: skip
        return 0
    print(f"{kind} vehicle, case {args.case}, coupling {args.coupling}, order {args.order}, "
          f"{'FMI' if args.fmi else 'in-process'}; V = {speed:g} m/s, "
          f"dt = {dt:g} s, {duration:g} s; reference P = {reference.force.min() / 1e3:.2f} .. "
          f"{reference.force.max() / 1e3:.2f} kN")  # fmt: skip
    print(f"stable: bounded and max |P-P_ref|/P0 < {coupling.STABLE_ERROR:g}")
    print(f"{'step (s)':>10} {'H/dt':>5} {'max |P-P_ref|/P0':>17}  stable")
    for row in rows:
        err = "-" if row["error"] is None else f"{row['error']:.3e}"
        if row["stable"]:
            state = "yes"
        elif row["bounded"]:
            state = f"NO, bounded but the error is >= {coupling.STABLE_ERROR:g}"
        else:
            state = f"NO, at {row['diverged_at_s']:.4g} s: {row['reason']}"
        print(f"{row['step_s']:>10.3g} {round(row['step_s'] / dt):>5d} {err:>17}  {state}")
    sys.stdout.flush()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``wheelrail cosim`` on its own (the same as ``wheelrail cosim ARGS``)."""
    return run_standalone("cosim", DESCRIPTION, _configure, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
