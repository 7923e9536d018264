"""``wheelrail simulate``: the time-domain wheel/rail interaction of section 5.2.

A thin adapter over :func:`wheelrail_ros.model.simulation.simulate`; see
``docs/interaction.md``. Registered in :mod:`wheelrail_ros.cli` through
``_add_simulate``. Errors are ``ValueError``/``OSError`` (``CLIError`` for the
command-line ones), which ``cli.main`` reports as one ``wheelrail: error:``
line with exit status 2.

Examples
--------
::

    wheelrail simulate --duration 0.5                       # smooth rail, 24 m/s
    wheelrail simulate --duration 0.5 --excitation flat:depth=0.35e-3,length=0.06,centre=6.3
    wheelrail simulate --speed 60 --memory 0.08 --duration 0.3 --contact rigid --spectrum
        --excitation sine:wavelength=0.05,amplitude=8e-6
        --excitation sine:wavelength=0.06,amplitude=12e-6   # (one line)
    wheelrail simulate --duration 0.3 --initial rest --window 0.2:0.3 --json
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..model import parameters
from . import _defects, _speed, _vehicle
from ._guards import check_run, partial_output
from ._util import (
    CLIError,
    finite_float,
    int_at_least,
    position,
    positive_float,
    print_json,
    progress_bar,
    save_figure,
)

Subparsers = Any  # argparse's _SubParsersAction (private type)

HERTZ_ELASTIC = 11.86e10
"""C_H of a new rail profile, N/m^1.5 (section 5)."""
HERTZ_RIGID = 28.35e10
"""C_H of a worn rail profile, the paper's "rigid contact" (section 5.2.1), N/m^1.5."""
DEFAULT_SPEED = 24.0
DEFAULT_DT = 25e-6
DEFAULT_MEMORY = 0.1
DEFAULT_INITIAL = "preloaded"
DEFAULT_TRACK = "uic60"
INHIBITIVE_PRESET = "uic60-inhibitive-pad"
SPECTRUM_PRINT = 12  # components listed in the human-readable summary


def _contact_value(text: str) -> float:
    """``argparse`` type of --contact: elastic, rigid or C_H in N/m^1.5."""
    name = text.strip().lower()
    if name == "elastic":
        return HERTZ_ELASTIC
    if name == "rigid":
        return HERTZ_RIGID
    try:
        value = positive_float(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected elastic, rigid or a Hertz constant C_H > 0 in N/m^1.5, got {text!r}"
        ) from None
    return value


def _window(text: str) -> tuple[float, float]:
    """``argparse`` type of --window: START:END in s."""
    start, sep, end = text.partition(":")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected START:END in s, got {text!r}")
    try:
        return finite_float(start), finite_float(end)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected START:END with finite numbers in s, got {text!r}"
        ) from None


