"""The parameters of track_node: defaults, descriptions, read-only flags, allowed values.

Pure data (no rclpy): config/track.yaml, ``track_node --help`` and the launch file's
arguments are all written from this table, and a test holds them equal.
"""

from __future__ import annotations

from typing import Any

from ..model.stepper import CONTACT_LAWS, COUPLINGS, INITIAL_STATES
from .lockstep import TRIGGERS
from .wheels import MAX_WHEELS, check_defect_specs, check_wheel_offsets

MODES = ("timer", "lockstep")
EXECUTORS = ("events", "single_threaded")

# name: (default, description, read_only, range (lo, hi) | choices | a check | None);
# a check takes the value and returns it (converted) or raises ValueError (the reason).
PARAMETERS: dict[str, tuple[Any, str, bool, Any]] = {
    "green_matrix_file": (
        "",
        "Green matrix .npz from `wheelrail precompute`; empty: the built-in default from the "
        "cache (computed on first use)",
        True,
        None,
    ),
    "track": ("uic60", "track preset (uic60, uic60-inhibitive-pad) or a YAML file", True, None),
    "wheel_offsets": (
        [0.0],
        "offsets of the wheels behind the leading wheel, m (first 0.0, increasing, at most "
        f"{MAX_WHEELS}); more than one: the wheels are coupled through the rail and every "
        "topic is per wheel under wheel_<i>/",
        True,
        check_wheel_offsets,
    ),
    "speed": (
        24.0,
        "wheel speed V, m/s; must equal the matrix file's (0: take the file's); with a "
        "varying speed, the speed at t = 0 (0: speed_min)",
        True,
        (0.0, 1000.0),
    ),
    "speed_min": (
        0.0,
        "varying speed (wheel coupling): the lowest speed the node serves, m/s; the stamped "
        "wheel_position drives the contact point (speed_min = speed_max = 0: the constant "
        "speed of the matrix)",
        True,
        (0.0, 1000.0),
    ),
    "speed_max": (
        0.0,
        "varying speed: the highest speed the node serves, m/s; a step needing a speed "
        "outside [speed_min, speed_max] is rejected and counted",
        True,
        (0.0, 1000.0),
    ),
    "dt": (
        25e-6,
        "time step, s; must equal the matrix file's (0: take the file's)",
        True,
        (0.0, 0.01),
    ),
    "memory": (0.1, "Green function memory T, s (0: take the file's)", True, (0.0, 10.0)),
    "support_defects": (
        [],
        "local support defects, each X:KEY=VALUE[,KEY=VALUE...] as the CLI's --support-defect "
        '(X a sleeper position, m; e.g. ["0.6:voided", "1.2:gap=2e-4"]); empty: the periodic '
        "track",
        True,
        check_defect_specs,
    ),
    "defect_zone": (
        9.0,
        "zone of influence of the support defects, m: a wheel and a defect sleeper farther "
        "apart do not interact",
        True,
        (0.01, 1000.0),
    ),
    "wheel_mass": (550.0, "wheel and unsprung mass M_w, kg", False, (1e-3, 1e5)),
    "static_load": (
        100e3,
        "static wheel load P0, N; a static_load message sets it too",
        False,
        (0.0, 1e7),
    ),
    "hertz_constant": (11.86e10, "Hertz constant C_H, N/m^1.5", False, (1e6, 1e14)),
    "contact_law": ("hertz", "hertz or linear (about the static point)", True, CONTACT_LAWS),
    "linear_stiffness": (
        0.0,
        "k_H for the linear law, N/m (0: Hertz tangent at P0)",
        True,
        (0.0, 1e12),
    ),
    "coupling": (
        "wheel",
        "wheel (mass inside) or displacement (z_w is an input)",
        True,
        COUPLINGS,
    ),
    "initial_state": ("preloaded", "rest (the paper's) or preloaded", True, INITIAL_STATES),
    "start_position": (0.0, "contact position at t = 0, m (0: above a sleeper)", True, (-1e6, 1e6)),
    "stepping_mode": ("timer", "timer or lockstep", True, MODES),
    "steps_per_tick": (
        400,
        "steps of dt per timer tick (without use_sim_time)",
        False,
        (1, 1_000_000),
    ),
    "tick_rate": (100.0, "timer ticks per second, Hz", False, (0.01, 10000.0)),
    "frame_id": ("rail", "frame of the published messages (x along the track, z up)", False, None),
    "irregularity_profile": (
        "",
        "CSV of x, z_r (m, z_r positive for a dip) evaluated at every sub-step; empty: none",
        True,
        None,
    ),
    "position_tolerance": (1e-3, "allowed wheel_position mismatch, m", False, (0.0, 1e3)),
    "max_lockstep_advance": (
        10.0,
        "lockstep: a request further ahead of the simulated time than this, s, is rejected",
        False,
        (1e-6, 1e6),
    ),
    "lockstep_trigger": (
        "any",
        "lockstep, wheel coupling: the stamped message(s) of each wheel that complete a step: "
        "any (the first of wheel_position, static_load_stamped), wheel_position, "
        "static_load_stamped, or both",
        True,
        TRIGGERS,
    ),
    "lockstep_timeout": (
        10.0,
        "lockstep: a step still missing a wheel's message after this many s of wall time is "
        "dropped, logged and counted (0: wait for ever)",
        False,
        (0.0, 1e5),
    ),
    "diagnostics_period": (1.0, "period of /diagnostics, s", True, (0.01, 3600.0)),
    "hardware_id": ("wheelrail_track", "hardware_id of the /diagnostics status", False, None),
    "status_period": (
        5.0,
        "period of the INFO status line (simulated time, force, real-time factor), s; 0: none",
        True,
        (0.0, 3600.0),
    ),
    "executor": ("events", "rclpy executor: events (experimental, faster) or single_threaded",
                 True, EXECUTORS),  # fmt: skip
}
