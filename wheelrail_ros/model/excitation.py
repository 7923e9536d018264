"""Vertical irregularities of the rail surface, evaluated at track position x.

Every excitation is a callable ``z_r(x)`` (m) of the position along the track
(m, sleepers at multiples of the bay d, x = 0 above a sleeper). ``z_r`` is
positive for a dip of the rail surface (docs/model.md, section 3), so a dip unloads the
contact: ``z_delta = z_w - w - z_r``. Excitations add with ``+``.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

Real = npt.NDArray[np.float64]


class ExcitationError(ValueError):
    """An irregularity that is ill-defined or evaluated where it is not defined."""


def _finite(name: str, value: float, positive: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value) or (positive and value <= 0.0):
        rule = "finite and > 0" if positive else "finite"
        raise ExcitationError(f"{name} must be {rule}, got {value!r}")
    return value


class Excitation:
    """Base class: a rail-surface irregularity ``z_r(x)``, m, positive for a dip."""

    def __call__(self, x: npt.ArrayLike) -> Real:
        """Return ``z_r`` at the track positions ``x`` (m)."""
        raise NotImplementedError

    def __add__(self, other: Excitation) -> Excitation:
        """Superpose two irregularities."""
        return Sum((self, other))


@dataclasses.dataclass(frozen=True)
class Smooth(Excitation):
    """A perfectly smooth rail: ``z_r = 0`` (the steady-state interaction, 5.2.1)."""

    def __call__(self, x: npt.ArrayLike) -> Real:
        """Return zeros shaped like ``x``."""
        return np.zeros(np.shape(x))


@dataclasses.dataclass(frozen=True)
class Sine(Excitation):
    """A sinusoidal corrugation ``A sin(2 pi x / L + phase)`` (section 5.2.2).

    The phase is relative to the sleepers (x = 0 above a sleeper): it moves the
    force extremes a lot and the RMS little (docs/model.md, section 3), so it is explicit.
    """

    wavelength: float
    amplitude: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "wavelength", _finite("wavelength", self.wavelength, True))
        object.__setattr__(self, "amplitude", _finite("amplitude", self.amplitude))
        object.__setattr__(self, "phase", _finite("phase", self.phase))

    def __call__(self, x: npt.ArrayLike) -> Real:
        """Return the corrugation depth at ``x``."""
        x = np.asarray(x, dtype=float)
        return self.amplitude * np.sin(2.0 * np.pi * x / self.wavelength + self.phase)


@dataclasses.dataclass(frozen=True)
class Indentation(Excitation):
    """A rail-head indentation standing for a wheel flat, section 5.2.3.

    ``z_r = (e/2)(1 - cos(2 pi (x - x_0)/l))`` for ``x_0 <= x <= x_0 + l``,
    with ``x_0 = centre - l/2``, and 0 elsewhere (ref. [24] of the paper).
    With a ``circumference`` C (a flat on a wheel of that rolling circumference,
    m) the shape repeats at ``centre + k C`` for every integer k.
    """

    depth: float
    length: float
    centre: float
    circumference: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth", _finite("depth", self.depth))
        if self.depth < 0.0:
            raise ExcitationError(f"depth must be >= 0 m, got {self.depth!r}")
        object.__setattr__(self, "length", _finite("length", self.length, True))
        object.__setattr__(self, "centre", _finite("centre", self.centre))
        if self.circumference is not None:
            c = _finite("circumference", self.circumference, True)
            if not c > self.length:
                raise ExcitationError(
                    f"circumference ({c!r} m) must be longer than the flat ({self.length!r} m)"
                )
            object.__setattr__(self, "circumference", c)

    def __call__(self, x: npt.ArrayLike) -> Real:
        """Return the indentation depth at ``x``."""
        x = np.asarray(x, dtype=float)
        s = x - (self.centre - 0.5 * self.length)
        if self.circumference is not None:
            s = np.mod(s, self.circumference)
        inside = (s >= 0.0) & (s <= self.length)
        return np.where(
            inside, 0.5 * self.depth * (1.0 - np.cos(2.0 * np.pi * s / self.length)), 0.0
        )


@dataclasses.dataclass(frozen=True)
class Profile(Excitation):
    """A measured irregularity: samples ``(x, z_r)`` joined by linear interpolation.

    Outside ``[x[0], x[-1]]`` the profile is undefined and evaluating it there
    raises, unless ``outside`` is ``"zero"``.
    """

    x: tuple[float, ...]
    z: tuple[float, ...]
    outside: str = "error"
    source: str = "profile"

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        z = np.asarray(self.z, dtype=float)
        where = self.source
        if x.ndim != 1 or x.shape != z.shape or x.size < 2:
            raise ExcitationError(f"{where}: needs at least two (x, z_r) samples")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
            raise ExcitationError(f"{where}: samples must be finite numbers")
        if np.any(np.diff(x) <= 0.0):
            raise ExcitationError(f"{where}: x must increase strictly")
        if self.outside not in ("error", "zero"):
            raise ExcitationError(f"{where}: outside must be 'error' or 'zero'")
        object.__setattr__(self, "x", tuple(x.tolist()))
        object.__setattr__(self, "z", tuple(z.tolist()))
        # the arrays once: np.interp on the tuples converts them at every call (28 ms for
        # 236k samples, per step of a run)
        for name, values in (("_x", self.x), ("_z", self.z)):
            array = np.array(values, dtype=float)  # a copy, read-only
            array.flags.writeable = False
            object.__setattr__(self, name, array)

    @classmethod
    def from_csv(
        cls, path: str | Path, outside: str = "error", columns: tuple[str, str] | None = None
    ) -> Profile:
        """Read ``x, z_r`` columns (m) from a CSV file; a non-numeric first row is a header.

        A file of two columns is read as they stand. With more, ``columns``
        must name the two to use (header names, or 0-based indices), so that
        no column is used or ignored silently.
        """
        path = Path(path)
        try:
            with path.open(newline="", encoding="utf-8") as fh:
                rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
        except OSError as exc:
            raise ExcitationError(f"{path}: cannot read profile: {exc.strerror}") from None
        except (UnicodeDecodeError, csv.Error) as exc:
            raise ExcitationError(f"{path}: not a text CSV profile ({exc})") from None
        header: list[str] | None = None
        if rows:
            try:
                float(rows[0][0])
            except ValueError:
                header, rows = [h.strip() for h in rows[0]], rows[1:]
        width = max((len(r) for r in rows), default=0)
        if columns is None:
            if width > 2:
                named = f" ({', '.join(header)})" if header else ""
                raise ExcitationError(
                    f"{path}: {width} columns{named}; name the two to use, x and z_r: "
                    f"profile:{path},columns=X,Z (header names or 0-based indices)"
                )
            ix, iz = 0, 1
        else:
            ix, iz = (cls._column(path, header, c) for c in columns)
        try:
            data = [(float(r[ix]), float(r[iz])) for r in rows]
        except (ValueError, IndexError):
            raise ExcitationError(
                f"{path}: every row must hold numbers in columns {ix} (x) and {iz} (z_r), m"
            ) from None
        if not data:
            raise ExcitationError(f"{path}: no samples")
        xs, zs = zip(*data, strict=True)
        return cls(xs, zs, outside=outside, source=str(path))

    @staticmethod
    def _column(path: Path, header: list[str] | None, name: str) -> int:
        if header is not None and name in header:
            return header.index(name)
        if name.isdigit():
            return int(name)
        raise ExcitationError(
            f"{path}: no column {name!r}"
            + (f" (the header has {', '.join(header)})" if header else " (no header)")
        )

    def __call__(self, x: npt.ArrayLike) -> Real:
        """Return the interpolated profile at ``x``."""
        x = np.asarray(x, dtype=float)
        lo, hi = self.x[0], self.x[-1]
        if self.outside == "error" and np.any((x < lo) | (x > hi)):
            bad = x[(x < lo) | (x > hi)].ravel()[0]
            raise ExcitationError(
                f"{self.source}: position {bad:.6g} m is outside the profile [{lo:.6g}, {hi:.6g}] m"
            )
        return np.interp(x, self._x, self._z, left=0.0, right=0.0)


@dataclasses.dataclass(frozen=True)
class Sum(Excitation):
    """The superposition of several irregularities."""

    parts: tuple[Excitation, ...]

    def __call__(self, x: npt.ArrayLike) -> Real:
        """Return the sum of the parts at ``x``."""
        total = np.zeros(np.shape(x))
        for part in self.parts:
            total = total + part(x)
        return total


def parse(spec: str) -> Excitation:
    """Build an excitation from a command-line spec.

    ``smooth``; ``sine:wavelength=L,amplitude=A[,phase=RAD]``;
    ``flat:depth=E,length=L,centre=X[,circumference=C]`` (C: repeat every C m of
    rolling, a wheel flat); ``profile:FILE.csv`` (all in m, rad);
    ``random:spectrum=FILE.csv|NAME,seed=K[,scale=S]``
    (:class:`~wheelrail_ros.model.roughness.RandomRoughness`).
    """
    kind, _, rest = spec.partition(":")
    kind = kind.strip().lower()
    if kind == "smooth" and not rest:
        return Smooth()
    if kind == "profile":
        if not rest:
            raise ExcitationError("profile needs a file: profile:FILE.csv")
        path, sep, names = rest.rpartition(",columns=")
        if sep:
            cols = [c.strip() for c in names.split(",")]
            if len(cols) != 2 or not all(cols):
                raise ExcitationError(
                    f"profile: columns= names two columns (x, z_r), got {names!r}"
                )
            return Profile.from_csv(path, columns=(cols[0], cols[1]))
        return Profile.from_csv(rest)
    if kind == "random":
        from .roughness import RandomRoughness  # its module imports this one

        return RandomRoughness.from_spec(rest)
    fields = {
        "sine": (Sine, ("wavelength", "amplitude"), ("phase",)),
        "flat": (Indentation, ("depth", "length", "centre"), ("circumference",)),
    }
    if kind not in fields:
        raise ExcitationError(
            f"unknown excitation {spec!r}; use smooth, sine:wavelength=L,amplitude=A[,phase=RAD], "
            "flat:depth=E,length=L,centre=X[,circumference=C], profile:FILE.csv or "
            "random:spectrum=FILE.csv|NAME,seed=K[,scale=S]"
        )
    cls, required, optional = fields[kind]
    values: dict[str, float] = {}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        key, eq, val = item.partition("=")
        key = key.strip()
        if not eq or key not in required + optional:
            raise ExcitationError(
                f"{kind}: bad field {item!r}; expected {', '.join(required + optional)}"
            )
        if key in values:
            raise ExcitationError(f"{kind}: duplicate field {key!r} in {spec!r}")
        try:
            values[key] = float(val)
        except ValueError:
            raise ExcitationError(f"{kind}: {key} must be a number, got {val!r}") from None
    missing = [k for k in required if k not in values]
    if missing:
        raise ExcitationError(f"{kind}: missing {', '.join(missing)}")
    return cls(**values)


def combine(parts: Sequence[Excitation]) -> Excitation:
    """Return one excitation for several (``Smooth`` for none)."""
    parts = tuple(parts)
    if not parts:
        return Smooth()
    return parts[0] if len(parts) == 1 else Sum(parts)


#: Fewer time steps than this per wavelength (or per flat length) cannot resolve it.
MIN_STEPS_PER_WAVELENGTH = 4.0


def resolution_warnings(
    excitation: Excitation, speed: float, dt: float, band_limit_hz: float
) -> list[str]:
    """Say which parts of ``excitation`` a run at ``speed`` and ``dt`` cannot resolve.

    A sine of wavelength L passes at ``V / L`` Hz and gets ``L / (V dt)`` steps
    per wavelength; a flat of length l excites up to about ``V / l`` Hz and
    spans ``l / (V dt)`` steps. Fewer than :data:`MIN_STEPS_PER_WAVELENGTH`
    steps, or a frequency above the Green matrix's band limit, give a warning:
    such an input is under-sampled or filtered out, not simulated.
    """
    parts = excitation.parts if isinstance(excitation, Sum) else (excitation,)
    out = []
    step = speed * dt
    for part in parts:
        if isinstance(part, Sine):
            what, length = f"sine wavelength {part.wavelength:g} m", part.wavelength
        elif isinstance(part, Indentation) and part.depth > 0.0:
            what, length = f"flat length {part.length:g} m", part.length
        else:
            continue
        steps, f = length / step, speed / length
        if steps < MIN_STEPS_PER_WAVELENGTH:
            out.append(
                f"{what} spans {steps:.3g} time steps at V = {speed:g} m/s, dt = {dt:g} s "
                f"(fewer than {MIN_STEPS_PER_WAVELENGTH:g}): the time step cannot resolve it"
            )
        elif f > band_limit_hz:
            out.append(
                f"{what} passes at {f:.4g} Hz at V = {speed:g} m/s, above the band limit "
                f"{band_limit_hz:g} Hz of the Green matrix: the track's response to it is "
                "filtered out"
            )
    return out
