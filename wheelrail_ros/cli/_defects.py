"""``--support-defect`` in ``wheelrail simulate`` and ``wheelrail precompute`` (the time domain).

A thin adapter over :mod:`wheelrail_ros.model.defect_rows`: the options, the
matrix and defect data (cache or a checked file), and the JSON keys of a run
over defective sleepers. ``docs/defects.md`` describes the method.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from ._options import add_support_defect_option
from ._util import CLIError, positive_float

# model.defect_sources.DEFAULT_ZONE, m, as a literal: building the parser must not import
# the model (scipy, numba: 1.5 s of every command's start-up); test_stepper holds them equal.
DEFAULT_ZONE = 9.0


def add_options(group: Any, *, simulate: bool = True) -> None:
    """Add ``--support-defect`` (repeatable) and ``--defect-zone``."""
    add_support_defect_option(group)
    group.add_argument(
        "--defect-zone",
        type=positive_float,
        default=DEFAULT_ZONE,
        metavar="M",
        help=f"zone of influence of the support defects, m (default {DEFAULT_ZONE:g}): a wheel "
        "and a defect sleeper farther apart do not interact (docs/defects.md gives the "
        "truncation error)" + ("" if simulate else "; stored in the file"),
    )


def checked(args: argparse.Namespace, track: Any) -> tuple[Any, ...]:
    """Return the --support-defect list validated for the time domain (one-line errors).

    Cheap (no matrix, no numba for a position between sleepers): the commands call it
    before any work.
    """
    if not getattr(args, "support_defect", None):
        return ()
    from ..model import defects  # imported by the option's parser already

    try:
        defects.check(track, args.support_defect, linear=False)  # positions, one per sleeper
        from ..model import defect_sources

        return defect_sources.check_time_domain(track, args.support_defect)
    except defects.DefectError as exc:
        raise CLIError(f"--support-defect: {exc}") from None


def rows_for(args: argparse.Namespace, track: Any, vehicle: Any, data: Any = None) -> Any:
    """Return the run's :class:`~wheelrail_ros.model.defect_rows.DefectRows` (None: none)."""
    from ..model import defect_rows, defects

    found = checked(args, track)
    if not found:
        return None
    memory_check(args, vehicle.shape[1], vehicle.settings.nodes)
    try:
        return defect_rows.DefectRows.for_green(
            vehicle, track, found, zone=args.defect_zone, data=data
        )
    except defects.DefectError as exc:
        raise CLIError(f"--support-defect: {exc}") from None


def memory_check(args: argparse.Namespace, n_lags: int, nodes: int) -> None:
    """Refuse a zone whose defect tables would not fit (exit 2, naming --defect-zone)."""
    from ..model.defect_rows import MAX_ZONE_M
    from ._guards import check_memory

    if args.defect_zone > MAX_ZONE_M:
        raise CLIError(
            f"--defect-zone {args.defect_zone:g}: beyond {MAX_ZONE_M:g} m (at 9.6 m the "
            "truncation error is already 1e-4 of a void's effect; docs/defects.md)"
        )
    bays = int(args.defect_zone / 0.3) + 2  # generous: a bay of 0.3 m
    check_memory(f"--defect-zone {args.defect_zone:g}", 16.0 * bays * n_lags * nodes,
                 f"defect tables of {bays} bays x {n_lags} lags")  # fmt: skip


def wrap(args: argparse.Namespace, track: Any, inner: Any, settings: Any) -> Any:
    """Wrap a (varying-speed) row provider in the defects' :class:`DefectRows`."""
    from ..model import defect_rows, defects

    found = checked(args, track)
    s = settings
    memory_check(args, int(inner.n_lags), s.nodes)
    try:
        return defect_rows.DefectRows(
            inner, track, found, (s.dt, s.fmax_hz, s.df_hz, int(inner.n_lags), s.nodes),
            zone=args.defect_zone,
        )  # fmt: skip
    except defects.DefectError as exc:
        raise CLIError(f"--support-defect: {exc}") from None


def load_green(args: argparse.Namespace, track: Any) -> tuple[Any, Any]:
    """``--green FILE`` with or without defects: (GreenMatrix, DefectData or None).

    A periodic file is refused for a defective track and the other way round.
    """
    from ..model import defect_rows, green_matrix

    found = checked(args, track)
    if found:
        return defect_rows.load_defective_green(args.green, track, found, args.defect_zone)
    try:
        return green_matrix.load_green_matrix(args.green), None
    except green_matrix.GreenMatrixFileError as exc:
        if defect_rows.DEFECTIVE_FORMAT in str(exc):
            raise CLIError(
                f"--green {args.green!r} was made for a track with support defects; give "
                "the same --support-defect (or a Green matrix of the periodic track)"
            ) from None
        raise