def _add_simulate(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="time-domain wheel/rail interaction on the track's Green matrix (section 5.2)",
        description=(
            "Roll a wheel (mass 550 kg, static load 100 kN for uic60) at speed V over the "
            "discretely supported track and integrate eqs. (35)-(40) step by step on the "
            "track Green matrix, with the Hertz contact P = C_H [z_w - w - z_r]_+^1.5. "
            "Everything is positive downward; an irregularity z_r is positive for a dip. "
            "Positions x are along the track from a sleeper (sleepers at x = k d, d = 0.6 m "
            "for uic60; x = 0.3 mid span). The Green matrix for (track, V, dt, T) comes "
            "from the cache (computed on first use, ~12 s for the defaults) or from "
            "--green. The statistics window skips the start transient (0.2 s after "
            "--initial rest, the memory T after --initial preloaded) and then takes the "
            "largest whole number of sleeper bays ending at the end of the run."
        ),
    )
    source = p.add_argument_group("Green matrix")
    source.add_argument(
        "--speed",
        type=positive_float,
        default=None,
        metavar="V",
        help=f"wheel speed, m/s (default {DEFAULT_SPEED:g}, or the --green file's)",
    )
    source.add_argument(
        "--green",
        metavar="FILE",
        default=None,
        help="a precomputed Green matrix (.npz from `wheelrail precompute -o`) instead of "
        "the cache; it must match --track/--pad (and --speed, --dt, ... if given)",
    )
    source.add_argument(
        "--dt",
        type=positive_float,
        default=None,
        metavar="DT",
        help=f"time step, s (default {DEFAULT_DT:g}); d / (V dt) must be a whole number",
    )
    source.add_argument(
        "--memory",
        type=positive_float,
        default=None,
        metavar="T",
        help=f"memory T of the Green functions, s (default {DEFAULT_MEMORY:g}); T/dt whole",
    )
    source.add_argument(
        "--fmax",
        type=positive_float,
        default=None,
        metavar="HZ",
        help="band limit of the Green functions, Hz (default 2872, the paper's)",
    )
    source.add_argument(
        "--df",
        type=positive_float,
        default=None,
        metavar="HZ",
        help="frequency step of the inverse Fourier integral, Hz (default 2)",
    )
    source.add_argument(
        "--nodes",
        type=int_at_least(4),
        default=None,
        help="Chebyshev-Lobatto nodes per bay of the matrix interpolation (default 16)",
    )
    model = p.add_argument_group("model")
    model.add_argument(
        "--duration", type=positive_float, required=True, metavar="S", help="simulated time, s"
    )
    model.add_argument(
        "--excitation",
        action="append",
        default=None,
        metavar="SPEC",
        help="rail irregularity (repeatable; they add up): smooth (default), "
        "sine:wavelength=L,amplitude=A[,phase=RAD] (A sin(2 pi x/L + phase)), "
        "flat:depth=E,length=L,centre=X (the wheel-flat rail indentation of 5.2.3), "
        "profile:FILE.csv (x, z_r columns in m); all in m, z_r positive for a dip",
    )
    model.add_argument(
        "--contact",
        type=_contact_value,
        default=None,
        metavar="elastic|rigid|C_H",
        help=f"Hertz constant: elastic = {HERTZ_ELASTIC:.4g} (new rail, the default), "
        f"rigid = {HERTZ_RIGID:.4g} (worn rail, the paper's 'rigid contact'), or C_H "
        "in N/m^1.5",
    )
    model.add_argument(
        "--pad",
        choices=("regular", "inhibitive"),
        default=None,
        help="rail pad: regular (default) or the pinned-pinned inhibitive pad of 5.1 "
        f"(the {INHIBITIVE_PRESET} preset; only with the default track)",
    )
    model.add_argument(
        "--track",
        default=DEFAULT_TRACK,
        metavar="PRESET|FILE.yaml",
        help=f"track parameters: a preset ({', '.join(parameters.PRESETS)}) or a YAML file "
        f"(default {DEFAULT_TRACK})",
    )
    model.add_argument(
        "--start",
        type=position,
        default=0.0,
        metavar="X",
        help="contact position at t = 0, m (default 0, above a sleeper, as in the paper); "
        "a multiple of V dt",
    )
    model.add_argument(
        "--initial",
        choices=("rest", "preloaded"),
        default=DEFAULT_INITIAL,
        help="initial state (default preloaded: a force history of P0 over the memory T "
        "and the static deflections, which removes most of the transient; rest: the "
        "paper's start, at rest in geometric contact with P = 0, a 0.15-0.2 s transient)",
    )
    model.add_argument(
        "--coupling",
        choices=("wheel",),
        default="wheel",
        help="wheel: the wheel mass under its static load is inside the model (the only "
        "one here; the displacement coupling needs a vehicle model, see the Python API)",
    )
    model.add_argument(
        "--linear",
        nargs="?",
        const="tangent",
        default=None,
        metavar="K_H",
        help="linear contact law (no tension) about the static load, with stiffness K_H in "
        "N/m (default: the Hertz tangent 1.5 C_H^(2/3) P0^(1/3); the paper's section 5.1 "
        "uses 1.028e9)",
    )
    _vehicle.add_simulate_options(model)
    _speed.add_simulate_options(model)
    _defects.add_options(model)
    model.add_argument(
        "--sleeper-displacement",
        "--sleeper",
        dest="sleeper",
        action="store_true",
        help="also compute the displacement of the nearest sleeper (slower)",
    )
    out = p.add_argument_group("output")
    out.add_argument(
        "--window",
        type=_window,
        default=None,
        metavar="START:END",
        help="statistics window, s (default: automatic, a whole number of bays after the "
        "transient)",
    )
    out.add_argument(
        "-o",
        "--output",
        metavar="FILE.csv|FILE.npz",
        default=None,
        help="write the time histories (CSV with units in the header, or .npz with metadata)",
    )
    out.add_argument(
        "--plot",
        metavar="FILE.png",
        default=None,
        help="plot the force (kN) and displacements (mm) over time (the paper's Figs. 19, 27)",
    )
    out.add_argument(
        "--spectrum",
        action="store_true",
        help="also the amplitude spectrum of P - mean over the window (Fig. 22)",
    )
    out.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    out.add_argument("--quiet", "-q", action="store_true", help="no progress bars")
    p.set_defaults(handler=_run_simulate)


