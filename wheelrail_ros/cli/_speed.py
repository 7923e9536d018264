"""The varying-speed parts of ``wheelrail simulate``: --acceleration and --speed-profile.

A thin adapter over :mod:`wheelrail_ros.model.speed_simulation`; simulate.py
registers the options and hands over here when either is given (one wheel, or
several with --wheels). See ``docs/variable_speed.md``.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from ._util import CLIError, finite_float, positive_float, progress_bar


def add_simulate_options(group: argparse._ArgumentGroup) -> None:
    """Add --acceleration, --speed-profile and --speed-step to ``wheelrail simulate``."""
    group.add_argument(
        "--acceleration",
        type=finite_float,
        default=None,
        metavar="A",
        help="a constant acceleration from --speed, m/s^2 (negative: braking); the run is "
        "refused if the speed would reach 0 within --duration",
    )
    group.add_argument(
        "--speed-profile",
        default=None,
        metavar="FILE.csv",
        help="the speed over time from a CSV file with the columns time_s, speed_m_s "
        "(linear between rows; covering 0 .. --duration; speeds > 0); instead of --speed",
    )
    group.add_argument(
        "--speed-step",
        type=positive_float,
        default=None,
        metavar="DV",
        help="at varying speed: spacing of the speed grid of the Green matrices, m/s "
        "(default 2; docs/variable_speed.md gives its error)",
    )


def varying(args: argparse.Namespace) -> bool:
    """Whether the run is at a speed that changes (--acceleration or --speed-profile)."""
    if getattr(args, "speed_step", None) is not None and not (
        args.acceleration is not None or args.speed_profile is not None
    ):
        raise CLIError("--speed-step needs --acceleration or --speed-profile")
    return args.acceleration is not None or args.speed_profile is not None


def _profile(args: argparse.Namespace, default_speed: float) -> Any:
    from ..model.speed_profile import SpeedProfile

    if args.speed_profile is not None:
        if args.acceleration is not None:
            raise CLIError("give --speed-profile or --acceleration, not both")
        if args.speed is not None:
            raise CLIError("--speed-profile gives the speed; drop --speed")
        profile = SpeedProfile.read_csv(args.speed_profile)
        profile.check_duration(args.duration)
        return profile
    v0 = args.speed if args.speed is not None else default_speed
    return SpeedProfile.constant_acceleration(v0, args.acceleration, args.duration)


def _option(args: argparse.Namespace) -> str:
    if args.acceleration is not None:
        return f"--acceleration {args.acceleration:g}"
    return f"--speed-profile {args.speed_profile}"


def _settings(args: argparse.Namespace, speed_max: float, spacing: float) -> Any:
    from ..model import green_matrix, impulse
    from ._guards import check_memory, green_matrix_bytes
    from ._options import _guard_matrix, _whole_memory
    from .simulate import DEFAULT_DT, DEFAULT_MEMORY

    defaults = green_matrix.GreenMatrixSettings()
    wanted = argparse.Namespace(
        speed=speed_max,
        dt=args.dt if args.dt is not None else DEFAULT_DT,
        memory=args.memory if args.memory is not None else DEFAULT_MEMORY,
        fmax=args.fmax if args.fmax is not None else defaults.fmax_hz,
        df=args.df if args.df is not None else defaults.df_hz,
        nodes=args.nodes if args.nodes is not None else defaults.nodes,
    )
    memory = _whole_memory(wanted.memory, wanted.dt)
    # The table reaches V_max T: a huge top speed is refused by the option that gave it.
    table = green_matrix_bytes(spacing, speed_max, wanted.dt, memory, wanted.fmax, wanted.df,
                               wanted.nodes)  # fmt: skip
    check_memory(_option(args), table, f"a Green table for speeds up to {speed_max:.4g} m/s")
    settings = green_matrix.GreenMatrixSettings(
        speed=speed_max, dt=wanted.dt, memory=memory, fmax_hz=wanted.fmax, df_hz=wanted.df,
        nodes=wanted.nodes,
    )  # fmt: skip
    _guard_matrix(wanted, spacing, memory)
    impulse.frequency_grid(wanted.fmax, wanted.df)
    return settings


def speed_document(
    args: argparse.Namespace, model: Any, exc: Any, specs: list[str], contact_law: str
) -> dict[str, Any]:
    """``wheelrail simulate --acceleration|--speed-profile``: run and return the JSON dict."""
    from ..model import speed_rows as sr
    from ..model import speed_simulation
    from . import _vehicle, simulate
    from ._guards import check_memory, partial_output

    if args.green is not None:
        raise CLIError(
            "--green holds one speed; at varying speed the matrices come from the track's "
            "Green-function table (drop --green)"
        )
    if args.sleeper:
        raise CLIError("--sleeper-displacement is not available at varying speed")
    profile = _profile(args, simulate.DEFAULT_SPEED)
    lo, hi = profile.range(args.duration)
    spacing = model.track.sleeper.spacing
    settings = _settings(args, hi, spacing)
    offsets = args.wheels if args.wheels is not None else (0.0,)
    step = args.speed_step if args.speed_step is not None else speed_simulation.DEFAULT_SPEED_STEP
    n_speeds = 1 + max(1, math.ceil((hi - lo) / step - 1e-9)) if hi > lo else 1
    n_lags = round(settings.memory / settings.dt) + 1
    estimate = 8.0 * n_speeds * (2 * len(offsets) - 1) * sr.DEFAULT_ROWS_PER_BAY * n_lags
    check_memory(
        f"--speed-step {step:g}", estimate,
        f"{n_speeds:.4g} speeds x {2 * len(offsets) - 1} offsets of Green matrices",
    )  # fmt: skip
    own, own_specs = _vehicle.wheel_defects(args, len(offsets))
    with progress_bar(args.quiet, "green table") as progress:
        rows = speed_simulation.speed_rows(
            model.track, settings, offsets, (lo, hi), speed_step=step, progress=progress
        )
    if getattr(args, "support_defect", None):
        from . import _defects

        rows = _defects.wrap(args, model.track, rows, settings)
    with progress_bar(args.quiet, "simulate") as progress, partial_output(args.output):
        result = speed_simulation.simulate_speed(
            rows, model.wheel, model.contact, profile, args.duration, exc, own,
            start=args.start, initial=args.initial, coupling=args.coupling,
            contact_law=contact_law, progress=progress,
        )  # fmt: skip
    speed_keys = {
        "acceleration_m_s2": args.acceleration,
        "speed_profile": args.speed_profile,
        "speed_step_m_s": step,
        "speed_grid_m_s": [float(v) for v in rows.speeds],
        "rows_per_bay": rows.rows_per_bay,
        "speed_blocks_s": [float(m * rows.dt) for m in rows.lo[::4]],
    }
    if result.defects is not None:
        from . import _defects

        speed_keys.update(_defects.document(result, args.window))
    s = result.wheels[0].green
    source = f"green table (speed range {lo:g} .. {hi:g} m/s)"
    if args.wheels is None:
        from . import _defects

        return simulate.result_document(
            args, model, result.wheels[0], source, s, specs, speed_keys,
            columns=_defects.columns(result),
        )
    return _vehicle.result_document(
        args, model, result, source, s, specs, own_specs, contact_law, speed_keys
    )
