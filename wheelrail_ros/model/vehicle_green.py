"""Cross Green matrices of N wheels on the periodic track, and their checked file.

Wheel i rolls ``a_i`` behind the leading wheel. With the leading contact point at
bay position ``x_r = r V dt`` (the single-wheel matrix's rows), the matrix of the
pair (receiver i, source j) is::

    G_ij[r, m] = g_w(x_r - a_i, x_r - a_j - V m dt, m dt)        m/(N s)

the rail deflection under wheel i per unit impulse that wheel j gave the rail
``m dt`` earlier (eq. (31) with the load at another wheel; ``G_ii`` is the
single-wheel matrix of eq. (40) at wheel i's position). Write
``a_i = k_i V dt + e_i`` with ``0 <= e_i < V dt``: then
``G_ij[r] = M[(r - k_i) mod N_g]`` for the matrix ``M`` evaluated at the positions
``x_r - e_i`` with the source ``Delta = a_j - a_i`` further behind, so a matrix
depends only on ``(e_i, Delta)`` and pairs with the same key share it. An offset
that is not a whole multiple of V dt (``e_i > 0``) is handled exactly: its
matrices are evaluated at the shifted positions from the speed-independent
Green-function table, no interpolation in time; the key ``(0, 0)`` is the
single-wheel matrix itself.

Truncation. A pair whose source stays farther than ``reach_m`` from the
receiver over the whole memory (``|Delta + V t| > reach`` for all ``0 <= t <= T``)
is dropped (its matrix is zero); within a matrix, the table itself is zero
beyond its reach. The largest dropped magnitude, ``dropped_max_abs`` (the
largest |g| at the reach, over the lags), is stored in the file and printed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import cache, matrix_file
from .green_matrix import (
    FILE_SUFFIX,
    GreenMatrix,
    GreenMatrixFileError,
    GreenMatrixSettings,
    _metadata,
    check_wanted,
    checked_parameters,
    read_matrix_file,
    settings_hash,
)
from .parameters import ParameterError, Track, parameter_hash

Real = npt.NDArray[np.float64]
Progress = Callable[[str, float], None]
V1_FORMAT_NAME = "wheelrail_ros/vehicle-green"
"""The separate vehicle file of the previous release (version 1), still read."""
DEFAULT_REACH_M = 12.0
"""Default distance beyond which a whole pair of wheels is uncoupled, m (20 bays)."""

def check_offsets(offsets: Sequence[float]) -> tuple[float, ...]:
    """Return the wheel offsets as floats; refuse non-finite, negative, duplicate or no 0."""
    try:
        out = tuple(float(a) for a in offsets)
    except (TypeError, ValueError):
        raise ParameterError(f"wheel offsets must be numbers in m, got {offsets!r}") from None
    if not out:
        raise ParameterError("give at least one wheel offset (0 for the leading wheel)")
    for a in out:
        if not math.isfinite(a) or a < 0.0:
            raise ParameterError(f"wheel offsets must be finite and >= 0 m, got {a!r}")
    if min(out) != 0.0:
        raise ParameterError(
            f"one wheel offset must be 0 (the leading wheel; offsets are behind it), got {out}"
        )
    if len(set(out)) != len(out):
        raise ParameterError(f"two wheels at the same offset: {out}")
    return out


def wheel_layout(offsets: Sequence[float], step: float) -> tuple[list[int], list[float]]:
    """Split every offset into whole steps and a remainder: ``a_i = k_i step + e_i``."""
    ks, es = [], []
    for a in offsets:
        k = math.floor(a / step + 1e-9)
        e = a - k * step
        if abs(e) <= 1e-9 * step:
            e = 0.0
        ks.append(int(k))
        es.append(float(max(e, 0.0)))
    return ks, es


def closest_distance(delta: float, speed: float, memory: float) -> float:
    """Smallest distance between a receiver and its source ``delta + V t`` behind, 0 <= t <= T."""
    if delta >= 0.0:
        return delta
    return max(0.0, -delta - speed * memory)


def _key(e: float, delta: float) -> tuple[float, float]:
    return (round(e, 12) + 0.0, round(delta, 9) + 0.0)


@dataclasses.dataclass(frozen=True, eq=False)
class VehicleGreen:
    """The rail Green matrices of N wheels at fixed offsets (module docstring).

    Attributes
    ----------
    track : Track
        The track parameters.
    settings : GreenMatrixSettings
        Speed, dt, memory and numerical settings (the single wheel's).
    offsets : tuple of float
        ``a_i``, m behind the leading wheel, in the order given.
    matrices : tuple of ndarray, shape (N_g, N_t) each
        The distinct matrices, m/(N s).
    keys : tuple of (e, Delta)
        What each matrix is: positions ``x_r - e``, source ``Delta`` further behind.
    pair_index : ndarray of int, shape (N, N)
        Matrix of the pair (receiver i, source j); -1 if dropped.
    pair_shift : ndarray of int, shape (N, N)
        Row shift ``-k_i`` of the pair.
    reach_m : float
        Pairs farther apart than this over the whole memory are dropped, m.
    dropped_max_abs : float
        Largest |g| dropped by the truncation, m/(N s) (0 if nothing was).
    sleeper : ndarray, shape (N_g, N_t), or None
        The single wheel's sleeper matrix (in every file since format v2; None
        when read from a v1 vehicle file).
    """

    track: Track
    settings: GreenMatrixSettings
    offsets: tuple[float, ...]
    matrices: tuple[Real, ...]
    keys: tuple[tuple[float, float], ...]
    pair_index: npt.NDArray[np.int64]
    pair_shift: npt.NDArray[np.int64]
    reach_m: float
    dropped_max_abs: float
    sleeper: Real | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(N_g, N_t)`` of every matrix."""
        return self.settings.shape(self.track.sleeper.spacing)

    @property
    def nbytes(self) -> int:
        """Memory of the matrices, bytes."""
        return sum(m.nbytes for m in self.matrices)

    def metadata(self) -> dict[str, Any]:
        """Everything the matrices depend on, as stored in the file (format v2)."""
        return _vehicle_metadata(self.track, self.settings, self.offsets, self.reach_m) | {
            "vehicle": self._vehicle_section(),
        }

    def _vehicle_section(self) -> dict[str, Any]:
        return {
            "offsets": [float(a) for a in self.offsets],
            "reach_m": float(self.reach_m),
            "keys": [list(k) for k in self.keys],
            "pair_index": self.pair_index.tolist(),
            "pair_shift": self.pair_shift.tolist(),
            "dropped_max_abs": self.dropped_max_abs,
            "vehicle_sha256": vehicle_hash(self.track, self.settings, self.offsets, self.reach_m),
        }

    def save(self, path: str | Path) -> None:
        """Write the matrices to ``path`` in Green matrix format v2, atomically.

        One file holds the single-wheel ``rail`` and ``sleeper`` matrices (so
        :func:`~wheelrail_ros.model.green_matrix.load_green_matrix` reads it too)
        and the other matrices as ``cross_<q>``, with the pair tables in the header.
        """
        if self.sleeper is None:
            raise ValueError("the sleeper matrix is needed to save (a v1 vehicle file has none)")
        arrays = {"rail": self.matrices[0], "sleeper": self.sleeper}
        arrays |= {f"cross_{q}": m for q, m in enumerate(self.matrices) if q > 0}
        matrix_file.write_v2(path, self.metadata(), arrays)