def document(result: Any, window: tuple[float, float] | None) -> dict[str, Any]:
    """Return the JSON keys of the defects: their list, zone and per source the extremes."""
    extra = result.defects
    if extra is None:
        return {}
    first = result.wheels[0]
    sl, _, _ = first.window_slice(window)
    rows = extra["rows"]
    items = []
    for s in range(rows.n_sources):
        j = int(rows.sources.sleeper[s])
        force = extra["correction_force"][sl, s]
        item: dict[str, Any] = {
            "x_m": float(rows.sleeper_positions[j]),
            "kind": "pad" if rows.sources.kind[s] == 1 else "ballast",
            "correction_force_min_n": float(force.min()),
            "correction_force_max_n": float(force.max()),
        }
        name = "pad_compression" if item["kind"] == "pad" else "sleeper_displacement"
        values = extra[name][sl, s]
        item[f"{name}_max_m"] = float(np.max(values))
        item[f"{name}_min_m"] = float(np.min(values))
        items.append(item)
    return {
        "support_defects": extra["support_defects"],
        "defect_zone_m": extra["defect_zone_m"],
        "defect_sources": items,
    }


def columns(run: Any) -> dict[str, Any]:
    """Return ``-o``'s columns of the defect sleepers (none without defects), per step.

    Per correction force, named by its sleeper's position x (``{x:g}``, m) and kind:
    ``defect_<x>m_ballast_correction_force_n`` and ``defect_<x>m_sleeper_displacement_m``
    (a ballast source), or ``defect_<x>m_pad_correction_force_n`` and
    ``defect_<x>m_pad_compression_m`` (a pad pair); downward, SI, as the JSON's
    ``defect_sources``.
    """
    extra = getattr(run, "defects", None)
    if extra is None:
        return {}
    rows = extra["rows"]
    cols: dict[str, Any] = {}
    for s in range(rows.n_sources):
        x = float(rows.sleeper_positions[int(rows.sources.sleeper[s])])
        kind = "pad" if rows.sources.kind[s] == 1 else "ballast"
        recv = "pad_compression" if kind == "pad" else "sleeper_displacement"
        cols[f"defect_{x:g}m_{kind}_correction_force_n"] = extra["correction_force"][:, s]
        cols[f"defect_{x:g}m_{recv}_m"] = extra[recv][:, s]
    return cols


def run_single(
    args: argparse.Namespace, matrix: Any, data: Any, model: Any, exc: Any, contact_law: str,
    progress: Any,
) -> tuple[Any, Any]:  # fmt: skip
    """One wheel over the defects through the one stepper: (SimulationResult, VehicleResult)."""
    from ..model import vehicle_green
    from ..model.vehicle_simulation import simulate_vehicle

    if args.sleeper:
        raise CLIError(
            "--sleeper-displacement is not available with --support-defect (the defect "
            "sleepers' displacements are in the JSON's defect_sources)"
        )
    vehicle = vehicle_green.single_wheel(matrix)
    rows = rows_for(args, model.track, vehicle, data)
    run = simulate_vehicle(
        vehicle, model.wheel, model.contact, args.duration, exc, start=args.start,
        initial=args.initial, coupling=args.coupling, contact_law=contact_law,
        progress=progress, defect_rows=rows,
    )  # fmt: skip
    return run.wheels[0], run


def run_precompute(args: argparse.Namespace, model: Any, settings: Any) -> int:
    """``wheelrail precompute --support-defect``: the matrix and the defect data.

    With -o one checked file (the periodic matrix and the defect data, stamped with
    the defects' hash); else both into the cache.
    """
    import sys
    import time
    from pathlib import Path

    from ..model import defect_rows, green_matrix, vehicle_green
    from ._util import file_size_mb, progress_bar

    found = checked(args, model.track)
    memory_check(args, settings.shape(model.track.sleeper.spacing)[1], settings.nodes)
    if args.wheels is not None and len(args.wheels) > 1 and args.output is not None:
        raise CLIError("-o with --wheels and --support-defect: not supported; use the cache")
    start = time.perf_counter()
    with progress_bar(args.quiet, "green matrix") as progress:
        if args.output is None:
            matrix, path = green_matrix.cached_green_matrix(
                model.track, settings, progress=progress
            )
        else:
            matrix = green_matrix.compute_green_matrix(model.track, settings, progress=progress)
    if args.wheels is not None and len(args.wheels) > 1:
        vehicle, _ = vehicle_green.cached_vehicle_green(
            model.track, settings, args.wheels, green=matrix
        )
    else:
        vehicle = vehicle_green.single_wheel(matrix)
    rows = rows_for(args, model.track, vehicle)
    if args.output is not None:
        path = Path(args.output)
        defect_rows.save_defective_green(path, matrix, rows)
    elapsed = time.perf_counter() - start
    specs = ", ".join(dft.spec() for dft in found)
    if args.output is None:
        print(path)
        print(rows.cache_path)
        what = f"green matrix {path} and defect data {rows.cache_path}"
    else:
        what = f"green matrix with defect data, {file_size_mb(path):.1f} MB: {path}"
    print(
        f"support defects {specs} (zone {rows.zone:g} m, {rows.n_sources} unknowns, "
        f"{rows.nbytes / 1e6:.1f} MB of defect data), {elapsed:.1f} s: {what}"
    )
    sys.stdout.flush()
    return 0
