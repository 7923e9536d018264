"""Time-domain wheel/rail simulations on a Green matrix (section 5.2), as a batch.

:func:`simulate` runs a :class:`~wheelrail_ros.model.stepper.Stepper` for a given
duration over an excitation and returns a :class:`SimulationResult`: the time
histories (SI units, everything positive downward, ``z_r`` positive for a dip;
docs/model.md, section 3) and the settings they were made with. :meth:`SimulationResult.summary`
gives the statistics of the paper's section 5.2 over a whole number of sleeper
bays; :func:`force_spectrum` the harmonics of the contact force (Fig. 22).

Samples are the steps ``n = 1 .. N`` at ``t_n = n dt``; the state at t = 0 (the
initial state) is not a sample. The contact point is at ``start + V t_n``.

Statistics window (``summary(window=None)``): first skip the start transient,
:func:`transient_skip`: 0.2 s after the paper's ``"rest"`` start (section 5.2.1:
the transient "fades away" after 0.15-0.2 s), the memory T after a
``"preloaded"`` start (the fictitious constant force history has then left
the memory); then take the largest whole number of sleeper bays (``d / V``
each) that ends at the end of the run. A periodic steady state then gives
statistics and a spectrum that do not depend on where the window starts.

No ROS and no command line here; :mod:`wheelrail_ros.cli.simulate` is the CLI.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import __version__
from .divergence import (  # noqa: F401 - DivergenceError is part of this module's API
    MAX_POSITION_M,
    DivergenceError,
    Watch,
)
from .excitation import (
    Excitation,
    ExcitationError,
    Profile,
    Sum,
    combine,
    resolution_warnings,
)
from .green_matrix import GreenMatrix, GreenMatrixSettings
from .parameters import Contact, Wheel, parameter_hash
from .roughness import band_limit
from .spectrum import force_spectrum  # noqa: F401 - part of this module's API
from .stepper import Stepper

Real = npt.NDArray[np.float64]
Progress = Callable[[str, float], None]

_log = logging.getLogger("wheelrail_ros.simulation")
FORMAT_NAME = "wheelrail_ros/simulation"
FORMAT_VERSION = 1
REST_TRANSIENT_S = 0.2
"""Transient skipped after the paper's ``"rest"`` start, s (section 5.2.1: 0.15-0.2 s)."""
IMPACT_WINDOW_S = 0.01
"""An impact is the largest force within this time after contact is regained, s."""
MAX_STEPS = 10_000_000
"""Largest run (about 0.6 GB of histories); 250 s at dt = 25 us."""

ARRAYS = (
    "time_s", "position_m", "roughness_m", "force_n", "wheel_displacement_m",
    "rail_displacement_m", "sleeper_displacement_m",
)  # fmt: skip
_SETTINGS = (
    "speed_m_s", "dt_s", "memory_s", "bay_m", "start_m", "initial", "coupling", "contact_law",
    "sleeper", "wheel_mass_kg", "static_load_n", "hertz_constant", "linear_stiffness_n_per_m",
    "excitation", "track_sha256",
)  # fmt: skip


def transient_skip(initial: str, memory: float) -> float:
    """Start transient skipped by the automatic window, s.

    ``"rest"``: 0.2 s (the paper's start; its transient lasts 0.15-0.2 s at
    24 m/s). ``"preloaded"``: the memory T (the Green matrix's), after which
    the force history is entirely simulated.
    """
    if initial == "rest":
        return REST_TRANSIENT_S
    if initial == "preloaded":
        return float(memory)
    raise ValueError(f"initial must be 'rest' or 'preloaded', got {initial!r}")