# --------------------------------------------------------------------------- inputs


def _model(args: argparse.Namespace) -> parameters.Model:
    """Return the model for --track, --pad, --contact and --linear."""
    from ._options import load_model

    track = args.track
    if args.pad == "inhibitive":
        if track == INHIBITIVE_PRESET:
            pass
        elif track != DEFAULT_TRACK:
            raise CLIError(
                f"--pad inhibitive is the {INHIBITIVE_PRESET} preset and works only with the "
                f"default track {DEFAULT_TRACK}, not --track {track!r} (set the pad damping "
                "in the YAML file instead)"
            )
        track = INHIBITIVE_PRESET
    elif args.pad == "regular" and track == INHIBITIVE_PRESET:
        raise CLIError(f"--pad regular contradicts --track {INHIBITIVE_PRESET}")
    model = load_model(track)
    contact = model.contact
    if args.contact is not None:
        contact = dataclasses.replace(contact, hertz_constant=args.contact)
    if args.linear not in (None, "tangent"):
        try:
            k = positive_float(args.linear)
        except argparse.ArgumentTypeError:
            raise CLIError(
                f"--linear expects a stiffness K_H > 0 in N/m (or nothing), got {args.linear!r}"
            ) from None
        contact = dataclasses.replace(contact, linear_stiffness=k)
    elif args.linear == "tangent":
        contact = dataclasses.replace(contact, linear_stiffness=None)
    return dataclasses.replace(model, contact=contact)


def _track_label(args: argparse.Namespace) -> str:
    if args.pad == "inhibitive":
        return INHIBITIVE_PRESET
    return str(args.track)


