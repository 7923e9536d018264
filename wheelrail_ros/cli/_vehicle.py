"""The several-wheel parts of ``wheelrail simulate --wheels`` and ``wheelrail precompute --wheels``.

A thin adapter over :mod:`wheelrail_ros.model.vehicle_green` and
:mod:`wheelrail_ros.model.vehicle_simulation`; simulate.py and precompute.py
register the options and hand over here when ``--wheels`` is given.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ._util import CLIError, file_size_mb, progress_bar, save_figure


def wheel_offsets(text: str) -> tuple[float, ...]:
    """``argparse`` type of --wheels: comma-separated offsets behind the leading wheel, m."""
    from ..model.parameters import ParameterError
    from ..model.vehicle_green import check_offsets

    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated offsets in m (e.g. 0,2.5), got {text!r}"
        ) from None
    try:
        return check_offsets(values)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def wheel_excitation(text: str) -> tuple[int, str]:
    """``argparse`` type of --wheel-excitation: ``I=SPEC`` (wheel index, excitation spec)."""
    index, eq, spec = text.partition("=")
    try:
        i = int(index)
    except ValueError:
        i = -1
    if not eq or i < 0 or not spec:
        raise argparse.ArgumentTypeError(
            f"expected I=SPEC with I a wheel number (0 = the first of --wheels), got {text!r}"
        )
    return i, spec


def add_simulate_options(group: argparse._ArgumentGroup) -> None:
    """Add --wheels and --wheel-excitation to ``wheelrail simulate``."""
    group.add_argument(
        "--wheels",
        type=wheel_offsets,
        default=None,
        metavar="A0,A1,...",
        help="several wheels on the rail, coupled through the track: their offsets behind "
        "the leading wheel, m (one of them 0; e.g. 0,2.5 for a bogie). The JSON gains "
        "'wheels', one object per wheel in this order",
    )
    group.add_argument(
        "--wheel-excitation",
        type=wheel_excitation,
        action="append",
        default=None,
        metavar="I=SPEC",
        help="a defect of wheel I (repeatable), SPEC as --excitation, at wheel I's contact "
        "position along the track; flat:...,circumference=C repeats a wheel flat every C m",
    )


def _vehicle_green(args: argparse.Namespace, model: Any, offsets: tuple[float, ...]) -> Any:
    from ..model import vehicle_green
    from .simulate import _green_matrix

    if args.green is not None and len(offsets) > 1:
        try:
            vehicle = vehicle_green.load_vehicle_green(args.green, model.track, offsets=offsets)
        except vehicle_green.GreenMatrixFileError as exc:
            raise CLIError(f"--green with --wheels needs a vehicle file: {exc}") from None
        return vehicle, str(args.green)
    matrix, source = _green_matrix(args, model)
    if len(offsets) == 1:
        return vehicle_green.single_wheel(matrix), source
    with progress_bar(args.quiet, "cross matrices") as progress:
        vehicle, path = vehicle_green.cached_vehicle_green(
            model.track, matrix.settings, offsets, green=matrix, progress=progress
        )
    return vehicle, str(path)


def vehicle_document(
    args: argparse.Namespace, model: Any, exc: Any, specs: list[str], contact_law: str
) -> dict[str, Any]:
    """``wheelrail simulate --wheels``: the run, histories and plot; returns the JSON dict."""
    from ..model.vehicle_simulation import simulate_vehicle
    from . import _defects
    from ._guards import partial_output

    offsets = args.wheels

    own, own_specs = wheel_defects(args, len(offsets))
    if getattr(args, "support_defect", None) and args.green is not None:
        raise CLIError("--green with --wheels and --support-defect: not supported (the cache is)")
    vehicle, source = _vehicle_green(args, model, offsets)
    rows = None
    if getattr(args, "support_defect", None):
        rows = _defects.rows_for(args, model.track, vehicle)
    with progress_bar(args.quiet, "simulate") as progress, partial_output(args.output):
        result = simulate_vehicle(
            vehicle, model.wheel, model.contact, args.duration, exc, own,
            start=args.start, initial=args.initial, coupling=args.coupling,
            contact_law=contact_law, progress=progress, defect_rows=rows,
        )  # fmt: skip
    cross = {"cross_reach_m": vehicle.reach_m,
             "cross_dropped_max_abs_m_per_n_s": vehicle.dropped_max_abs,
             **_defects.document(result, args.window)}  # fmt: skip
    return result_document(
        args, model, result, source, vehicle.settings, specs, own_specs, contact_law, cross
    )


def wheel_defects(args: argparse.Namespace, n: int) -> tuple[dict[int, Any], dict[int, list]]:
    """Return the --wheel-excitation defects per wheel (and their specs); refuse --sleeper."""
    from ..model import excitation as ex

    own: dict[int, Any] = {}
    own_specs: dict[int, list[str]] = {}
    for i, spec in args.wheel_excitation or []:
        if i >= n:
            raise CLIError(f"--wheel-excitation {i}={spec}: there are wheels 0..{n - 1}")
        part = ex.parse(spec)
        own[i] = part if i not in own else own[i] + part
        own_specs.setdefault(i, []).append(spec)
    if args.sleeper:
        raise CLIError("--sleeper is not available with --wheels (one wheel only)")
    return own, own_specs


def result_document(
    args: argparse.Namespace, model: Any, result: Any, source: str, s: Any, specs: list[str],
    own_specs: dict[int, list[str]], contact_law: str, extra: dict[str, Any],
) -> dict[str, Any]:  # fmt: skip
    """Return the ``--json`` document of an N-wheel run (``extra``: cross or speed keys)."""
    offsets = result.offsets
    summary = result.summary(args.window)
    output_kind = None if args.output is None else Path(args.output).suffix.lower()
    if output_kind is not None:
        _save(args.output, output_kind, result)
    first = result.wheels[0]
    meta = first.metadata()
    inputs: dict[str, Any] = {
        "track": args.track if args.pad != "inhibitive" else "uic60-inhibitive-pad",
        "track_sha256": first.track_sha256,
        "green": source,
        "speed_m_s": s.speed,
        "speed_min_m_s": meta["speed_min_m_s"],
        "speed_max_m_s": meta["speed_max_m_s"],
        "dt_s": s.dt,
        "memory_s": s.memory,
        "fmax_hz": s.fmax_hz,
        "df_hz": s.df_hz,
        "nodes": s.nodes,
        "offsets_m": list(offsets),
        **extra,
        "duration_s": first.duration_s,
        "n_steps": first.n_steps,
        "excitation": specs,
        "wheel_excitation": {str(i): v for i, v in sorted(own_specs.items())},
        "contact_law": contact_law,
        "hertz_constant": model.contact.hertz_constant,
        "linear_stiffness_n_per_m": first.linear_stiffness_n_per_m,
        "wheel_mass_kg": model.wheel.mass,
        "static_load_n": model.wheel.static_load,
        "start_m": args.start,
        "initial": args.initial,
        "coupling": args.coupling,
        "sleeper": False,
        "transient_s": first.transient_s,
        "window_requested_s": None if args.window is None else list(args.window),
        "bay_period_s": first.bay_period_s,
        "output": args.output,
        "plot": args.plot,
    }
    if args.plot is not None:
        _plot(args.plot, result, summary, inputs)
    return {"version": __version__, **inputs, **summary, "units": _UNITS}


_UNITS = (
    "SI: s, m, N, N/m^1.5 (C_H), N/m (k_H), Hz; forces and displacements positive "
    "downward, z_r positive for a dip; offsets behind the leading wheel"
)


def _save(path: str, kind: str, result: Any) -> None:
    from . import _defects

    cols: dict[str, np.ndarray] = {"time_s": result.wheels[0].time_s}
    for i, w in enumerate(result.wheels):
        for name, values in w.columns().items():
            if name != "time_s":
                cols[f"{name}_{i}"] = values
    cols.update(_defects.columns(result))  # the support defects' sleepers, if any
    if kind == ".csv":
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh, lineterminator="\n")
            writer.writerow(list(cols))
            for row in np.column_stack(list(cols.values())):
                writer.writerow([repr(float(v)) for v in row])
    else:
        meta = {"format": "wheelrail_ros/vehicle-simulation", "version": 1,
                "offsets_m": list(result.offsets),
                "wheels": [w.metadata() for w in result.wheels]}  # fmt: skip
        with open(path, "wb") as fh:
            np.savez(fh, metadata_json=np.array(json.dumps(meta, sort_keys=True)), **cols)


def _print(inputs: dict[str, Any], summary: dict[str, Any]) -> None:
    w0, w1 = summary["window_s"]
    lines = [
        f"wheelrail {__version__} simulate: {summary['n_wheels']} wheels at "
        f"{', '.join(f'{a:g}' for a in inputs['offsets_m'])} m, track {inputs['track']}, "
        f"V {inputs['speed_m_s']:g} m/s, dt {inputs['dt_s']:g} s, memory {inputs['memory_s']:g} s",
        f"  {inputs['duration_s']:g} s ({inputs['n_steps']} steps), {inputs['initial']} start; "
        f"window {w0:.6g} .. {w1:.6g} s ({summary['bays']} bays)",
    ]
    for i, w in enumerate(summary["wheels"]):
        lines.append(
            f"  wheel {i} at {w['offset_m']:g} m: P mean {w['force_mean_n'] / 1e3:.4f} kN, "
            f"RMS dynamic {w['force_rms_dynamic_n'] / 1e3:.4f} kN, peak "
            f"{w['peak_force_n'] / 1e3:.4f} kN at {w['peak_time_s']:.6g} s, rail mean "
            f"{w['rail_displacement_mean_m'] * 1e3:.4f} mm"
            + (f", {len(w['contact_loss_s'])} contact loss(es)" if w["contact_loss_s"] else "")
        )
    sys.stdout.write("\n".join(lines) + "\n")
    sys.stdout.flush()


def _plot(path: str, result: Any, summary: dict[str, Any], inputs: dict[str, Any]) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 5.8), layout="constrained")
    ax_p, ax_w = fig.subplots(2, 1, sharex=True)
    for i, w in enumerate(result.wheels):
        label = f"wheel {i} ({result.offsets[i]:g} m)"
        ax_p.plot(w.time_s, 1e-3 * w.force_n, lw=0.9, label=label)
        ax_w.plot(w.time_s, 1e3 * w.rail_displacement_m, lw=0.9, label=label)
    ax_p.axvspan(*summary["window_s"], color="0.9", zorder=0)
    ax_p.set_ylabel("contact force, kN")
    ax_w.set_ylabel("rail under the wheel, mm (down +)")
    ax_w.invert_yaxis()
    ax_w.set_xlabel("time, s")
    for ax in (ax_p, ax_w):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{summary['n_wheels']} wheels, V = {inputs['speed_m_s']:g} m/s", fontsize=10)
    save_figure(fig, path)


def add_precompute_option(parser: argparse.ArgumentParser) -> None:
    """Add --wheels to ``wheelrail precompute``."""
    parser.add_argument(
        "--wheels",
        type=wheel_offsets,
        default=None,
        metavar="A0,A1,...",
        help="also the cross Green matrices of several wheels at these offsets behind the "
        "leading wheel, m (e.g. 0,2.5), into one checked file",
    )


def run_precompute(args: argparse.Namespace, model: Any, settings: Any) -> int:
    """``wheelrail precompute --wheels``: the vehicle matrices into a file or the cache."""
    from ..model import green_matrix, vehicle_green

    start = time.perf_counter()
    with progress_bar(args.quiet, "green matrix") as progress:
        green, _ = green_matrix.cached_green_matrix(model.track, settings, progress=progress)
    with progress_bar(args.quiet, "cross matrices") as progress:
        if args.output is None:
            vehicle, path = vehicle_green.cached_vehicle_green(
                model.track, settings, args.wheels, green=green, progress=progress
            )
        else:
            vehicle = vehicle_green.compute_vehicle_green(green, args.wheels, progress=progress)
            path = Path(args.output)
            vehicle.save(path)
    elapsed = time.perf_counter() - start
    if args.output is None:
        print(path)
    n_g, n_t = vehicle.shape
    dropped = (
        f"pairs beyond {vehicle.reach_m:g} m dropped (|g| <= {vehicle.dropped_max_abs:.3g} "
        "m/(N s))"
        if (vehicle.pair_index < 0).any()
        else f"no pair dropped (reach {vehicle.reach_m:g} m)"
    )
    print(
        f"vehicle green matrices for wheels at {', '.join(f'{a:g}' for a in args.wheels)} m: "
        f"{len(vehicle.matrices)} matrices {n_g} x {n_t}, {file_size_mb(path):.1f} MB, "
        f"{dropped}, {elapsed:.1f} s: {path}"
    )
    sys.stdout.flush()
    return 0