@dataclasses.dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time histories of one run (per step n = 1 .. N) and what they were made with.

    Attributes
    ----------
    time_s : ndarray
        ``t_n = n dt``, s.
    position_m : ndarray
        Contact point ``start + V t_n``, m (sleepers at multiples of ``bay_m``).
    roughness_m : ndarray
        Irregularity z_r at the contact point, m, positive for a dip.
    force_n : ndarray
        Contact force P, N, downward on the rail; exactly 0 without contact.
    wheel_displacement_m, rail_displacement_m : ndarray
        z_w and the rail w at the contact point, m, downward.
    sleeper_displacement_m : ndarray
        The nearest sleeper's vertical displacement, m, downward (NaN unless
        ``sleeper``).
    iterations : ndarray
        Newton iterations of the contact solve per step.
    speed_m_s, dt_s, memory_s, bay_m : float
        V, dt, the memory T and the sleeper bay d.
    start_m : float
        Contact position at t = 0, m.
    initial, coupling, contact_law : str
        The stepper's initial state, coupling and contact law.
    sleeper : bool
        Whether the sleeper displacement was computed.
    wheel_mass_kg, static_load_n, hertz_constant : float
        M_w, P0 and C_H (N/m^1.5).
    linear_stiffness_n_per_m : float or None
        k_H of the linear contact law (None for the Hertz law).
    excitation : str
        Description of the excitation (its ``repr``).
    track_sha256 : str
        :func:`~wheelrail_ros.model.parameters.parameter_hash` of the track.
    green : GreenMatrixSettings
        The Green matrix settings.
    speed_history_m_s : ndarray or None
        At a speed that changes, the speed at each step, m/s (``speed_m_s`` is then
        the mean speed and the automatic window is by bays passed,
        :func:`~.speed_profile.bay_window`); None at constant speed.
    """

    time_s: Real
    position_m: Real
    roughness_m: Real
    force_n: Real
    wheel_displacement_m: Real
    rail_displacement_m: Real
    sleeper_displacement_m: Real
    iterations: Real
    speed_m_s: float
    dt_s: float
    memory_s: float
    bay_m: float
    start_m: float
    initial: str
    coupling: str
    contact_law: str
    sleeper: bool
    wheel_mass_kg: float
    static_load_n: float
    hertz_constant: float
    linear_stiffness_n_per_m: float | None
    excitation: str
    track_sha256: str
    green: GreenMatrixSettings
    speed_history_m_s: Real | None = None

    # -- derived -------------------------------------------------------------------------
    @property
    def n_steps(self) -> int:
        """Number of steps N."""
        return int(self.time_s.size)

    @property
    def duration_s(self) -> float:
        """Simulated time N dt, s."""
        return self.n_steps * self.dt_s

    @property
    def bay_period_s(self) -> float:
        """Sleeper-passing period d / V, s."""
        return self.bay_m / self.speed_m_s

    @property
    def steps_per_bay(self) -> int:
        """Steps per sleeper bay, d / (V dt) (a whole number: the Green matrix rows)."""
        return round(self.bay_m / (self.speed_m_s * self.dt_s))

    @property
    def transient_s(self) -> float:
        """Start transient skipped by the automatic window, s (:func:`transient_skip`)."""
        return transient_skip(self.initial, self.memory_s)

    def metadata(self) -> dict[str, Any]:
        """Return the settings as a JSON-ready dictionary."""
        meta = {name: getattr(self, name) for name in _SETTINGS}
        meta["green"] = dataclasses.asdict(self.green)
        meta["duration_s"] = self.duration_s
        meta["n_steps"] = self.n_steps
        meta["transient_s"] = self.transient_s
        v = self.speed_history_m_s if self.speed_history_m_s is not None else [self.speed_m_s]
        meta["speed_min_m_s"], meta["speed_max_m_s"] = float(np.min(v)), float(np.max(v))
        return meta

    # -- statistics ----------------------------------------------------------------------
    def window_slice(self, window: tuple[float, float] | None = None) -> tuple[slice, float, float]:
        """Return the samples of the statistics window and its ``[start, end]``, s.

        The window holds the samples with ``start < t <= end``. Without
        ``window``: the automatic window (module docstring).
        """
        dt = self.dt_s
        end_time = self.duration_s
        if window is None and self.speed_history_m_s is not None:
            from .speed_profile import varying_window

            return varying_window(self)
        if window is None:
            skip = self.transient_s
            n_bay = self.steps_per_bay
            bays = (self.n_steps - round(skip / dt)) // n_bay if self.n_steps else 0
            if bays < 1 and self.n_steps >= 2:
                # Too short to skip the transient: shrink the window to the whole bays
                # of the run (or all of it), and say so.
                bays = self.n_steps // n_bay
                first = self.n_steps - bays * n_bay if bays else 0
                _log.warning(
                    "the run (%.6g s) is shorter than the %.6g s start transient (%s start) "
                    "plus one sleeper bay of %.6g s: the statistics window shrinks to "
                    "%.6g .. %.6g s and includes part of the transient",
                    end_time, skip, self.initial, self.bay_period_s, first * dt, end_time,
                )
                return slice(first, self.n_steps), first * dt, end_time
            if bays < 1:
                need = skip + self.bay_period_s
                raise ValueError(
                    f"the run ({end_time:.6g} s) is too short for statistics: after the "
                    f"{skip:.6g} s start transient ({self.initial} start) it needs at least "
                    f"one sleeper bay of {self.bay_period_s:.6g} s, i.e. >= {need:.6g} s; "
                    "use a longer duration (--duration) or give the window (--window START:END)"
                )
            first = self.n_steps - bays * n_bay
            return slice(first, self.n_steps), first * dt, end_time
        try:
            start, end = (float(v) for v in window)
        except (TypeError, ValueError):
            raise ValueError(f"window must be (start, end) in s, got {window!r}") from None
        if not (math.isfinite(start) and math.isfinite(end)):
            raise ValueError(f"window must be finite, got [{start!r}, {end!r}] s")
        if not start < end:
            raise ValueError(f"window start ({start:g} s) must be less than its end ({end:g} s)")
        if start < -0.5 * dt or end > end_time + 0.5 * dt:
            raise ValueError(
                f"window [{start:g}, {end:g}] s is outside the run [0, {end_time:.6g}] s"
            )
        # Sample n (t = n dt) is inside when start < n dt <= end, half a step of slack.
        first = max(0, math.floor(start / dt + 0.5))  # index of the first sample after start
        last = min(self.n_steps, math.floor(end / dt + 0.5))
        if last - first < 2:
            raise ValueError(
                f"window [{start:g}, {end:g}] s holds fewer than 2 samples (dt = {dt:g} s)"
            )
        return slice(first, last), start, end

    def _loss_runs(self) -> list[tuple[int, int]]:
        """Index runs ``(first, after)`` of samples with P == 0 (``after`` may be N)."""
        lost = self.force_n == 0.0
        if not lost.any():
            return []
        edges = np.diff(np.concatenate(([0], lost.astype(np.int8), [0])))
        first = np.flatnonzero(edges == 1)
        after = np.flatnonzero(edges == -1)  # index of the first sample in contact again
        return [(int(a), int(b)) for a, b in zip(first, after, strict=True)]

    def contact_loss(self) -> list[list[float]]:
        """Intervals ``[start, end]`` (s) of the whole run where P == 0 exactly.

        ``start`` is the time of the first sample without contact, ``end`` that
        of the first sample in contact again, so that ``end - start`` is the
        number of samples with P = 0 times dt; a loss that lasts to the end of
        the run ends at the time of the last sample.
        """
        t = self.time_s
        return [
            [float(t[a]), float(t[b]) if b < self.n_steps else float(t[-1])]
            for a, b in self._loss_runs()
        ]

    def impacts(self) -> list[dict[str, float]]:
        """Return the largest force within 10 ms after each loss of contact ends.

        One ``{"time_s", "force_n"}`` per contact loss that ends within the run,
        searched over the samples ``end <= t <= end + 10 ms``.
        """
        out = []
        n_after = round(IMPACT_WINDOW_S / self.dt_s)
        for _, b in self._loss_runs():
            if b >= self.n_steps:
                continue
            k = b + int(np.argmax(self.force_n[b : b + n_after + 1]))
            out.append({"time_s": float(self.time_s[k]), "force_n": float(self.force_n[k])})
        return out

    def summary(self, window: tuple[float, float] | None = None) -> dict[str, Any]:
        """Statistics of the contact force.

        Over the window (automatic or ``window=(start, end)``, s):
        ``force_min_n``, ``force_max_n``, ``force_mean_n``,
        ``force_rms_dynamic_n`` (RMS of P - mean, the paper's "effective
        dynamic force"), ``window_s`` ([start, end]) and ``bays`` (the window
        length in sleeper bays), ``rail_displacement_mean_m``, ``rail_displacement_max_m`` and
        ``wheel_displacement_mean_m`` (w and z_w). Over the whole run: ``peak_force_n`` and
        ``peak_time_s``, ``contact_loss_s`` (list of [start, end]) and
        ``impacts`` (list of {time_s, force_n}).
        """
        sl, start, end = self.window_slice(window)
        p = self.force_n[sl]
        mean = float(p.mean())
        k = int(np.argmax(self.force_n))
        bays = (end - start) / self.bay_period_s
        if self.speed_history_m_s is not None:  # bays passed
            x = np.concatenate(([self.start_m], self.position_m))
            bays = float(np.interp([start, end], np.concatenate(([0.0], self.time_s)), x)
                         @ [-1.0, 1.0]) / self.bay_m  # fmt: skip
        return {
            "force_min_n": float(p.min()),
            "force_max_n": float(p.max()),
            "force_mean_n": mean,
            "force_rms_dynamic_n": float(np.sqrt(np.mean((p - mean) ** 2))),
            "rail_displacement_mean_m": float(self.rail_displacement_m[sl].mean()),
            "rail_displacement_max_m": float(self.rail_displacement_m[sl].max()),
            "wheel_displacement_mean_m": float(self.wheel_displacement_m[sl].mean()),
            "peak_force_n": float(self.force_n[k]),
            "peak_time_s": float(self.time_s[k]),
            "window_s": [float(start), float(end)],
            "bays": round(bays) if abs(bays - round(bays)) < 1e-6 else float(bays),
            "contact_loss_s": self.contact_loss(),
            "impacts": self.impacts(),
        }

    # -- files ---------------------------------------------------------------------------
    def columns(self) -> dict[str, Real]:
        """Return the histories by column name (the sleeper column only if it was computed)."""
        cols = {name: getattr(self, name) for name in ARRAYS}
        if not self.sleeper:
            del cols["sleeper_displacement_m"]
        if self.speed_history_m_s is not None:
            cols["speed_m_s"] = self.speed_history_m_s
        return cols

    def save_csv(self, path: str | Path, extra: dict[str, Real] | None = None) -> None:
        """Write the histories as CSV, one row per step; the header names carry the units.

        Floats are written with 17 significant digits (they read back exactly).
        ``extra``: more columns of one value per step (the support defects' sleepers).
        """
        cols = {**self.columns(), **(extra or {})}
        data = np.column_stack(list(cols.values()))
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh, lineterminator="\n")
            writer.writerow(list(cols))
            for row in data:
                writer.writerow([repr(float(v)) for v in row])

    def save_npz(self, path: str | Path, extra: dict[str, Real] | None = None) -> None:
        """Write the histories and the settings (``metadata_json``) to .npz, no pickle.

        ``extra``: more arrays by name (the support defects' sleepers; not read back).
        """
        meta = {"format": FORMAT_NAME, "version": FORMAT_VERSION, "wheelrail_ros": __version__}
        meta.update(self.metadata())
        arrays = {name: getattr(self, name) for name in ARRAYS}
        arrays["iterations"] = self.iterations
        if self.speed_history_m_s is not None:
            arrays["speed_history_m_s"] = self.speed_history_m_s
        arrays.update(extra or {})
        with open(path, "wb") as fh:
            np.savez(fh, metadata_json=np.array(json.dumps(meta, sort_keys=True)), **arrays)

    @classmethod
    def load_npz(cls, path: str | Path) -> SimulationResult:
        """Read a file written by :meth:`save_npz`."""
        with np.load(path, allow_pickle=False) as npz:
            if "metadata_json" not in npz.files:
                raise ValueError(f"{path}: not a wheelrail_ros simulation file")
            meta = json.loads(str(npz["metadata_json"]))
            arrays = {name: np.array(npz[name]) for name in (*ARRAYS, "iterations")}
            if "speed_history_m_s" in npz.files:
                arrays["speed_history_m_s"] = np.array(npz["speed_history_m_s"])
        if meta.get("format") != FORMAT_NAME or meta.get("version") != FORMAT_VERSION:
            raise ValueError(f"{path}: not a wheelrail_ros simulation file of version 1")
        settings = {name: meta[name] for name in _SETTINGS}
        return cls(**arrays, **settings, green=GreenMatrixSettings(**meta["green"]))


def describe(excitation: Excitation) -> str:
    """Return a short description of an excitation (a profile by its file, not its samples)."""
    if isinstance(excitation, Profile):
        return f"Profile(source={excitation.source!r}, samples={len(excitation.x)})"
    if isinstance(excitation, Sum):
        return " + ".join(describe(part) for part in excitation.parts)
    return repr(excitation)


def _per_step(name: str, value: Any, n: int, times: Real, positions: Real) -> Real | None:
    """Return a per-step input from None, a scalar, an array of n values or a callable of (t, x)."""
    if value is None:
        return None
    if callable(value):
        value = value(times, positions)
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    arr = arr.ravel()
    if arr.size != n:
        raise ValueError(f"{name} has {arr.size} values for {n} steps")
    return arr


def steps_for_duration(duration: object, dt: float) -> tuple[float, int]:
    """Return ``(duration, n_steps)`` for ``duration`` s in steps of ``dt``; refuse a bad one."""
    try:
        duration = float(duration)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"duration must be a number of seconds, got {duration!r}") from None
    if not math.isfinite(duration) or duration <= 0.0:
        raise ValueError(f"duration must be finite and > 0 s, got {duration!r}")
    n_steps = round(duration / dt)
    if n_steps < 1:
        raise ValueError(f"duration {duration:g} s is shorter than one time step dt = {dt:g} s")
    return duration, n_steps


def simulate(
    green: GreenMatrix,
    wheel: Wheel,
    contact: Contact,
    duration: float,
    excitation: Excitation | Sequence[Excitation] | None = None,
    *,
    start: float = 0.0,
    initial: str = "preloaded",
    coupling: str = "wheel",
    contact_law: str = "hertz",
    sleeper: bool = False,
    static_load: Any = None,
    wheel_displacement: Any = None,
    progress: Progress | None = None,
) -> SimulationResult:
    """Run the wheel/rail interaction for ``duration`` seconds.

    Parameters
    ----------
    green : GreenMatrix
        Track Green matrix (fixes V, dt and the memory T).
    wheel, contact : Wheel, Contact
        Wheel mass and static load P0; Hertz constant (and linear k_H).
    duration : float
        Simulated time, s; ``round(duration / dt)`` steps (at least one).
    excitation : Excitation or sequence of them, optional
        Rail-surface irregularity z_r(x), positive for a dip (default smooth).
        Evaluated at every contact position before any step, so a bad one
        (a position outside a profile, a non-finite value) fails first.
    start : float
        Contact position at t = 0, m, a multiple of V dt (0: above a sleeper).
    initial : {"preloaded", "rest"}
        ``"preloaded"`` (the default here): rolling for T under P0 already;
        ``"rest"``: the paper's start, geometric contact with P = 0 at t = 0.
    coupling, contact_law, sleeper
        As :class:`~wheelrail_ros.model.stepper.Stepper`.
    static_load : float, array or callable(t, x), optional
        P0 per step, N (coupling ``"wheel"``; default the wheel's).
    wheel_displacement : array or callable(t, x), optional
        z_w per step, m (required for coupling ``"displacement"``).
    progress : callable, optional
        Called as ``progress("simulate", fraction)`` as the steps go on.

    Returns
    -------
    SimulationResult
    """
    s = green.settings
    duration, n_steps = steps_for_duration(duration, s.dt)
    if n_steps > MAX_STEPS:
        raise ValueError(
            f"duration {duration:g} s is {n_steps} steps of {s.dt:g} s, more than {MAX_STEPS}"
        )
    stepper = Stepper(
        green, wheel, contact, coupling=coupling, contact_law=contact_law, start=start,
        initial=initial, sleeper=sleeper,
    )  # fmt: skip
    if isinstance(excitation, Excitation) or excitation is None:
        exc = excitation if excitation is not None else combine(())
    else:
        exc = combine(list(excitation))
    # A random roughness keeps only what dt and the Green functions' band limit resolve.
    exc = band_limit(exc, s.speed / min(s.fmax_hz, 0.5 / s.dt))
    times = (1 + np.arange(n_steps)) * s.dt
    positions = stepper.positions(n_steps)
    far = float(max(abs(positions[0]), abs(positions[-1])))
    if far > MAX_POSITION_M:
        raise ValueError(
            f"the contact reaches x = {far:.6g} m, beyond +-{MAX_POSITION_M:g} m, where the "
            "phase within a sleeper bay is lost to rounding (start nearer x = 0)"
        )
    for message in resolution_warnings(exc, s.speed, s.dt, s.fmax_hz):
        _log.warning(message)
    roughness = np.asarray(exc(positions), dtype=float).reshape(n_steps)
    bad = ~np.isfinite(roughness)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(f"the excitation is not finite at x = {positions[k]:.6g} m")
    if initial == "preloaded":
        # The preloaded wheel sits on the rail surface at t = 0: z_w includes z_r(start).
        try:
            z_start = float(np.asarray(exc(np.array([float(start)])), dtype=float)[0])
        except ExcitationError:  # e.g. a profile that begins one step after the start
            z_start = float(roughness[0])
        if not math.isfinite(z_start):
            raise ValueError(f"the excitation is not finite at the start x = {start:.6g} m")
        stepper.reset("preloaded", roughness=z_start)
    p0 = _per_step("static_load", static_load, n_steps, times, positions)
    zw = _per_step("wheel_displacement", wheel_displacement, n_steps, times, positions)
    if coupling == "displacement" and zw is None:
        raise ValueError("coupling 'displacement' needs wheel_displacement")

    report = progress or (lambda stage, fraction: None)
    chunk = max(4000, -(-n_steps // 100))  # ~100 progress reports, few per-call overheads
    parts: dict[str, list[Real]] = {}
    watch = Watch(green, wheel, stepper, roughness, p0)
    report("simulate", 0.0)
    for lo in range(0, n_steps, chunk):
        hi = min(n_steps, lo + chunk)
        out = stepper.advance(
            roughness=roughness[lo:hi],
            static_load=None if p0 is None else p0[lo:hi],
            wheel_displacement=None if zw is None else zw[lo:hi],
        )
        bad = watch.check(out)
        for key, value in out.items():
            parts.setdefault(key, []).append(value if bad is None else value[: bad[0]])
        if bad is not None:
            partial = {key: np.concatenate(values) for key, values in parts.items()}
            result = _result(partial, green, wheel, contact, stepper, exc, start, initial,
                             coupling, contact_law, sleeper)  # fmt: skip
            raise DivergenceError(float(out["time"][bad[0]]), bad[1], result)
        report("simulate", hi / n_steps)
    out = {key: np.concatenate(values) for key, values in parts.items()}
    return _result(out, green, wheel, contact, stepper, exc, start, initial, coupling,
                   contact_law, sleeper)  # fmt: skip


def _result(out: dict[str, Real], green: GreenMatrix, wheel: Wheel, contact: Contact,
            stepper: Stepper, exc: Excitation, start: float, initial: str, coupling: str,
            contact_law: str, sleeper: bool) -> SimulationResult:  # fmt: skip
    s = green.settings
    return SimulationResult(
        time_s=out["time"],
        position_m=out["position"],
        roughness_m=out["roughness"],
        force_n=out["force"],
        wheel_displacement_m=out["wheel_displacement"],
        rail_displacement_m=out["rail_displacement"],
        sleeper_displacement_m=out["sleeper_displacement"],
        iterations=out["iterations"],
        speed_m_s=s.speed,
        dt_s=s.dt,
        memory_s=s.memory,
        bay_m=green.track.sleeper.spacing,
        start_m=float(start),
        initial=initial,
        coupling=coupling,
        contact_law=contact_law,
        sleeper=bool(sleeper),
        wheel_mass_kg=wheel.mass,
        static_load_n=wheel.static_load,
        hertz_constant=contact.hertz_constant,
        linear_stiffness_n_per_m=stepper.linear_stiffness if contact_law == "linear" else None,
        excitation=describe(exc),
        track_sha256=parameter_hash(green.track),
        green=s,
    )