def _green_matrix(
    args: argparse.Namespace, model: parameters.Model, loaded: Any = None
) -> tuple[Any, str]:
    """Return the Green matrix and where it came from (a file path).

    ``loaded`` is the matrix of --green already read (by ``wheelrail sweep``, which
    runs many simulations on one file); it is checked like a file read here.
    """
    from ..model import green_matrix
    from ._options import matrix_settings

    explicit = {
        name: getattr(args, attr)
        for name, attr in (
            ("speed", "speed"),
            ("dt", "dt"),
            ("memory", "memory"),
            ("fmax_hz", "fmax"),
            ("df_hz", "df"),
            ("nodes", "nodes"),
        )
        if getattr(args, attr) is not None
    }
    if args.green is not None:
        matrix = loaded if loaded is not None else _defects.load_green(args, model.track)[0]
        if parameters.parameter_hash(matrix.track) != parameters.parameter_hash(model.track):
            raise CLIError(
                f"--green {args.green!r} was computed for another track than --track "
                f"{_track_label(args)!r} ({green_matrix._diff(matrix.track, model.track)})"
            )
        differ = [
            f"--{'fmax' if k == 'fmax_hz' else 'df' if k == 'df_hz' else k} {v:g} "
            f"(the file has {getattr(matrix.settings, k):g})"
            for k, v in explicit.items()
            if not math.isclose(v, getattr(matrix.settings, k), rel_tol=1e-12)
        ]
        if differ:
            raise CLIError(f"--green {args.green!r} does not match {', '.join(differ)}")
        return matrix, str(args.green)
    defaults = green_matrix.GreenMatrixSettings()
    wanted = argparse.Namespace(
        speed=explicit.get("speed", DEFAULT_SPEED),
        dt=explicit.get("dt", DEFAULT_DT),
        memory=explicit.get("memory", DEFAULT_MEMORY),
        fmax=explicit.get("fmax_hz", defaults.fmax_hz),
        df=explicit.get("df_hz", defaults.df_hz),
        nodes=explicit.get("nodes", defaults.nodes),
    )
    settings = matrix_settings(wanted, model.track.sleeper.spacing)
    with progress_bar(args.quiet, "green matrix") as progress:
        matrix, path = green_matrix.cached_green_matrix(model.track, settings, progress=progress)
    return matrix, str(path)


def _excitation(specs: list[str] | None) -> tuple[Any, list[str]]:
    from ..model import excitation

    specs = specs or ["smooth"]
    return excitation.combine([excitation.parse(s) for s in specs]), specs


# --------------------------------------------------------------------------- run


def _run_simulate(args: argparse.Namespace) -> int:
    doc = simulate_document(args)
    if args.json:
        print_json(doc)
    elif args.wheels is not None:
        _vehicle._print(doc, doc)
    else:
        _print_summary(doc, doc, doc.get("force_spectrum"))
    return 0


def simulate_document(args: argparse.Namespace, loaded_green: Any = None) -> dict[str, Any]:
    """Run ``simulate`` on its parsed arguments and return the ``--json`` document.

    Writes -o and --plot if asked, prints nothing. ``loaded_green`` is the matrix of
    --green already in memory (see :func:`_green_matrix`).
    """
    output_kind = None
    if args.output is not None:
        output_kind = Path(args.output).suffix.lower()
        if output_kind not in (".csv", ".npz"):
            raise CLIError(f"-o {args.output!r}: the file must end in .csv or .npz")
    for opt, path in (("-o", args.output), ("--plot", args.plot)):
        if path is not None and not Path(path).resolve().parent.is_dir():
            raise CLIError(f"cannot write {opt} {path!r}: no such directory")
    if args.green is None:  # else dt is the file's, and simulate() counts the steps
        check_run(args.duration, args.dt if args.dt is not None else DEFAULT_DT)
    model = _model(args)
    _defects.checked(args, model.track)  # a bad --support-defect: refused before any work
    exc, specs = _excitation(args.excitation)
    contact_law = "linear" if args.linear is not None else "hertz"
    if _speed.varying(args):
        return _speed.speed_document(args, model, exc, specs, contact_law)
    if args.wheels is not None:
        return _vehicle.vehicle_document(args, model, exc, specs, contact_law)
    if args.wheel_excitation:
        raise CLIError("--wheel-excitation needs --wheels (e.g. --wheels 0)")
    from ..model import simulation

    data = run = None
    if args.support_defect and args.green is not None and loaded_green is None:
        loaded_green, data = _defects.load_green(args, model.track)
    matrix, green_source = _green_matrix(args, model, loaded_green)
    with progress_bar(args.quiet, "simulate") as progress, partial_output(args.output):
        if args.support_defect:
            result, run = _defects.run_single(args, matrix, data, model, exc, contact_law, progress)
        else:
            result = simulation.simulate(
                matrix, model.wheel, model.contact, args.duration, exc, start=args.start,
                initial=args.initial, coupling=args.coupling, contact_law=contact_law,
                sleeper=args.sleeper, progress=progress,
            )  # fmt: skip
    extra = {} if run is None else _defects.document(run, args.window)
    return result_document(args, model, result, green_source, matrix.settings, specs, extra,
                           columns=_defects.columns(run))  # fmt: skip


