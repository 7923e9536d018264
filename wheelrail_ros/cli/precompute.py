"""The ``wheelrail precompute`` subcommand: the Green matrix into a file or the cache."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..model import parameters
from . import _defects, _vehicle
from ._options import load_model, matrix_settings
from ._util import (
    CLIError,
    file_size_mb,
    finite_float,
    int_at_least,
    progress_bar,
)

Subparsers = Any  # argparse's _SubParsersAction (private type)


# --------------------------------------------------------------------------- precompute


def _add_precompute(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "precompute",
        help="compute the track's Green matrix (section 4) into a file or the cache",
        description=(
            "Compute the rail and sleeper Green matrices of section 4 (N_g = d/(V dt) contact "
            "positions of one bay by N_t = T/dt + 1 lags) and write them to a checked file "
            "(Green matrix format v2: raw arrays, memory-mapped when loaded). Without -o the "
            "matrix goes into the cache (WHEELRAIL_CACHE_DIR, else XDG_CACHE_HOME/wheelrail_ros, "
            "else ~/.cache/wheelrail_ros), where the "
            "simulations find it; a valid cached matrix is reused, not recomputed."
        ),
    )
    p.add_argument(
        "--speed", type=finite_float, default=24.0, metavar="V", help="wheel speed, m/s (24)"
    )
    p.add_argument(
        "--dt",
        type=finite_float,
        default=25e-6,
        metavar="DT",
        help="time step, s (25e-6); d / (V dt) must be a whole number",
    )
    p.add_argument(
        "--memory",
        type=finite_float,
        default=0.1,
        metavar="T",
        help="memory T of the Green functions, s (0.1); T / dt must be whole",
    )
    p.add_argument(
        "--track",
        default="uic60",
        metavar="PRESET|FILE.yaml",
        help=f"track parameters: a preset ({', '.join(parameters.PRESETS)}) or a YAML file "
        "(default uic60)",
    )
    p.add_argument(
        "--fmax",
        type=finite_float,
        default=2872.0,
        help="band limit of the inverse Fourier integral, Hz (2872, the paper's)",
    )
    p.add_argument(
        "--df", type=finite_float, default=2.0, help="frequency step of the integral, Hz (2)"
    )
    p.add_argument(
        "--nodes",
        type=int_at_least(4),
        default=16,
        help="Chebyshev-Lobatto nodes per bay of the spatial interpolation (16)",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "-o", "--output", metavar="FILE", default=None, help="write FILE (format v2; e.g. g.wrgm)"
    )
    where.add_argument(
        "--cache",
        action="store_true",
        help="write into (or reuse from) the cache and print the path (the default)",
    )
    _vehicle.add_precompute_option(p)
    _defects.add_options(p, simulate=False)
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.add_argument(
        "--kernel",
        action="store_true",
        help="also compile the one-wheel step kernel and the Green-matrix kernels ahead of "
        "time into the cache (once per install and machine, ~30 s; needs a C compiler), so "
        "that short runs and a new speed or dt on a cached track start without importing "
        "numba",
    )
    p.set_defaults(handler=_run_precompute)


def _run_precompute(args: argparse.Namespace) -> int:
    import time

    from ..model import green_matrix

    model = load_model(args.track)
    settings = matrix_settings(args, model.track.sleeper.spacing)
    if args.output is not None:
        parent = Path(args.output).resolve().parent
        if not parent.is_dir():
            raise CLIError(f"cannot write {args.output!r}: no such directory {str(parent)!r}")
    if args.support_defect:
        return _defects.run_precompute(args, model, settings)
    if args.wheels is not None and len(args.wheels) > 1:
        return _vehicle.run_precompute(args, model, settings)
    start = time.perf_counter()
    with progress_bar(args.quiet, "green matrix") as progress:
        if args.output is None:
            matrix, path = green_matrix.cached_green_matrix(
                model.track, settings, progress=progress
            )
            action = "computed" if progress.called else "reused"  # type: ignore[attr-defined]
        else:
            matrix = green_matrix.compute_green_matrix(model.track, settings, progress=progress)
            path = Path(args.output)
            matrix.save(path)
            action = "computed"
    elapsed = time.perf_counter() - start
    n_g, n_t = matrix.rail.shape
    if args.output is None:
        print(path)
    print(
        f"green matrix {action}: rail + sleeper {n_g} x {n_t} (N_g x N_t), "
        f"{file_size_mb(path):.1f} MB, {elapsed:.1f} s: {path}"
    )
    if args.kernel:
        from ..model import _aot

        kernel, seconds = _aot.build()
        print(f"stepper kernel {'compiled' if seconds else 'reused'}: {kernel}")
        from ..model import _aot_green

        kernel, seconds = _aot_green.build()
        print(f"Green kernels {'compiled' if seconds else 'reused'}: {kernel}")
    sys.stdout.flush()
    return 0
