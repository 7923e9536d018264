"""The ``wheelrail`` command line.

Each subcommand is a pair of functions: ``_add_<name>(subparsers)`` declares
its arguments and sets ``handler`` to ``_run_<name>(args) -> int``, a thin
adapter over the physics API (:mod:`wheelrail_ros.parameters`,
:mod:`wheelrail_ros.track`). To add a subcommand, write the pair and append
the ``_add_`` function to ``SUBCOMMANDS``.

Errors: any ``ValueError`` (which includes ``ParameterError`` and the
physics' frequency and position checks) or ``OSError`` is reported as one
``wheelrail: error: ...`` line on stderr with exit status 2, never as a
traceback. Units: SI throughout (m, Hz, m/N, m/(N s)), except in plot axes
(ms, um/(N s)).

Examples
--------
::

    wheelrail receptance --x 0.3 --log --points 200
    wheelrail receptance --x 0 --sleeper --json
    wheelrail receptance --x 0.3 --sleepers 40 --csv out.csv --plot out.png
    wheelrail green --x 0.3 --xi 0.3 --plot g.png
    wheelrail green --x 0 --sleeper --json
    wheelrail precompute                      # the default matrix, into the cache
    wheelrail precompute --dt 1e-4 --memory 0.02 --fmax 1000 --df 4 -o g.npz
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import __version__, parameters
from ._cli_util import (
    PROG,
    ArgumentParser,
    CLIError,
    add_output_options,
    file_size_mb,
    finite_float,
    frequency_grid,
    int_at_least,
    positive_float,
    print_json,
    progress_bar,
    report_error,
    save_figure,
    write_csv,
)
from .cli_cosim import _add_cosim
from .cli_fmu import _add_fmu
from .cli_harmonic import _add_harmonic
from .cli_report import _add_report
from .cli_simulate import _add_simulate

Subparsers = Any  # argparse's _SubParsersAction (private type)


# --------------------------------------------------------------------------- receptance


def _add_receptance(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "receptance",
        help="vertical receptance of the rail (or a sleeper) over frequency",
        description=(
            "Vertical receptance alpha(x, xi, f) of the track, m/N: downward displacement "
            "at x per unit downward harmonic force on the rail at xi (MODEL.md conventions). "
            "Sleepers stand at x = k d (d = sleeper bay, 0.6 m for uic60): x = 0 is above a "
            "sleeper, x = d/2 mid span."
        ),
    )
    p.add_argument(
        "--x",
        type=finite_float,
        default=0.3,
        metavar="X",
        help="response position, m (default 0.3, mid span)",
    )
    p.add_argument(
        "--xi",
        type=finite_float,
        default=None,
        metavar="XI",
        help="force position, m (default: same as --x, a point receptance)",
    )
    p.add_argument(
        "--sleeper",
        action="store_true",
        help="receptance of the sleeper at --x (x must be a multiple of d) instead of the rail",
    )
    p.add_argument(
        "--track",
        default="uic60",
        metavar="PRESET|FILE.yaml",
        help=f"track parameters: a preset ({', '.join(parameters.PRESETS)}) or a YAML file "
        "(default uic60)",
    )
    p.add_argument("--fmin", type=finite_float, default=10.0, help="lowest frequency, Hz (10)")
    p.add_argument("--fmax", type=finite_float, default=5000.0, help="highest frequency, Hz (5000)")
    p.add_argument(
        "--points", type=int_at_least(2), default=500, help="number of frequencies (500)"
    )
    p.add_argument(
        "--log", action="store_true", help="geometric frequency spacing (default linear)"
    )
    p.add_argument(
        "--sleepers",
        type=int_at_least(2),
        default=None,
        metavar="N",
        help="the paper's finite track of N sleepers (eq. 24; the paper uses 40); "
        "default: the exactly periodic infinite track",
    )
    add_output_options(p, plot_help="also plot the magnitude (dB re 1 m/N) and phase to FILE.png")
    p.set_defaults(handler=_run_receptance)


def _sleeper_number(x: float, spacing: float) -> int:
    """Return the sleeper number k with k d = x; refuse an x between sleepers."""
    k = round(x / spacing)
    if abs(x - k * spacing) > 1e-9 * max(1.0, abs(x)):
        raise CLIError(
            f"--sleeper needs --x at a sleeper, a multiple of the bay d = {spacing:g} m "
            f"(nearest: {k * spacing:g} m), got {x:g} m"
        )
    return int(k)


def _load_model(spec: str) -> Any:
    """Load a preset or YAML file; a name that is neither gets a message saying so."""
    if spec not in parameters.PRESETS and not Path(spec).exists():
        raise CLIError(
            f"--track {spec!r} is neither a preset ({', '.join(parameters.PRESETS)}) "
            "nor an existing YAML file"
        )
    return parameters.load(spec)


def _model_label(n_sleepers: int | None) -> str:
    if n_sleepers is None:
        return "periodic infinite track (exact)"
    return f"finite track of {n_sleepers} sleepers (eq. 24)"


def _run_receptance(args: argparse.Namespace) -> int:
    from . import track

    model = _load_model(args.track)
    frequency = frequency_grid(args.fmin, args.fmax, args.points, args.log)
    x = args.x
    xi = x if args.xi is None else args.xi
    sleeper_index = None
    if args.sleeper:
        sleeper_index = _sleeper_number(x, model.track.sleeper.spacing)
        alpha = track.sleeper_receptance(
            model.track, frequency, xi, sleeper=sleeper_index, n_sleepers=args.sleepers
        )
    else:
        alpha = track.receptance(model.track, frequency, x, xi, n_sleepers=args.sleepers)
    alpha = np.asarray(alpha, dtype=complex).reshape(frequency.shape)
    if not np.all(np.isfinite(alpha)):
        raise CLIError("the receptance is not finite at some frequency (check the parameters)")

    meta: dict[str, Any] = {
        "track": str(args.track),
        "track_hash": parameters.parameter_hash(model.track),
        "x_m": x,
        "xi_m": xi,
        "sleeper": bool(args.sleeper),
        "sleeper_index": sleeper_index,
        "n_sleepers": args.sleepers,
        "model": "periodic" if args.sleepers is None else "finite",
        "fmin_hz": args.fmin,
        "fmax_hz": args.fmax,
        "points": args.points,
        "spacing": "log" if args.log else "linear",
    }
    columns = {
        "frequency_hz": frequency,
        "receptance_real_m_per_n": alpha.real,
        "receptance_imag_m_per_n": alpha.imag,
        "receptance_abs_m_per_n": np.abs(alpha),
    }
    if args.plot is not None:
        _plot_receptance(args.plot, frequency, alpha, meta)
    if args.json:
        units = (
            "SI: frequency in Hz, receptance in m/N (downward displacement per unit "
            "downward force, exp(j omega t) time dependence); positions in m"
        )
        print_json({"version": __version__, **meta, "units": units, **columns})
    elif args.csv is not None:
        write_csv(args.csv, columns)
    else:
        _print_receptance_table(frequency, alpha, meta)
    return 0


def _print_receptance_table(
    frequency: npt.NDArray[np.float64], alpha: npt.NDArray[np.complex128], meta: dict[str, Any]
) -> None:
    where = (
        f"sleeper {meta['sleeper_index']} (at x = {meta['x_m']:g} m)"
        if meta["sleeper"]
        else f"rail at x = {meta['x_m']:g} m"
    )
    lines = [
        f"# wheelrail {__version__} receptance: track {meta['track']}",
        f"# response: {where}; force on the rail at xi = {meta['xi_m']:g} m",
        f"# model: {_model_label(meta['n_sleepers'])}",
        f"# {meta['points']} frequencies, {meta['spacing']} spacing, "
        f"{meta['fmin_hz']:g} .. {meta['fmax_hz']:g} Hz; receptance in m/N, downward positive",
        f"# {'frequency_hz':>12} {'real':>13} {'imag':>13} {'magnitude':>12}",
    ]
    for f, a in zip(frequency, alpha, strict=True):
        lines.append(f"{f:14.4f} {a.real:13.5e} {a.imag:13.5e} {abs(a):12.5e}")
    sys.stdout.write("\n".join(lines) + "\n")
    sys.stdout.flush()


def _plot_receptance(
    path: str,
    frequency: npt.NDArray[np.float64],
    alpha: npt.NDArray[np.complex128],
    meta: dict[str, Any],
) -> None:
    # Lazy: matplotlib costs ~0.3 s to import. The bare Figure renders through
    # the Agg canvas without touching pyplot or the global backend.
    from matplotlib.figure import Figure

    keep = frequency > 0.0  # a log axis cannot show 0 Hz
    f, a = frequency[keep], alpha[keep]
    where = f"sleeper {meta['sleeper_index']}" if meta["sleeper"] else "rail"
    model = _model_label(meta["n_sleepers"])
    fig = Figure(figsize=(7.0, 5.2), layout="constrained")
    ax_mag, ax_phase = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    ax_mag.semilogx(f, 20.0 * np.log10(np.abs(a)), color="C0", lw=1.3)
    ax_mag.set_ylabel("|receptance|, dB re 1 m/N")
    ax_mag.grid(True, which="both", alpha=0.3)
    ax_phase.semilogx(f, np.degrees(np.angle(a)), color="C1", lw=1.0)
    ax_phase.set_ylabel("phase, deg")
    ax_phase.set_yticks([-180, -90, 0, 90, 180])
    ax_phase.set_ylim(-190, 190)
    ax_phase.set_xlabel("frequency, Hz")
    ax_phase.grid(True, which="both", alpha=0.3)
    ax_mag.set_title(
        f"{meta['track']}: {where} receptance, x = {meta['x_m']:g} m, "
        f"xi = {meta['xi_m']:g} m\n{model}",
        fontsize=10,
    )
    save_figure(fig, path)


# --------------------------------------------------------------------------- green


def _add_green(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "green",
        help="real Green function (impulse response) of the rail or a sleeper, eq. (12)-(13)",
        description=(
            "Real Green function g(x, xi, t), m/(N s): downward displacement at x and time t "
            "per unit downward impulse on the rail at xi at t = 0, the band-limited inverse "
            "Fourier transform of the exactly periodic receptance (cubic-spline Filon "
            "quadrature, eq. 12). The rail's drive-point peak grows with the band limit "
            "(Timoshenko shear wave): it is always stated. Sleepers stand at x = k d."
        ),
    )
    p.add_argument(
        "--x",
        type=finite_float,
        default=0.3,
        metavar="X",
        help="response position, m (default 0.3, mid span); with --sleeper the sleeper's",
    )
    p.add_argument(
        "--xi",
        type=finite_float,
        default=None,
        metavar="XI",
        help="impulse position, m (default: same as --x, the drive point)",
    )
    p.add_argument(
        "--sleeper",
        action="store_true",
        help="response of the sleeper at --x (a multiple of d) instead of the rail, eq. (13)",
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
        type=positive_float,
        default=2872.0,
        help="band limit of the integral, Hz (default 2872, the paper's)",
    )
    p.add_argument(
        "--df",
        type=positive_float,
        default=2.0,
        help="frequency step of the integral, Hz (default 2; fmax must be a multiple)",
    )
    p.add_argument(
        "--duration", type=positive_float, default=0.1, metavar="S", help="last time, s (0.1)"
    )
    p.add_argument(
        "--dt", type=positive_float, default=25e-6, metavar="S", help="time step, s (25e-6)"
    )
    add_output_options(
        p, plot_help="also plot g (um/(N s)) over time (ms), as the paper's Figs. 9-13"
    )
    p.set_defaults(handler=_run_green)


_MAX_TIMES = 1_000_001  # bounds the (times x frequencies) quadrature weights
_TIME_CHUNK = 4096


def _time_grid(duration: float, dt: float) -> npt.NDArray[np.float64]:
    """``0, dt, ..., <= duration``; refuses a step longer than the duration or too many."""
    n = math.floor(duration / dt * (1.0 + 1e-12))
    if n < 1:
        raise CLIError(f"--dt ({dt:g} s) must not exceed --duration ({duration:g} s)")
    if n + 1 > _MAX_TIMES:
        raise CLIError(
            f"--duration / --dt gives {n + 1} times, more than {_MAX_TIMES}: "
            "use a longer --dt or a shorter --duration"
        )
    return np.arange(n + 1) * dt


def _run_green(args: argparse.Namespace) -> int:
    from . import impulse

    model = _load_model(args.track)
    x = args.x
    xi = x if args.xi is None else args.xi
    sleeper_index = None
    if args.sleeper:
        sleeper_index = _sleeper_number(x, model.track.sleeper.spacing)
    impulse.frequency_grid(args.fmax, args.df)  # refuse a bad grid before any work
    t = _time_grid(args.duration, args.dt)
    # Batches of times bound the quadrature weights' memory; the receptance
    # of one point is cheap to recompute per batch.
    g = np.concatenate(
        [
            np.asarray(
                impulse.real_green_function(
                    model.track,
                    x,
                    xi,
                    t[lo : lo + _TIME_CHUNK],
                    sleeper=args.sleeper,
                    fmax_hz=args.fmax,
                    df_hz=args.df,
                ),
                dtype=float,
            ).reshape(-1)
            for lo in range(0, t.size, _TIME_CHUNK)
        ]
    )
    if not np.all(np.isfinite(g)):
        raise CLIError("the Green function is not finite (check the parameters)")
    k = int(np.argmax(np.abs(g)))
    meta: dict[str, Any] = {
        "track": str(args.track),
        "track_hash": parameters.parameter_hash(model.track),
        "x_m": x,
        "xi_m": xi,
        "sleeper": bool(args.sleeper),
        "sleeper_index": sleeper_index,
        "model": "periodic",
        "fmax_hz": args.fmax,
        "df_hz": args.df,
        "band_limit_hz": args.fmax,
        "duration_s": args.duration,
        "dt_s": args.dt,
        "points": int(t.size),
        "peak_m_per_ns": float(g[k]),
        "peak_time_s": float(t[k]),
    }
    if args.plot is not None:
        _plot_green(args.plot, t, g, meta)
    if args.json:
        units = (
            "SI: time in s, Green function in m/(N s) (downward displacement per unit "
            "downward impulse); positions in m, frequencies in Hz"
        )
        print_json(
            {"version": __version__, **meta, "units": units, "time_s": t, "green_m_per_ns": g}
        )
    elif args.csv is not None:
        write_csv(args.csv, {"time_s": t, "green_m_per_ns": g})
    else:
        _print_green_table(t, g, meta)
    return 0


def _green_where(meta: dict[str, Any]) -> str:
    if meta["sleeper"]:
        return f"sleeper {meta['sleeper_index']} (at x = {meta['x_m']:g} m)"
    return f"rail at x = {meta['x_m']:g} m"


def _print_green_table(
    t: npt.NDArray[np.float64], g: npt.NDArray[np.float64], meta: dict[str, Any]
) -> None:
    lines = [
        f"# wheelrail {__version__} green: track {meta['track']}, periodic infinite track",
        f"# response: {_green_where(meta)}; impulse on the rail at xi = {meta['xi_m']:g} m",
        f"# band limit {meta['band_limit_hz']:g} Hz, df {meta['df_hz']:g} Hz; "
        f"{meta['points']} times, dt {meta['dt_s']:g} s",
        f"# peak {meta['peak_m_per_ns']:.6e} m/(N s) at t = {meta['peak_time_s']:.6g} s",
        f"# {'time_s':>12} {'green_m_per_ns':>15}",
    ]
    lines.extend(f"{ti:14.7e} {gi:15.7e}" for ti, gi in zip(t, g, strict=True))
    sys.stdout.write("\n".join(lines) + "\n")
    sys.stdout.flush()


def _plot_green(
    path: str, t: npt.NDArray[np.float64], g: npt.NDArray[np.float64], meta: dict[str, Any]
) -> None:
    from matplotlib.figure import Figure  # lazy, as in _plot_receptance

    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(1e3 * t, 1e6 * g, color="C0", lw=0.9)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("time, ms")
    ax.set_ylabel("g, \u00b5m/(N s)")
    ax.set_xlim(1e3 * t[0], 1e3 * t[-1])
    ax.grid(True, alpha=0.3)
    ax.set_title(
        f"{meta['track']}: {_green_where(meta)}, impulse at xi = {meta['xi_m']:g} m\n"
        f"band limit {meta['band_limit_hz']:g} Hz (df {meta['df_hz']:g} Hz); peak "
        f"{1e6 * meta['peak_m_per_ns']:.4g} \u00b5m/(N s) at {1e3 * meta['peak_time_s']:.3g} ms",
        fontsize=10,
    )
    save_figure(fig, path)


# --------------------------------------------------------------------------- precompute


def _add_precompute(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "precompute",
        help="compute the track's Green matrix (section 4) into a file or the cache",
        description=(
            "Compute the rail and sleeper Green matrices of section 4 (N_g = d/(V dt) contact "
            "positions of one bay by N_t = T/dt + 1 lags) and write them to a checked .npz "
            "file. Without -o the matrix goes into the cache (WHEELRAIL_CACHE_DIR, else "
            "XDG_CACHE_HOME/wheelrail_ros, else ~/.cache/wheelrail_ros), where the "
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
    where.add_argument("-o", "--output", metavar="FILE", default=None, help="write FILE (.npz)")
    where.add_argument(
        "--cache",
        action="store_true",
        help="write into (or reuse from) the cache and print the path (the default)",
    )
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(handler=_run_precompute)


def _matrix_settings(args: argparse.Namespace, spacing: float) -> Any:
    """Return checked :class:`GreenMatrixSettings`; a non-whole N_g names the nearest dt."""
    from . import green_matrix, impulse

    # The rows of one bay first (with a memory and band limit that always pass),
    # so that a bad V, dt pair is reported with a valid dt to use instead.
    probe = green_matrix.GreenMatrixSettings(
        speed=args.speed,
        dt=args.dt,
        memory=args.dt,
        fmax_hz=0.25 / args.dt if args.dt > 0.0 else 1.0,
        df_hz=args.df,
    )
    try:
        probe.shape(spacing)
    except parameters.ParameterError as exc:
        n = max(1, round(spacing / (args.speed * args.dt)))
        raise CLIError(
            f"{exc} (d = {spacing:g} m, V = {args.speed:g} m/s); the nearest valid "
            f"--dt is d/(V*{n}) = {spacing / (args.speed * n):.9g} s (N_g = {n})"
        ) from None
    settings = green_matrix.GreenMatrixSettings(
        speed=args.speed,
        dt=args.dt,
        memory=args.memory,
        fmax_hz=args.fmax,
        df_hz=args.df,
        nodes=args.nodes,
    )
    impulse.frequency_grid(args.fmax, args.df)  # fmax a multiple of df, before any work
    return settings


def _run_precompute(args: argparse.Namespace) -> int:
    import time

    from . import green_matrix

    model = _load_model(args.track)
    settings = _matrix_settings(args, model.track.sleeper.spacing)
    if args.output is not None:
        parent = Path(args.output).resolve().parent
        if not parent.is_dir():
            raise CLIError(f"cannot write {args.output!r}: no such directory {str(parent)!r}")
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
    sys.stdout.flush()
    return 0


# --------------------------------------------------------------------------- parser, main

SUBCOMMANDS: tuple[Callable[[Subparsers], None], ...] = (
    _add_receptance,
    _add_green,
    _add_precompute,
    _add_harmonic,
    _add_simulate,
    _add_fmu,
    _add_report,
    _add_cosim,
)


def build_parser() -> argparse.ArgumentParser:
    """Return the ``wheelrail`` argument parser with every subcommand registered."""
    parser = ArgumentParser(
        prog=PROG,
        description=(
            "Wheel/rail vertical interaction on a discretely supported track "
            "(Mazilu 2007 Green's-function model). SI units."
        ),
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    parser.set_defaults(handler=None)
    subparsers = parser.add_subparsers(title="subcommands", metavar="COMMAND")
    for add in SUBCOMMANDS:
        add(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``wheelrail`` command line.

    Parameters
    ----------
    argv : Sequence[str] or None, optional
        Arguments without the program name; defaults to ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 on success, 2 for bad input (one ``wheelrail: error:``
        line on stderr), 1 for a broken output pipe, 130 when interrupted.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except SystemExit as exc:  # --help, --version, usage errors
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if args.handler is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.handler(args))
    except (ValueError, OSError) as exc:  # ParameterError, FrequencyError, CLIError, I/O
        if isinstance(exc, BrokenPipeError):
            return _broken_pipe()
        return report_error(exc)
    except KeyboardInterrupt:
        return 130


def _broken_pipe() -> int:
    # The reader (e.g. `| head`) went away: stay quiet, as other filters do.
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
