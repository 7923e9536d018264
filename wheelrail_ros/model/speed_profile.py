"""A speed that changes: the contact trajectory of a run and its statistics window by time.

:class:`SpeedProfile` is the wheel speed as a function of time: a constant
acceleration from ``V0`` (:meth:`SpeedProfile.constant_acceleration`) or a table
read from a CSV file with the columns ``time_s, speed_m_s``
(:meth:`SpeedProfile.read_csv`), linear between its rows. It gives the contact
positions at the steps (the exact integral of the piecewise-linear speed), and
refuses a speed that reaches 0 or goes negative, with the time it does.

Statistics window at varying speed (:func:`bay_window`): skip the start transient
(a time, as at constant speed), then take the largest whole number of sleeper bays
*passed* that ends at the end of the run: the window starts at the time when the
contact point was that many bays behind its last position. At constant speed this
is exactly the window of :meth:`~.simulation.SimulationResult.window_slice`.
"""

from __future__ import annotations

import csv
import dataclasses
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

Real = npt.NDArray[np.float64]
_log = logging.getLogger("wheelrail_ros.simulation")


class SpeedProfileError(ValueError):
    """A speed profile that cannot be used (the message names the file and the problem)."""


@dataclasses.dataclass(frozen=True, eq=False)
class SpeedProfile:
    """Wheel speed ``v(t)``, linear between the rows ``(time_s[k], speed_m_s[k])``, m/s.

    Attributes
    ----------
    time_s : ndarray
        Strictly increasing times, s; the first at or before 0.
    speed_m_s : ndarray
        The speeds at those times, m/s, all > 0.
    source : str
        Where it came from (a file, or "constant acceleration").
    """

    time_s: Real
    speed_m_s: Real
    source: str = "table"

    def __post_init__(self) -> None:
        t = np.asarray(self.time_s, dtype=float).ravel()
        v = np.asarray(self.speed_m_s, dtype=float).ravel()
        where = self.source
        if t.size != v.size or t.size < 2:
            raise SpeedProfileError(f"{where}: needs at least 2 rows of (time_s, speed_m_s)")
        for name, arr in (("time_s", t), ("speed_m_s", v)):
            bad = ~np.isfinite(arr)
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                raise SpeedProfileError(f"{where}: {name} is not finite in row {k + 1}")
        step = np.diff(t)
        if np.any(step <= 0.0):
            k = int(np.flatnonzero(step <= 0.0)[0])
            raise SpeedProfileError(
                f"{where}: time_s must increase strictly; row {k + 2} ({t[k + 1]:g} s) "
                f"follows {t[k]:g} s"
            )
        if np.any(v <= 0.0):
            k = int(np.flatnonzero(v <= 0.0)[0])
            raise SpeedProfileError(
                f"{where}: speed_m_s must be > 0 (the wheel rolls forward); row {k + 1} has "
                f"{v[k]:g} m/s at {t[k]:g} s"
            )
        if t[0] > 0.0:
            raise SpeedProfileError(f"{where}: starts at {t[0]:g} s; it must cover t = 0")
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "speed_m_s", v)

    @classmethod
    def constant_acceleration(
        cls, speed: float, acceleration: float, duration: float
    ) -> SpeedProfile:
        """``v = V0 + a t`` over ``[0, duration]``; refuse a speed that reaches 0 by then."""
        for name, value in (("speed", speed), ("acceleration", acceleration)):
            if not math.isfinite(value):
                raise SpeedProfileError(f"{name} must be finite, got {value!r}")
        if speed <= 0.0:
            raise SpeedProfileError(f"the initial speed must be > 0 m/s, got {speed:g}")
        end = speed + acceleration * duration
        if end <= 0.0:
            stop = -speed / acceleration
            raise SpeedProfileError(
                f"at {acceleration:g} m/s^2 from {speed:g} m/s the wheel stops at t = "
                f"{stop:.6g} s, within the duration {duration:g} s (shorten --duration below "
                f"{stop:.6g} s or brake less)"
            )
        return cls(np.array([0.0, duration]), np.array([speed, end]), "constant acceleration")

    @classmethod
    def read_csv(cls, path: str | Path) -> SpeedProfile:
        """Read ``time_s, speed_m_s`` columns (a header row naming them; others are refused)."""
        path = Path(path)
        where = f"speed profile {path}"
        try:
            with open(path, newline="", encoding="utf-8-sig") as fh:
                rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
        except UnicodeDecodeError:
            raise SpeedProfileError(f"{where}: not a text CSV file") from None
        except OSError as exc:
            raise SpeedProfileError(f"{where}: cannot be read ({exc.strerror})") from None
        if not rows:
            raise SpeedProfileError(f"{where}: empty")
        header = [c.strip() for c in rows[0]]
        missing = [c for c in ("time_s", "speed_m_s") if c not in header]
        if missing:
            raise SpeedProfileError(
                f"{where}: missing column {', '.join(missing)} (the header row must name "
                f"time_s and speed_m_s; found {', '.join(header) or 'nothing'})"
            )
        extra = [c for c in header if c not in ("time_s", "speed_m_s")]
        if extra:
            raise SpeedProfileError(f"{where}: unknown column {', '.join(extra)}")
        it, iv = header.index("time_s"), header.index("speed_m_s")
        t, v = [], []
        for k, row in enumerate(rows[1:], start=2):
            if len(row) != len(header):
                raise SpeedProfileError(
                    f"{where}: line {k} has {len(row)} fields, the header {len(header)}"
                )
            try:
                t.append(float(row[it]))
                v.append(float(row[iv]))
            except ValueError:
                raise SpeedProfileError(f"{where}: line {k} is not two numbers: {row}") from None
        return cls(np.array(t), np.array(v), where)

    # -- evaluation ---------------------------------------------------------------------
    def check_duration(self, duration: float) -> None:
        """Refuse a profile that ends before ``duration`` s."""
        if self.time_s[-1] < duration * (1.0 - 1e-12):
            raise SpeedProfileError(
                f"{self.source}: ends at {self.time_s[-1]:g} s, before the end of the run "
                f"({duration:g} s)"
            )

    def speed(self, t: npt.ArrayLike) -> Real:
        """``v(t)``, m/s (linear between the rows)."""
        return np.interp(np.asarray(t, dtype=float), self.time_s, self.speed_m_s)

    def distance(self, t: npt.ArrayLike) -> Real:
        """``int_0^t v dt``, m: exact for the piecewise-linear speed."""
        t = np.asarray(t, dtype=float)
        tk, vk = self.time_s, self.speed_m_s
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (vk[1:] + vk[:-1]) * np.diff(tk))))

        def at(time: Real) -> Real:
            k = np.clip(np.searchsorted(tk, time, side="right") - 1, 0, tk.size - 2)
            tau = time - tk[k]
            slope = (vk[k + 1] - vk[k]) / (tk[k + 1] - tk[k])
            return cum[k] + vk[k] * tau + 0.5 * slope * tau * tau

        return at(t) - at(np.zeros(1))[0]

    def range(self, duration: float) -> tuple[float, float]:
        """Lowest and highest speed over ``[0, duration]``, m/s."""
        inside = self.time_s[(self.time_s > 0.0) & (self.time_s < duration)]
        v = self.speed(np.concatenate(([0.0, duration], inside)))
        return float(v.min()), float(v.max())