def _vehicle_metadata(
    track: Track, settings: GreenMatrixSettings, offsets: Sequence[float], reach: float
) -> dict[str, Any]:
    del offsets, reach  # in the "vehicle" section
    return _metadata(track, settings, settings.shape(track.sleeper.spacing))


def vehicle_hash(
    track: Track, settings: GreenMatrixSettings, offsets: Sequence[float], reach: float
) -> str:
    """SHA-256 of track, settings, offsets and reach: the identity of a vehicle file."""
    meta = {"settings_sha256": settings_hash(track, settings),
            "offsets": [float(a) for a in offsets], "reach_m": float(reach)}  # fmt: skip
    return hashlib.sha256(json.dumps(meta, sort_keys=True).encode()).hexdigest()


def plan(
    settings: GreenMatrixSettings,
    offsets: Sequence[float],
    spacing: float,
    reach: float,
) -> tuple[list[tuple[float, float]], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Return the distinct matrix keys, ``pair_index`` and ``pair_shift`` for the offsets."""
    offsets = check_offsets(offsets)
    step = settings.speed * settings.dt
    n_rows, _ = settings.shape(spacing)
    ks, es = wheel_layout(offsets, step)
    n = len(offsets)
    keys: list[tuple[float, float]] = [(0.0, 0.0)]  # the single-wheel matrix comes first
    index = np.full((n, n), -1, dtype=np.int64)
    shift = np.zeros((n, n), dtype=np.int64)
    for i in range(n):
        for j in range(n):
            delta = offsets[j] - offsets[i]
            if closest_distance(delta, settings.speed, settings.memory) > reach:
                continue
            key = _key(es[i], delta)
            if key not in keys:
                keys.append(key)
            index[i, j] = keys.index(key)
            shift[i, j] = -(ks[i] % n_rows)
    return keys, index, shift


def compute_vehicle_green(
    green: GreenMatrix,
    offsets: Sequence[float],
    *,
    reach: float = DEFAULT_REACH_M,
    table: Any = None,
    cache_dir: str | Path | None = None,
    progress: Progress | None = None,
) -> VehicleGreen:
    """Build the matrices of N wheels from the single-wheel matrix and the Green table.

    Parameters
    ----------
    green : GreenMatrix
        The single-wheel matrix (the key (0, 0): every whole-step diagonal pair).
    offsets : sequence of float
        ``a_i``, m behind the leading wheel (one of them 0).
    reach : float
        Pairs farther apart than this over the whole memory are dropped, m.
    table : GreenTable, optional
        The speed-independent Green-function table for the other matrices
        (:func:`~wheelrail_ros.model.green_table.green_table` for ``green``'s track
        and settings, from the cache in ``cache_dir``, if needed and not given). Its
        reach must cover every kept pair: ``max(|Delta|, |Delta + V T|)``.
    cache_dir : str or Path, optional
        Where that table is cached (default: the Green matrix cache).
    progress : callable, optional
        Called as ``progress(stage, fraction)``.
    """
    if not (math.isfinite(reach) and reach > 0.0):
        raise ParameterError(f"reach must be a distance > 0 m, got {reach!r}")
    s = green.settings
    offsets = check_offsets(offsets)
    keys, index, shift = plan(s, offsets, green.track.sleeper.spacing, reach)
    report = progress or (lambda stage, fraction: None)
    matrices = [green.rail]
    if len(keys) > 1:
        if table is None:
            from .green_table import green_table

            # Every source position of every kept pair, one step of slack for e_i.
            far = max(max(abs(d), abs(d + s.speed * s.memory)) for _, d in keys)
            table = green_table(
                green.track, s.dt, s.memory, s.fmax_hz, s.df_hz, s.nodes,
                far + s.speed * s.dt, cache_dir, progress,
            )  # fmt: skip
        rows = green.positions
        for q, (e, delta) in enumerate(keys[1:], start=1):
            report("cross matrices", (q - 1) / len(keys))
            matrices.append(np.ascontiguousarray(table.rail_matrix(rows - e, delta, s.speed)))
    dropped = _edge_magnitude(green, reach) if (index < 0).any() else 0.0
    report("cross matrices", 1.0)
    return VehicleGreen(
        green.track, s, offsets, tuple(matrices), tuple(keys), index, shift, float(reach), dropped,
        green.sleeper,
    )


def _edge_magnitude(green: GreenMatrix, reach: float) -> float:
    """Largest |g| over the lags between points ``reach`` apart: a bound of what is dropped.

    Taken at a few receiver positions of the bay, sources behind and ahead; the
    rail's waves decay with distance (the slowest, pinned-pinned, about 1.3 dB/m).
    """
    from .impulse import real_green_function

    s = green.settings
    x = green.positions[:: max(1, green.n_positions // 4)]
    xs = np.concatenate([x, x])
    xis = np.concatenate([x - reach, x + reach])
    g = real_green_function(green.track, xs, xis, green.lags, fmax_hz=s.fmax_hz, df_hz=s.df_hz)
    return float(np.max(np.abs(g)))


def load_vehicle_green(
    path: str | Path,
    track: Track | None = None,
    settings: GreenMatrixSettings | None = None,
    offsets: Sequence[float] | None = None,
    verify: str = "once",
) -> VehicleGreen:
    """Load and check the matrices of N wheels (refused by name if foreign, damaged or stale).

    Reads Green matrix files of format v2 (mapped: a file without cross matrices
    is one wheel at offset 0) and the separate ``wheelrail_ros/vehicle-green``
    v1 files of the previous release.
    """
    path = Path(path)
    where = f"vehicle Green matrix file {path}"
    meta, arrays = read_matrix_file(path, "vehicle Green matrix file",
                                    "wheelrail precompute --wheels", verify,
                                    v1=(V1_FORMAT_NAME, 1, None))  # fmt: skip
    v1 = meta.get("format") == V1_FORMAT_NAME
    if v1:
        meta = {**meta, "version": 1}
    if not v1 and "vehicle" not in meta:  # callers make the cross matrices from such a file
        raise GreenMatrixFileError(
            f"{where}: foreign file (format {meta.get('format')!r} without cross matrices: "
            "a single-wheel Green matrix)"
        )
    file_track, file_settings = checked_parameters(meta, where)
    try:
        if v1:
            section = meta
        else:
            section = meta["vehicle"]
        file_offsets = check_offsets(section["offsets"])
        keys = [tuple(float(v) for v in k) for k in section["keys"]]
        index = np.array(section["pair_index"], dtype=np.int64)
        shift = np.array(section["pair_shift"], dtype=np.int64)
        reach, dropped = float(section["reach_m"]), float(section["dropped_max_abs"])
        if v1:
            matrices = tuple(arrays[f"matrix_{q}"] for q in range(len(keys)))
            sleeper = None
        else:
            matrices = (arrays["rail"],) + tuple(arrays[f"cross_{q}"] for q in range(1, len(keys)))
            sleeper = arrays["sleeper"]
    except (ParameterError, TypeError, KeyError, ValueError) as exc:
        raise GreenMatrixFileError(f"{where}: invalid contents: {exc}") from None
    if not v1 and "vehicle" in meta and section.get("vehicle_sha256") != vehicle_hash(
        file_track, file_settings, file_offsets, reach
    ):
        raise GreenMatrixFileError(f"{where}: wheel offsets do not match their hash (modified?)")
    n = len(file_offsets)
    shape = tuple(meta.get("shape", ()))
    if index.shape != (n, n) or shift.shape != (n, n) or index.max() >= len(keys):
        raise GreenMatrixFileError(f"{where}: pair tables do not match the offsets")
    if any(m.shape != shape for m in matrices):
        raise GreenMatrixFileError(f"{where}: matrix shape does not match its metadata")
    check_wanted(where, file_track, file_settings, track, settings)
    if offsets is not None and check_offsets(offsets) != file_offsets:
        raise GreenMatrixFileError(
            f"{where}: stale, computed for offsets {list(file_offsets)}, not {list(offsets)}"
        )
    return VehicleGreen(
        file_track, file_settings, file_offsets, matrices, tuple(keys), index, shift,  # type: ignore[arg-type]
        reach, dropped, sleeper,
    )  # fmt: skip


def single_wheel(green: GreenMatrix) -> VehicleGreen:
    """Return the one-wheel :class:`VehicleGreen` of a single-wheel matrix (no file needed)."""
    keys, index, shift = plan(green.settings, (0.0,), green.track.sleeper.spacing, 1.0)
    return VehicleGreen(
        green.track, green.settings, (0.0,), (green.rail,), tuple(keys), index, shift, 1.0, 0.0,
        green.sleeper,
    )


def cached_vehicle_green(
    track: Track,
    settings: GreenMatrixSettings,
    offsets: Sequence[float],
    *,
    reach: float = DEFAULT_REACH_M,
    green: GreenMatrix | None = None,
    cache_dir: str | Path | None = None,
    progress: Progress | None = None,
) -> tuple[VehicleGreen, Path]:
    """Load the vehicle matrices for (track, settings, offsets, reach) from the cache, or make them.

    The single-wheel matrix is ``green`` if given, else it comes from (or goes
    into) the cache too. Returns the matrices and the vehicle file (the
    single-wheel file for one wheel).
    """
    from .green_matrix import cached_green_matrix, default_cache_dir

    offsets = check_offsets(offsets)
    directory = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    if len(offsets) == 1:
        if green is not None:
            return single_wheel(green), directory
        green, path = cached_green_matrix(track, settings, directory, progress)
        return single_wheel(green), path
    name = f"vehicle-{vehicle_hash(track, settings, offsets, reach)[:20]}{FILE_SUFFIX}"
    path = cache.entry_path(name, directory)

    def compute() -> VehicleGreen:
        single = green
        if single is None:
            single, _ = cached_green_matrix(track, settings, directory, progress)
        elif parameter_hash(single.track) != parameter_hash(track) or single.settings != settings:
            raise ValueError("the single-wheel matrix given is for another track or settings")
        return compute_vehicle_green(
            single, offsets, reach=reach, cache_dir=directory, progress=progress
        )

    if path.is_file():  # a hit is silent, as before (the single-wheel matrix logs its own)
        try:
            return load_vehicle_green(path, track, settings, offsets), path
        except GreenMatrixFileError:
            pass  # load_or_compute says why it recomputes
    vehicle, _ = cache.load_or_compute(
        path,
        load=lambda p: load_vehicle_green(p, track, settings, offsets),
        compute=compute,
        save=lambda v, p: v.save(p),
        load_errors=(GreenMatrixFileError,),
        what="vehicle green matrices",
    )
    return vehicle, path
