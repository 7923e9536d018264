"""The track's real Green functions at Chebyshev-Lobatto node pairs: a speed-independent table.

``g_w(x, xi, t)`` is the rail displacement at ``x`` per unit downward impulse on
the rail at ``xi``, ``t`` earlier (m/(N s), eq. (12)); the sleeper response is the
vertical displacement of the sleeper at ``k d`` per impulse at ``xi`` (eq. (13)).
Neither depends on a wheel's speed: a Green matrix (eq. (31)) for any speed, the
cross matrices of several wheels and a wheel at varying speed are all samples of
them. This module computes them once per track, band limit and time step, and
serves any sample.

The table
---------
Reduce the response point to bay 0 by periodicity (eqs. (27), (34)): ``0 <= x0 < d``
and the load ``p`` bays behind, at ``xi = xi0 - p d``, ``0 <= xi0 < d``: bay pair
``p``. Loads ahead of the response point are served by reciprocity,
``g(x, xi) = g(xi, x)`` (eq. (25)). Within a bay pair g is smooth in both positions
(a Timoshenko rail under a point force kinks only at the sleepers and at
``x = xi``, the region edges), so it is tabulated at Chebyshev-Lobatto node pairs
and interpolated by barycentric Lagrange interpolation:

* bay pairs ``p = 1 .. P``: nodes ``(x0_a, xi0_b)`` of the square;
* bay pair 0: only the triangle ``0 <= xi0 <= x0`` (loads behind; the kink at
  ``x = xi`` is its edge), mapped smoothly onto a square by ``xi0 = s x0`` with
  nodes in ``(x0, s)``;
* the sleeper at 0 for loads in bays ``q = 1 .. P + 1`` behind it (loads ahead of
  a sleeper mirror onto loads behind: the track is symmetric about a sleeper).

The receptances at the node pairs are exact (the periodic track,
:func:`~wheelrail_ros.model.bay_pair.bay_pair_response`); their
transform to time at every lag ``t_m = m dt`` is the Filon rule of
:mod:`wheelrail_ros.model.impulse` taken exactly, as one matrix product of every
node pair's receptance with the rule's weights
(:func:`~wheelrail_ros.model.impulse.filon_matrix`, the spline folded in).

API
---
``green_table(track, dt, memory, fmax_hz, df_hz, nodes, reach, cache_dir, progress)``
    The cached table: the receptances at the node pairs (per track, band and
    nodes; extended when a larger reach is asked for) are kept apart from the
    time table (per those and dt, memory).
``compute_green_table(...)``
    The same without any cache.
``GreenTable.rail(x, xi, lag)``
    ``g_w(x, xi, lag dt)`` at any positions on the track (arrays broadcast; ``lag``
    integer indices); a load farther than the table's reach raises ValueError.
``GreenTable.sleeper(k, xi, lag)``
    The vertical displacement of sleeper ``k`` (at ``k d``) per impulse at xi.
``GreenTable.rail_matrix(positions, source_offset, speed, n_lags)``
    ``[r, m] = g_w(x_r, x_r - source_offset - speed m dt, m dt)``: a Green matrix
    (eq. (31)) for ``source_offset = 0``, a cross matrix of two wheels otherwise
    (any offset, not only multiples of V dt).
``GreenTable.sleeper_matrix(positions, source_offset, speed, n_lags)``
    The same for the sleeper nearest each position.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import mmap
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import cache, matrix_file, time_table
from .impulse import filon_matrix, frequency_grid
from .parameters import Track, parameter_hash, to_dict

Real = npt.NDArray[np.float64]
Progress = Callable[[str, float], None]

TABLE_FORMAT = "wheelrail_ros/green-table"
RECEPTANCE_FORMAT = "wheelrail_ros/node-receptance"
TABLE_VERSION = 2
SPARE_PAIRS = 1
"""Bay pairs the cached table holds beyond the reach asked for: with them a speed up to
``(P + 1) d / T`` (30 m/s for the default 24 m/s, 0.1 s) needs no extension."""


def lobatto(n: int, length: float) -> Real:
    """Chebyshev-Lobatto nodes ``0 .. length`` (n of them, ascending)."""
    return 0.5 * length * (1.0 - np.cos(np.pi * np.arange(n) / (n - 1)))


def _bary_weights(n: int) -> Real:
    w = (-1.0) ** np.arange(n)
    w[0] *= 0.5
    w[-1] *= 0.5
    return w


def pairs_for_reach(reach: float, spacing: float) -> int:
    """Return the last bay pair P needed for every load up to ``reach`` m from the response."""
    return max(1, math.ceil(reach / spacing - 1e-9))


# --------------------------------------------------------------------- receptances


def node_receptance(
    track: Track,
    fmax_hz: float,
    df_hz: float,
    nodes: int,
    pairs: range | npt.ArrayLike,
    progress: Progress | None = None,
) -> tuple[Real, Real]:
    """Re alpha at the node pairs of bay pairs ``pairs`` and at the sleeper bays ``pairs + 1``.

    Returns
    -------
    rail : ndarray, shape (len(pairs), nodes, nodes, nf)
        ``Re alpha(x0_a, xi_b)``; for bay pair 0 the triangle nodes ``xi0 = s_b x0_a``.
    sleeper : ndarray, shape (len(pairs), nodes, nf)
        The sleeper at 0 for loads at ``xi0_b - (p + 1) d``.
    """
    from .bay_pair import bay_pair_response
    from .track import PeriodicTrack

    report = progress or (lambda stage, fraction: None)
    d = track.sleeper.spacing
    f = frequency_grid(fmax_hz, df_hz)
    solver = PeriodicTrack(track, f)
    x = lobatto(nodes, d)
    pairs = np.asarray(pairs, dtype=int)
    report("receptance", 0.0)
    rail = np.empty((pairs.size, nodes, nodes, f.size))
    if pairs.size and pairs[0] == 0:
        # Bay pair 0: triangle nodes xi0 = s x0 (loads behind the response point).
        tri = bay_pair_response(solver, x, x[:, None] * (x[None, :] / d), 0)
        rail[0] = np.moveaxis(tri.real, 0, -1)
    square = pairs[pairs > 0]
    if square.size:
        alpha = bay_pair_response(solver, x, x, square)  # (nf, npairs, n, n)
        rail[pairs.size - square.size :] = np.moveaxis(alpha.real, 0, -1)
    report("receptance", 0.5)
    sl = bay_pair_response(solver, [0.0], x, pairs + 1, sleeper=True)[:, :, 0]
    sleeper = np.moveaxis(sl.real, 0, -1)
    report("receptance", 1.0)
    return rail, sleeper


# --------------------------------------------------------------------- time transform


def filon_transform(frequency_hz: Real, values: Real, dt: float, n_lags: int) -> Real:
    """``(2/pi) int_0^Omega s cos(omega t_m) d omega`` at ``t_m = m dt``, m < n_lags.

    The Filon rule of :func:`~wheelrail_ros.model.impulse.inverse_fourier_cosine`
    (cubic spline through ``values``), for rows of ``values`` (shape (..., nf)), as
    one matrix product with :func:`~wheelrail_ros.model.impulse.filon_matrix`.

    Returns
    -------
    ndarray, shape (..., n_lags)
    """
    weights = filon_matrix(frequency_hz, dt, n_lags)
    return values @ weights.T


# --------------------------------------------------------------------- the table


@dataclasses.dataclass(frozen=True)
class GreenTable:
    """Real Green functions of the track at node pairs, on the lag grid ``m dt``.

    Attributes
    ----------
    track : Track
        The track parameters.
    dt : float
        Lag step, s.
    fmax_hz, df_hz : float
        Band limit and frequency step of the inverse Fourier integral, Hz.
    nodes : int
        Chebyshev-Lobatto nodes per bay.
    rail_nodes : ndarray, shape (P + 1, N_t, nodes, nodes)
        ``g_w`` at the node pairs of bay pairs 0..P (0: the triangle nodes), m/(N s).
    sleeper_nodes : ndarray, shape (P + 1, N_t, nodes)
        The sleeper at 0 for impulses at ``xi0_b - q d``, q = 1..P+1, m/(N s).
    """

    track: Track
    dt: float
    fmax_hz: float
    df_hz: float
    nodes: int
    rail_nodes: Real
    sleeper_nodes: Real

    def __post_init__(self) -> None:
        # One array type for the compiled kernels: a table computed here and one mapped
        # from the cache (read-only) are both read-only C arrays, so numba compiles (and
        # caches on disk) one signature, not a second on the first cached use.
        for name in ("rail_nodes", "sleeper_nodes"):
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64).view()
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    @property
    def spacing(self) -> float:
        """Sleeper bay d, m."""
        return self.track.sleeper.spacing

    @property
    def n_lags(self) -> int:
        """N_t, the lags 0 .. (N_t - 1) dt."""
        return self.rail_nodes.shape[1]

    @property
    def memory(self) -> float:
        """The longest lag, s."""
        return (self.n_lags - 1) * self.dt

    @property
    def last_pair(self) -> int:
        """P, the farthest bay pair in the table."""
        return self.rail_nodes.shape[0] - 1

    @property
    def reach(self) -> float:
        """Every load at most this far (m) from the response point is in the table."""
        return self.last_pair * self.spacing

    def _setup(self) -> tuple[Real, Real]:
        x = lobatto(self.nodes, self.spacing)
        return x, _bary_weights(self.nodes)

    def _lags(self, lag: npt.ArrayLike) -> npt.NDArray[np.int64]:
        lag = np.asarray(lag)
        if lag.size and (not np.all(np.isfinite(lag)) or np.any(lag != np.round(lag))):  # noqa: SIM102
            raise ValueError("lag must be whole lag indices (t = lag dt)")
        lag = lag.astype(np.int64)
        if lag.size and (lag.min() < 0 or lag.max() >= self.n_lags):
            raise ValueError(f"lag must be in 0 .. {self.n_lags - 1} (the table's memory)")
        return lag

    def _check(self, out: Real, distance: Real | float) -> Real:
        if out.size and math.isnan(out.max()):  # max propagates NaN: no temporary array
            far = float(np.nanmax(np.where(np.isnan(out), distance, np.nan)))
            raise ValueError(
                f"a load {far:.4g} m from the response point is beyond the Green table's "
                f"reach ({self.reach:.4g} m guaranteed, bay pairs 0..{self.last_pair}); "
                "build the table with a larger reach"
            )
        return out

    def rail(self, x: npt.ArrayLike, xi: npt.ArrayLike, lag: npt.ArrayLike) -> Real:
        """``g_w(x, xi, lag dt)``, m/(N s); x, xi (m) and lag (indices) broadcast."""
        x, xi, lag = np.broadcast_arrays(
            np.asarray(x, dtype=float), np.asarray(xi, dtype=float), self._lags(lag)
        )
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(xi))):
            raise ValueError("positions x and xi must be finite (m)")
        out = np.empty(x.size)
        nodes, weights = self._setup()
        from ._green_kernels import _rail_points  # numba: only where the table is read

        _rail_points(
            self.rail_nodes, nodes, weights, self.spacing, x.ravel().copy(), xi.ravel().copy(),
            lag.ravel().copy(), out,
        )  # fmt: skip
        return self._check(out, np.abs(x - xi).ravel()).reshape(x.shape)

    def sleeper(self, k: npt.ArrayLike, xi: npt.ArrayLike, lag: npt.ArrayLike) -> Real:
        """Vertical displacement of sleeper ``k`` (at ``k d``) per impulse at xi, m/(N s)."""
        k, xi, lag = np.broadcast_arrays(
            np.asarray(k), np.asarray(xi, dtype=float), self._lags(lag)
        )
        if np.any(k != np.round(k)):
            raise ValueError("sleeper numbers must be integers")
        if not np.all(np.isfinite(xi)):
            raise ValueError("positions xi must be finite (m)")
        xs = k.astype(float) * self.spacing
        out = np.empty(xs.size)
        nodes, weights = self._setup()
        from ._green_kernels import _sleeper_points

        _sleeper_points(
            self.sleeper_nodes, nodes, weights, self.spacing, xs.ravel().copy(),
            xi.ravel().copy(), lag.ravel().copy(), out,
        )  # fmt: skip
        return self._check(out, np.abs(xs - xi).ravel()).reshape(xs.shape)

    def _rows(
        self, kernel: Callable, table: Real, positions: npt.ArrayLike, source_offset: float,
        speed: float, n_lags: int | None, out: Real | None = None,
    ) -> Real:  # fmt: skip
        positions = np.ascontiguousarray(np.atleast_1d(positions), dtype=float)
        if positions.ndim != 1 or not np.all(np.isfinite(positions)):
            raise ValueError("positions must be a 1-D array of finite positions (m)")
        for name, value in (("source_offset", source_offset), ("speed", speed)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        n_lags = self.n_lags if n_lags is None else int(n_lags)
        if not 1 <= n_lags <= self.n_lags:
            raise ValueError(f"n_lags must be in 1 .. {self.n_lags}, got {n_lags}")
        shape = (positions.size, n_lags)
        if out is None:
            out = np.empty(shape)
        elif (out.shape != shape or out.dtype != np.float64 or not out.flags.c_contiguous
              or not out.flags.writeable):  # fmt: skip
            raise ValueError(f"out must be a writeable C-contiguous float64 array of shape {shape}")
        nodes, weights = self._setup()
        step = float(speed) * self.dt
        args = (table, nodes, weights, self.spacing, positions, float(source_offset), step)
        # Rows one step apart: entry (r, m) has the load of (r - 1, m - 1).
        gaps = np.diff(positions)
        grid = bool(step > 0.0 and np.all(np.abs(gaps - step) <= 1e-9 * step))
        kernel(*args, grid, out)
        far = abs(source_offset) + abs(speed) * (n_lags - 1) * self.dt + self.spacing
        return self._check(out, far)

    def rail_matrix(
        self,
        positions: npt.ArrayLike,
        source_offset: float = 0.0,
        speed: float = 0.0,
        n_lags: int | None = None,
        out: Real | None = None,
    ) -> Real:
        """Rows ``[r, m] = g_w(x_r, x_r - source_offset - speed m dt, m dt)``, m/(N s).

        ``positions`` x_r (m); the source moves at ``speed`` (m/s), ``source_offset``
        (m) behind the response point at lag 0. ``source_offset = 0`` gives the rows
        of a Green matrix (eq. (31)), a wheel spacing the cross matrix of two
        wheels (negative: the source ahead). Shape (len(positions), n_lags); written
        into ``out`` (C-contiguous float64 of that shape, e.g. a mapped file) if given.
        """
        from ._aot_green import kernel

        return self._rows(
            kernel("rail_rows"), self.rail_nodes, positions, source_offset, speed, n_lags, out
        )

    def sleeper_matrix(
        self,
        positions: npt.ArrayLike,
        source_offset: float = 0.0,
        speed: float = 0.0,
        n_lags: int | None = None,
        out: Real | None = None,
    ) -> Real:
        """:meth:`rail_matrix` for the sleeper nearest each position (ties: the one ahead)."""
        from ._aot_green import kernel

        return self._rows(
            kernel("sleeper_rows"), self.sleeper_nodes, positions, source_offset, speed, n_lags, out
        )


def compute_green_table(
    track: Track,
    dt: float,
    memory: float,
    fmax_hz: float,
    df_hz: float,
    nodes: int,
    reach: float,
    progress: Progress | None = None,
) -> GreenTable:
    """Compute a :class:`GreenTable` (no cache) for loads up to ``reach`` m away."""
    n_lags = _n_lags(memory, dt)
    last = pairs_for_reach(reach, track.sleeper.spacing)
    rail_f, sleeper_f = node_receptance(track, fmax_hz, df_hz, nodes, range(last + 1), progress)
    return _to_table(track, dt, n_lags, fmax_hz, df_hz, nodes, rail_f, sleeper_f, progress)


def _plain_pages(shape: tuple[int, ...]) -> Real:
    """Return a new float64 array on ordinary pages (anonymous ``mmap``).

    numpy asks for transparent huge pages for large arrays; where the kernel compacts
    memory to find them, the first touch of 66 MB took 0.4-0.8 s here instead of 0.05 s.
    """
    n = math.prod(shape)
    return np.frombuffer(mmap.mmap(-1, max(n, 1) * 8), np.float64, n).reshape(shape)


def _n_lags(memory: float, dt: float) -> int:
    n = memory / dt
    if not (math.isfinite(n) and n >= 0) or abs(n - round(n)) > 1e-6:
        raise ValueError(f"memory / dt must be a whole number, got {n:.9g}")
    return round(n) + 1


def _to_table(
    track: Track, dt: float, n_lags: int, fmax_hz: float, df_hz: float, nodes: int,
    rail_f: Real, sleeper_f: Real, progress: Progress | None, first_pair: int = 0,
    out: dict[str, Real] | None = None,
) -> GreenTable:  # fmt: skip
    """Transform the receptances of bay pairs ``first_pair ..`` to the time table.

    :func:`~wheelrail_ros.model.time_table.transform`; ``out`` (``rail``, ``sleeper``):
    where to write it (e.g. a file being written in place), else new arrays.
    """
    if out is None:
        out = {"rail": np.empty((rail_f.shape[0], n_lags, nodes, nodes)),
               "sleeper": np.empty((sleeper_f.shape[0], n_lags, nodes))}  # fmt: skip
    report = progress or (lambda stage, fraction: None)
    report("time transform", 0.0)
    time_table.transform(dt, n_lags, fmax_hz, df_hz, rail_f, sleeper_f, out, first_pair,
                         progress=progress)  # fmt: skip
    return GreenTable(track, float(dt), float(fmax_hz), float(df_hz), int(nodes), out["rail"],
                      out["sleeper"])  # fmt: skip


# --------------------------------------------------------------------- cache


def _key(kind: str, **fields: Any) -> tuple[str, dict]:
    meta = {"format": kind, "version": TABLE_VERSION, **fields}
    text = json.dumps(meta, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20], meta


_LAYOUT_KEYS = ("arrays", "content_sha256", "file_size")


def _save(path: Path, meta: dict, arrays: dict[str, Real]) -> None:
    matrix_file.write_v2(path, meta, arrays)


def _load(path: Path, meta: dict, names: tuple[str, ...]) -> dict[str, Real] | None:
    """Return the arrays of a cache file made for exactly ``meta``, else None (recompute)."""
    if not path.is_file():
        return None
    try:
        stored, arrays = matrix_file.read_v2(path, what="Green table cache file",
                                             format_name=meta["format"], versions=(TABLE_VERSION,),
                                             recompute="")  # fmt: skip
    except matrix_file.MatrixFileError as exc:
        cache.logger.warning("recomputing %s: %s", path, exc)
        return None
    if {k: v for k, v in stored.items() if k not in _LAYOUT_KEYS} != meta:
        return None
    if not set(names) <= set(arrays):
        return None
    return {name: arrays[name] for name in names}


def green_table(
    track: Track,
    dt: float,
    memory: float,
    fmax_hz: float,
    df_hz: float,
    nodes: int,
    reach: float,
    cache_dir: str | Path | None = None,
    progress: Progress | None = None,
) -> GreenTable:
    """Return the :class:`GreenTable`, from the cache or computed into it.

    Two cache files: the receptances at the node pairs (``node-receptance-*.wrgm``,
    per track, band and nodes: they do not depend on dt or the speed) and the time
    table (``table-*.wrgm``, per those and dt, memory), both in the checked,
    mapped container of :mod:`~wheelrail_ros.model.matrix_file` written through
    :func:`~wheelrail_ros.model.cache.atomic_write`. Each holds bay pairs
    0..P; a larger ``reach`` extends both by the missing bay pairs only. A table made
    or extended here holds :data:`SPARE_PAIRS` bay pairs more than the reach asks for.
    A table resampled from a finer cached one (:func:`~.time_table.resample`) is
    returned from memory and not written: the next call resamples it again.
    ``cache_dir`` defaults to :func:`~wheelrail_ros.model.green_matrix.default_cache_dir`.
    """
    from .green_matrix import default_cache_dir

    directory = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    directory.mkdir(parents=True, exist_ok=True)
    n_lags = _n_lags(memory, dt)
    last = pairs_for_reach(reach, track.sleeper.spacing)
    band = {
        "track": to_dict(track),
        "track_sha256": parameter_hash(track),
        "fmax_hz": float(fmax_hz),
        "df_hz": float(df_hz),
        "nodes": int(nodes),
    }
    key_t, meta_t = _key(TABLE_FORMAT, **band, dt=float(dt), n_lags=n_lags)
    path_t = directory / f"table-{key_t}.wrgm"
    cached = _load(path_t, meta_t, ("rail", "sleeper"))
    if cached is not None and cached["rail"].shape[0] > last:
        return GreenTable(track, float(dt), float(fmax_hz), float(df_hz), int(nodes),
                          cached["rail"], cached["sleeper"])  # fmt: skip
    last += SPARE_PAIRS  # a somewhat faster wheel later reuses the table as it is
    key_r, meta_r = _key(RECEPTANCE_FORMAT, **band)
    path_r = directory / f"node-receptance-{key_r}.wrgm"
    rec = _load(path_r, meta_r, ("rail", "sleeper"))
    have = 0 if rec is None else rec["rail"].shape[0]
    if have <= last:
        rail_f, sleeper_f = node_receptance(
            track, fmax_hz, df_hz, nodes, range(have, last + 1), progress
        )
        if rec is not None:
            rail_f = np.concatenate([rec["rail"], rail_f])
            sleeper_f = np.concatenate([rec["sleeper"], sleeper_f])
        _save(path_r, meta_r, {"rail": rail_f, "sleeper": sleeper_f})
    else:
        rail_f, sleeper_f = rec["rail"][: last + 1], rec["sleeper"][: last + 1]
    if cached is None:
        n = int(nodes)
        shapes = {"rail": (last + 1, n_lags, n, n), "sleeper": (last + 1, n_lags, n)}
        finer = time_table.finer_table(directory, meta_t, last + 1, n_lags)
        source = None if finer is None else _load(finer[1], finer[2], ("rail", "sleeper"))
        if source is not None:
            # Resampled from a finer cached table: kept in memory, not written (hashing,
            # writing and syncing it cost about what resampling it again does).
            arrays = {name: _plain_pages(shape) for name, shape in shapes.items()}
            if time_table.resample(source, finer[0], dt, n_lags, fmax_hz, df_hz, rail_f,
                                   sleeper_f, arrays, progress):  # fmt: skip
                for a in arrays.values():
                    a.flags.writeable = False  # as a mapped table: one kernel signature
                return GreenTable(track, float(dt), float(fmax_hz), float(df_hz), int(nodes),
                                  arrays["rail"], arrays["sleeper"])  # fmt: skip
        specs = {name: (shape, np.float64) for name, shape in shapes.items()}
        with matrix_file.create_v2(path_t, meta_t, specs) as arrays:  # no copy in memory
            _to_table(track, dt, n_lags, fmax_hz, df_hz, nodes, rail_f, sleeper_f, progress,
                      out=arrays)  # fmt: skip
        return GreenTable(track, float(dt), float(fmax_hz), float(df_hz), int(nodes),
                          arrays["rail"], arrays["sleeper"])  # fmt: skip
    done = cached["rail"].shape[0]
    part = _to_table(track, dt, n_lags, fmax_hz, df_hz, nodes, rail_f[done:], sleeper_f[done:],
                     progress, first_pair=done)  # fmt: skip
    part = dataclasses.replace(
        part,
        rail_nodes=np.concatenate([cached["rail"], part.rail_nodes]),
        sleeper_nodes=np.concatenate([cached["sleeper"], part.sleeper_nodes]),
    )
    _save(path_t, meta_t, {"rail": part.rail_nodes, "sleeper": part.sleeper_nodes})
    return part


MATRICES_FORMAT = "wheelrail_ros/rail-matrices"


def cached_rail_matrices(
    table: GreenTable,
    positions: npt.ArrayLike,
    offsets: npt.ArrayLike,
    speeds: npt.ArrayLike,
    cache_dir: str | Path | None = None,
) -> Real:
    """``table.rail_matrix(positions, offset, speed)`` for every offset and speed, cached.

    For a wheel whose speed varies: matrices at several speeds on one fixed
    position grid, built on demand from the speed-independent table and kept in
    the cache (``rail-matrices-<key>.wrgm``, the checked, mapped container of
    :mod:`~wheelrail_ros.model.matrix_file`), keyed by the table's track, band,
    nodes, dt and memory and by the positions, offsets and speeds.

    Returns
    -------
    ndarray, shape (len(offsets), len(speeds), len(positions), n_lags)
        Offset-major, m/(N s); read-only (mapped) when it came from the cache.
    """
    from .green_matrix import default_cache_dir

    positions = np.ascontiguousarray(np.atleast_1d(positions), dtype=float)
    offsets = np.atleast_1d(np.asarray(offsets, dtype=float))
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    for name, a in (("positions", positions), ("offsets", offsets), ("speeds", speeds)):
        if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be a non-empty 1-D array of finite numbers")
    key, meta = _key(
        MATRICES_FORMAT, track=to_dict(table.track), track_sha256=parameter_hash(table.track),
        fmax_hz=table.fmax_hz, df_hz=table.df_hz, nodes=table.nodes, dt=table.dt,
        n_lags=table.n_lags, positions=positions.tolist(), offsets=offsets.tolist(),
        speeds=speeds.tolist(),
    )  # fmt: skip
    directory = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = cache.entry_path(f"rail-matrices-{key}.wrgm", directory)

    def compute() -> Real:
        out = np.empty((offsets.size, speeds.size, positions.size, table.n_lags))
        for i, delta in enumerate(offsets):
            for j, v in enumerate(speeds):
                out[i, j] = table.rail_matrix(positions, float(delta), float(v))
        return out

    def load(p: Path) -> Real:
        arrays = _load(p, meta, ("matrices",))
        if arrays is None:
            raise matrix_file.MatrixFileError(f"{p}: made for other matrices")
        return arrays["matrices"]

    matrices, _ = cache.load_or_compute(
        path, load=load, compute=compute, save=lambda m, p: _save(p, meta, {"matrices": m}),
        load_errors=(matrix_file.MatrixFileError,), what="rail matrices",
    )  # fmt: skip
    return matrices