def bay_window(
    time_s: Real, position_m: Real, start_m: float, bay: float, skip: float
) -> tuple[int, float, int]:
    """Return the automatic statistics window of a run at varying speed (module docstring).

    Returns ``(first, start_time, bays)``: the index of the first sample in the
    window, the window's start time (s, when the contact point was ``bays`` bays
    behind its last position) and that number of bays; ``bays = 0`` if even one
    bay does not fit after ``skip``.
    """
    n = time_s.size
    dt = time_s[0] if n else 0.0
    x = np.concatenate(([start_m], position_m))  # x at t = 0, dt, ...
    t = np.concatenate(([0.0], time_s))
    after = min(n, round(skip / dt)) if n else 0
    bays = math.floor((x[-1] - x[after]) / bay + 1e-9) if n else 0
    if bays < 1:
        return n, float(t[-1]), 0
    target = x[-1] - bays * bay
    k = int(np.searchsorted(x, target - 1e-9 * bay, side="left"))  # x[k] >= target
    if k == 0 or x[k] - target <= 1e-9 * bay:  # a sample (or t = 0) is the start
        return k, float(t[k]), bays
    when = t[k - 1] + (target - x[k - 1]) / (x[k] - x[k - 1]) * (t[k] - t[k - 1])
    return k - 1, float(when), bays


def varying_window(result: Any) -> tuple[slice, float, float]:
    """Return the automatic window of a :class:`~.simulation.SimulationResult`, varying speed.

    :func:`bay_window` after the start transient; a run too short for one bay
    after it shrinks the window to the whole bays of the run (or all of it), with
    a warning, as at constant speed.
    """
    n, end = result.n_steps, result.duration_s
    args = (result.time_s, result.position_m, result.start_m, result.bay_m)
    first, when, bays = bay_window(*args, result.transient_s)
    if bays >= 1:
        return slice(first, n), when, end
    if n < 2:
        raise ValueError(
            f"the run ({end:.6g} s) is too short for statistics; use a longer duration "
            "(--duration) or give the window (--window START:END)"
        )
    first, when, bays = bay_window(*args, 0.0)
    if bays < 1:
        first, when = 0, 0.0
    _log.warning(
        "the run (%.6g s) is shorter than the %.6g s start transient (%s start) plus one "
        "sleeper bay: the statistics window shrinks to %.6g .. %.6g s and includes part of "
        "the transient", end, result.transient_s, result.initial, when, end,
    )  # fmt: skip
    return slice(first, n), when, end