def result_document(
    args: argparse.Namespace, model: parameters.Model, result: Any, green_source: str,
    s: Any, specs: list[str], speed: dict[str, Any], columns: dict[str, Any] | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Return the ``--json`` document of a one-wheel run (``speed``: varying-speed keys).

    ``columns``: more -o columns (the support defects' sleepers, ``_defects.columns``).
    """
    from ..model import simulation

    summary = result.summary(args.window)
    spectrum = None
    if args.spectrum:
        f, a = simulation.force_spectrum(result, args.window)
        spectrum = np.column_stack([f, a])
    output_kind = None if args.output is None else Path(args.output).suffix.lower()
    if output_kind == ".csv":
        result.save_csv(args.output, columns)
    elif output_kind == ".npz":
        result.save_npz(args.output, columns)
    meta = result.metadata()
    inputs: dict[str, Any] = {
        "track": _track_label(args),
        "track_sha256": result.track_sha256,
        "green": green_source,
        "speed_m_s": s.speed,
        "speed_min_m_s": meta["speed_min_m_s"],
        "speed_max_m_s": meta["speed_max_m_s"],
        **speed,
        "dt_s": s.dt,
        "memory_s": s.memory,
        "fmax_hz": s.fmax_hz,
        "df_hz": s.df_hz,
        "nodes": s.nodes,
        "duration_s": result.duration_s,
        "n_steps": result.n_steps,
        "excitation": specs,
        "contact_law": result.contact_law,
        "hertz_constant": model.contact.hertz_constant,
        "linear_stiffness_n_per_m": result.linear_stiffness_n_per_m,
        "wheel_mass_kg": model.wheel.mass,
        "static_load_n": model.wheel.static_load,
        "start_m": result.start_m,
        "initial": args.initial,
        "coupling": args.coupling,
        "sleeper": bool(args.sleeper),
        "transient_s": result.transient_s,
        "window_requested_s": None if args.window is None else list(args.window),
        "bay_period_s": result.bay_period_s,
        "output": args.output,
        "plot": args.plot,
    }
    if args.plot is not None:
        _plot(args.plot, result, summary, spectrum, inputs)
    doc = {"version": __version__, **inputs, **summary, "units": _UNITS}
    if spectrum is not None:
        doc["force_spectrum"] = spectrum
    return doc


_UNITS = (
    "SI: s, m, N, N/m^1.5 (C_H), N/m (k_H), Hz; forces and displacements positive "
    "downward, z_r positive for a dip"
)


def _print_summary(
    inputs: dict[str, Any], summary: dict[str, Any], spectrum: np.ndarray | None
) -> None:
    w0, w1 = summary["window_s"]
    exc = " + ".join(inputs["excitation"])
    law = (
        f"linear, k_H {inputs['linear_stiffness_n_per_m']:.4g} N/m"
        if inputs["contact_law"] == "linear"
        else f"Hertz, C_H {inputs['hertz_constant']:.4g} N/m^1.5"
    )
    lines = [
        f"wheelrail {__version__} simulate: track {inputs['track']}, V {inputs['speed_m_s']:g} "
        f"m/s, dt {inputs['dt_s']:g} s, memory {inputs['memory_s']:g} s",
        f"  {inputs['duration_s']:g} s ({inputs['n_steps']} steps) from x = "
        f"{inputs['start_m']:g} m, {inputs['initial']} start; excitation: {exc}",
        f"  wheel {inputs['wheel_mass_kg']:g} kg, P0 {inputs['static_load_n'] / 1e3:g} kN; "
        f"contact {law}",
        f"  window {w0:.6g} .. {w1:.6g} s ({summary['bays']} bays): "
        f"P mean {summary['force_mean_n'] / 1e3:.4f} kN, min {summary['force_min_n'] / 1e3:.4f}"
        f", max {summary['force_max_n'] / 1e3:.4f} kN, "
        f"RMS dynamic {summary['force_rms_dynamic_n'] / 1e3:.4f} kN",
        f"  peak {summary['peak_force_n'] / 1e3:.4f} kN at t = {summary['peak_time_s']:.6g} s",
    ]
    if summary["contact_loss_s"]:
        for (a, b), imp in zip(
            summary["contact_loss_s"], summary["impacts"] + [None] * 99, strict=False
        ):
            then = f"; impact {imp['force_n'] / 1e3:.4f} kN at {imp['time_s']:.6g} s" if imp else ""
            lines.append(f"  contact lost {a:.6g} .. {b:.6g} s ({1e3 * (b - a):.3g} ms){then}")
    else:
        lines.append("  no loss of contact")
    if spectrum is not None:
        top = np.argsort(spectrum[:, 1])[::-1][:SPECTRUM_PRINT]
        top = np.sort(top)
        items = ", ".join(f"{spectrum[k, 0]:g} Hz {spectrum[k, 1]:.4g} N" for k in top)
        lines.append(f"  force spectrum, largest components: {items}")
    if inputs["output"]:
        lines.append(f"  histories written to {inputs['output']}")
    if inputs["plot"]:
        lines.append(f"  plot written to {inputs['plot']}")
    sys.stdout.write("\n".join(lines) + "\n")
    sys.stdout.flush()


def _plot(
    path: str,
    result: Any,
    summary: dict[str, Any],
    spectrum: np.ndarray | None,
    inputs: dict[str, Any],
) -> None:
    from matplotlib.figure import Figure  # lazy, as in cli._plot_receptance

    n = 3 if spectrum is not None else 2
    fig = Figure(figsize=(7.5, 2.6 * n + 0.6), layout="constrained")
    axes = fig.subplots(n, 1)
    t = result.time_s
    ax = axes[0]
    ax.plot(t, 1e-3 * result.force_n, color="C3", lw=0.9)
    ax.axvspan(*summary["window_s"], color="0.9", zorder=0, label="statistics window")
    ax.set_ylabel("contact force, kN")
    ax.set_xlabel("time, s")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    ax.plot(t, 1e3 * result.wheel_displacement_m, color="C0", lw=1.0, ls="--", label="wheel")
    ax.plot(t, 1e3 * result.rail_displacement_m, color="C1", lw=0.9, label="rail at contact")
    if result.sleeper:
        ax.plot(t, 1e3 * result.sleeper_displacement_m, color="C2", lw=0.8, label="sleeper")
    if np.any(result.roughness_m != 0.0):
        ax.plot(t, 1e3 * result.roughness_m, color="0.4", lw=0.8, ls=":", label="z_r (dip +)")
    ax.set_ylabel("displacement, mm (down +)")
    ax.set_xlabel("time, s")
    ax.invert_yaxis()  # downward positive, drawn downward
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, alpha=0.3)
    if spectrum is not None:
        ax = axes[2]
        f, a = spectrum[:, 0], spectrum[:, 1]
        keep = f <= inputs["fmax_hz"]
        ax.vlines(f[keep], 0.0, a[keep], color="C4", lw=1.0)
        ax.set_xlabel("frequency, Hz")
        ax.set_ylabel("amplitude of P - mean, N")
        ax.grid(True, alpha=0.3)
    fig.suptitle(
        f"{inputs['track']}, V = {inputs['speed_m_s']:g} m/s, {' + '.join(inputs['excitation'])}"
        f", {inputs['initial']} start\nRMS dynamic {summary['force_rms_dynamic_n'] / 1e3:.4g} "
        f"kN over {summary['bays']} bays, peak {summary['peak_force_n'] / 1e3:.4g} kN",
        fontsize=10,
    )
    save_figure(fig, path)
