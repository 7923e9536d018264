"""Weight rows for a speed that changes (issue 20): row providers of the N-wheel stepper.

At constant speed V the Green matrix row of eq. (40) holds ``g(x_n, x_n - V m dt,
m dt)``. At a varying speed the past contact points are wherever the wheel was, and
the row the stepper needs is the track's speed-independent Green function between
the present contact point and each past one (wheel i receiving, wheel j loading)::

    G_ij[n, m] = g(x_n - a_i, x_{n-m} - a_j, m dt),   D_m = x_n - x_{n-m}

Two providers (:mod:`~.green_rows` describes the interface):

:class:`ExactRows`
    Evaluates these rows per step from the Green-function table
    (:class:`~.green_table.GreenTable`), at the actual past positions. The reference;
    about 300 flops per lag and step.
:class:`SpeedRows`
    Constant-speed matrices ``M_V[r, m] = g(y_r, y_r - Delta - V m dt, m dt)`` on a
    *fixed position grid* ``y_r = r d / N_p`` (the same for every speed), at the
    speeds of a grid ``V_0 < V_1 < ...``, built from the table on demand. Lag m of
    step n is taken at the *effective speed* of the lag, ``V = D_m / (m dt)``: with
    that speed, ``M_V[y, m]`` is exactly ``G_ij[n, m]``. The lags are split into
    blocks, each at the effective speed of its middle lag; a block's row is the
    linear interpolation of the four matrix rows around (receiver position, effective
    speed). One block at the present speed is the plain quasi-static route (the
    matrix at the instantaneous speed): its source-position error is ``|a| t^2 / 2``
    at lag t under an acceleration a; the blocks reduce it to
    ``|a| t w / 4`` for blocks of w seconds.

Neither depends on a speed being constant: a constant speed on the grid, with
positions on the position grid, gives the constant-speed matrix rows exactly.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ._history import _jit
from ._weights import REPRESENTATIONS, default_weights, exact_rows
from .green_rows import weight_stack
from .stepper import convolution_weights
from .vehicle_green import DEFAULT_REACH_M, check_offsets, closest_distance

Real = npt.NDArray[np.float64]

DEFAULT_SPEED_STEP = 1.0
"""Default spacing of the speed grid, m/s."""
DEFAULT_ROWS_PER_BAY = 250
"""Default rows of the fixed position grid per sleeper bay (2.4 mm for d = 0.6 m)."""
DEFAULT_BLOCKS = (0.0025, 0.01, 0.025, 0.05)
"""Default upper edges (s) of the lag blocks after the first (each at its own speed)."""
_SNAP = 1e-9  # interpolation weights within this of 0 or 1 are snapped (exact grid points)


def speed_grid(speed_min: float, speed_max: float, step: float = DEFAULT_SPEED_STEP) -> Real:
    """Speeds from ``speed_min`` to ``speed_max`` (both included) at most ``step`` apart, m/s."""
    for name, value in (("speed_min", speed_min), ("speed_max", speed_max), ("step", step)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be finite and > 0 m/s, got {value!r}")
    if speed_max < speed_min:
        raise ValueError(f"speed_max {speed_max:g} m/s is below speed_min {speed_min:g} m/s")
    n = max(1, math.ceil((speed_max - speed_min) / step - 1e-9))
    if speed_max == speed_min:
        return np.array([float(speed_min)])
    return np.linspace(speed_min, speed_max, n + 1)


def _pair_plan(
    offsets: Sequence[float], speed_max: float, memory: float, reach: float
) -> tuple[list[float], npt.NDArray[np.int64]]:
    """Distinct source offsets ``Delta = a_j - a_i`` and the pair -> key table (-1: dropped)."""
    offsets = check_offsets(offsets)
    n = len(offsets)
    deltas: list[float] = [0.0]
    index = np.full((n, n), -1, dtype=np.int64)
    for i in range(n):
        for j in range(n):
            delta = round(offsets[j] - offsets[i], 9) + 0.0
            if closest_distance(delta, speed_max, memory) > reach:
                continue
            if delta not in deltas:
                deltas.append(delta)
            index[i, j] = deltas.index(delta)
    return deltas, index


def _check_table(table: Any, span: float, speed_max: float) -> None:
    """Refuse a table too short for sources ``span + V_max T`` from their receivers."""
    need = span + speed_max * table.memory
    if table.reach + 1e-9 < need:
        raise ValueError(
            f"the Green table reaches {table.reach:g} m; wheels {span:g} m apart at up to "
            f"{speed_max:g} m/s over a memory of {table.memory:g} s need {need:g} m "
            "(build the table with a larger reach)"
        )


class SpeedRows:
    """Rows at any speed in a range: interpolated constant-speed matrices (module docstring).

    Parameters
    ----------
    table : GreenTable
        The track's Green-function table (fixes dt, the memory N_t, band and nodes);
        its reach must cover every kept pair at ``speeds[-1]``.
    offsets : sequence of float
        Wheel offsets ``a_i`` behind the leading wheel, m (one of them 0).
    speeds : array_like
        The speed grid, m/s, ascending (:func:`speed_grid`); the range served is
        ``[speeds[0], speeds[-1]]``.
    rows_per_bay : int
        N_p, rows of the fixed position grid per sleeper bay.
    blocks : sequence of float
        Upper lag edges (s) of the blocks after the first; each block takes its
        rows at the effective speed of its middle lag. ``()``: one block at the
        speed of the last step (the plain quasi-static route).
    weights : {"decimated", "mixed", "exact", "shaped16"}, optional
        The representation of the weights (:mod:`._history`). Default
        ``"decimated"`` where the step oversamples the table's band
        (:mod:`._decimation`: 8.1 MB for one wheel at 20-30 m/s on the default track,
        1.5x the constant-speed matrix), else ``"mixed"``: float32 from
        ``tail_float32_after`` on (what the FMU's speed input holds). With
        ``"decimated"`` a lag block takes the coefficients whose kernel is centred in
        it, so its edge blends over the kernel's width (0.8 ms at 25 us).
    tail_float32_after : float
        With ``"mixed"``, s.
    reach : float
        Pairs of wheels farther apart than this over the whole memory are dropped, m.
    matrices : sequence of ndarray, optional
        The matrices, as :meth:`build_matrices` makes them (e.g. from a cache);
        else they are built from the table.
    """

    max_chunk = 2048

    def __init__(
        self,
        table: Any,
        offsets: Sequence[float] = (0.0,),
        speeds: npt.ArrayLike = (24.0,),
        *,
        rows_per_bay: int = DEFAULT_ROWS_PER_BAY,
        blocks: Sequence[float] = DEFAULT_BLOCKS,
        weights: str | None = None,
        tail_float32_after: float = 0.01,
        reach: float = DEFAULT_REACH_M,
        matrices: Sequence[Real] | None = None,
    ) -> None:
        if weights is None:
            weights = default_weights(table.dt, table.fmax_hz, int(table.n_lags), otherwise="mixed")
        if weights not in REPRESENTATIONS:
            kinds = ", ".join(REPRESENTATIONS)
            raise ValueError(f"weights must be one of {kinds}, got {weights!r}")
        speeds = np.asarray(speeds, dtype=float).ravel()
        if speeds.size < 1 or not np.all(np.isfinite(speeds)) or np.any(speeds <= 0.0):
            raise ValueError("speeds must be finite speeds > 0 m/s")
        if np.any(np.diff(speeds) <= 0.0):
            raise ValueError("speeds must be ascending")
        if int(rows_per_bay) != rows_per_bay or rows_per_bay < 2:
            raise ValueError(f"rows_per_bay must be a whole number >= 2, got {rows_per_bay!r}")
        self.table = table
        self.offsets = check_offsets(offsets)
        self.speeds = speeds
        self.speed_range = (float(speeds[0]), float(speeds[-1]))
        self.dt = float(table.dt)
        self.n_lags = int(table.n_lags)
        self.n_unknowns = len(self.offsets)
        self.rows_per_bay = int(rows_per_bay)
        self.spacing = float(table.spacing)
        self.deltas, self._index = _pair_plan(
            self.offsets, self.speed_range[1], table.memory, reach
        )
        _check_table(table, max(abs(d) for d in self.deltas), self.speed_range[1])
        self.lo, self.hi, self._mid = self._blocks(blocks)
        self._mid = np.ascontiguousarray(self._mid, dtype=np.int64)
        if matrices is None:
            matrices = self.build_matrices()
        # The table's node arrays are not needed once the matrices are built: release them.
        self.table = dataclasses.replace(
            table, rail_nodes=table.rail_nodes[:0], sleeper_nodes=table.sleeper_nodes[:0]
        )
        expect = (len(self.deltas) * speeds.size, self.rows_per_bay, self.n_lags)
        if len(matrices) != expect[0] or any(m.shape != expect[1:] for m in matrices):
            raise ValueError(f"matrices: expected {expect[0]} of shape {expect[1:]}")
        split = min(self.n_lags, max(1, round(tail_float32_after / self.dt)))
        self.weights = weight_stack(list(matrices), self.dt, weights, [split] * len(matrices),
                                    table.fmax_hz)  # fmt: skip
        self.precision = {"exact": "double"}.get(weights, weights)  # the older name
        self._d64 = np.zeros((0, self.n_lags))

    # -- the grid ---------------------------------------------------------------------
    def _blocks(self, edges: Sequence[float]) -> tuple[Any, Any, Any]:
        cuts = [0]
        for t in edges:
            m = round(float(t) / self.dt)
            if not math.isfinite(t) or m <= cuts[-1]:
                raise ValueError(f"blocks must be ascending lags > 0 s, got {list(edges)}")
            if m < self.n_lags:
                cuts.append(m)
        cuts.append(self.n_lags)
        lo = np.array(cuts[:-1], dtype=np.int64)
        hi = np.array(cuts[1:], dtype=np.int64)
        mid = np.maximum(1, (lo + hi - 1) // 2)  # the lag whose effective speed a block takes
        if lo.size == 1:
            mid[:] = 1  # one block: the speed of the last step
        # Four terms per block: (speed s, row r), (s, r + 1), (s + 1, r), (s + 1, r + 1).
        return np.repeat(lo, 4), np.repeat(hi, 4), mid

    @property
    def positions(self) -> Real:
        """The fixed position grid of one bay, m."""
        return np.arange(self.rows_per_bay) * (self.spacing / self.rows_per_bay)

    @property
    def nbytes(self) -> int:
        """Memory of the weights, bytes."""
        return int(self.weights.nbytes)

    def build_matrices(self) -> list[Real]:
        """Build the matrices ``M[Delta, V]`` from the table, Delta-major, m/(N s)."""
        y = self.positions
        return [
            np.ascontiguousarray(self.table.rail_matrix(y, delta, float(v)))
            for delta in self.deltas
            for v in self.speeds
        ]

    # -- the rows ---------------------------------------------------------------------
    def terms(self, xs: Real, first: int) -> tuple[npt.NDArray[np.int64], Real, Real]:
        """Four interpolation terms per lag block (module docstring; :mod:`~.green_rows`)."""
        k = xs.size - self.n_lags
        n_u = self.n_unknowns
        t_row = np.empty((k, n_u, n_u, 4 * self._mid.size), dtype=np.int64)
        t_coef = np.empty(t_row.shape)
        _speed_terms(
            np.ascontiguousarray(xs, dtype=float), self.n_lags, self.dt, self._mid, self.speeds,
            np.asarray(self.offsets, dtype=float), self.spacing / self.rows_per_bay,
            self.rows_per_bay, self._index, t_row, t_coef,
        )  # fmt: skip
        return t_row, t_coef, self._d64


@_jit
def _snapped(t: float) -> float:
    """Snap an interpolation weight to 0 or 1 within ``_SNAP`` (exact grid points)."""
    if t < _SNAP:
        return 0.0
    if t > 1.0 - _SNAP:
        return 1.0
    return t


@_jit
def _speed_terms(
    xs: Real, n_lags: int, dt: float, mid: npt.NDArray[np.int64], speeds: Real, offsets: Real,
    h: float, n_p: int, index: npt.NDArray[np.int64], t_row: npt.NDArray[np.int64], t_coef: Real,
) -> None:  # fmt: skip
    """Fill the terms of :meth:`SpeedRows.terms`, the four rows per step, pair and block.

    The rows ``(speed s, row r0), (s, r0 + 1), (s + 1, r0), (s + 1, r0 + 1)`` around the block's
    effective speed ``D_m / (m dt)`` (its middle lag m) and the receiver's position
    ``x_n - a_i`` on the grid of spacing ``h``, with bilinear weights (a zero weight:
    no term).
    """
    n_v = speeds.size
    n_u = offsets.size
    for k in range(t_row.shape[0]):
        lead = xs[n_lags + k]
        for b in range(mid.size):
            m = mid[b]
            v = (lead - xs[n_lags + k - m]) / (m * dt)
            s = np.searchsorted(speeds, v, side="right") - 1
            s = min(max(s, 0), max(0, n_v - 2))
            tv = 0.0
            if n_v > 1:
                tv = min(max((v - speeds[s]) / (speeds[s + 1] - speeds[s]), 0.0), 1.0)
            tv = _snapped(tv)
            s1 = min(s + 1, n_v - 1)
            for i in range(n_u):
                g = (lead - offsets[i]) / h
                r0f = math.floor(g)
                tx = _snapped(g - r0f)
                r0 = int(r0f) % n_p
                r1 = (r0 + 1) % n_p
                for j in range(n_u):
                    q = index[i, j]
                    base = q * n_v
                    for ell in range(4):
                        sv = s if ell < 2 else s1
                        wv = 1.0 - tv if ell < 2 else tv
                        rr = r0 if ell % 2 == 0 else r1
                        wx = 1.0 - tx if ell % 2 == 0 else tx
                        c = wv * wx
                        slot = 4 * b + ell
                        t_coef[k, i, j, slot] = c
                        row = (base + sv) * n_p + rr
                        t_row[k, i, j, slot] = row if (q >= 0 and c != 0.0) else -1
                        if q < 0:
                            t_coef[k, i, j, slot] = 0.0


class ExactRows:
    """Rows evaluated per step from the Green-function table at the past contact points.

    ``G_ij[n, m] = g(x_n - a_i, x_{n-m} - a_j, m dt)`` for every lag (module
    docstring), then the convolution weights of eq. (40). The reference for
    :class:`SpeedRows`: exact for any trajectory, about 300 flops per lag and pair
    and step.

    Parameters
    ----------
    table : GreenTable
        The track's table; its reach must cover ``max |a_j - a_i| + V_max T``.
    offsets : sequence of float
        Wheel offsets ``a_i``, m.
    speed_range : (float, float)
        The speeds this provider accepts, m/s.
    """

    max_chunk = 32

    def __init__(
        self, table: Any, offsets: Sequence[float] = (0.0,), speed_range: tuple = (1.0, 100.0)
    ) -> None:
        self.table = table
        self.offsets = check_offsets(offsets)
        self.speed_range = (float(speed_range[0]), float(speed_range[1]))
        self.dt = float(table.dt)
        self.n_lags = int(table.n_lags)
        self.n_unknowns = len(self.offsets)
        span = max(self.offsets) - min(self.offsets)
        _check_table(table, span, self.speed_range[1])
        self.weights = exact_rows(np.zeros((0, self.n_lags)))
        self.precision = "double"
        self.lo = np.array([0], dtype=np.int64)
        self.hi = np.array([self.n_lags], dtype=np.int64)

    def terms(self, xs: Real, first: int) -> tuple[npt.NDArray[np.int64], Real, Real]:
        """One row per pair and step, evaluated from the table into ``d64``."""
        nl = self.n_lags
        k = xs.size - nl
        n_u = self.n_unknowns
        a = np.asarray(self.offsets)
        lags = np.arange(nl)
        steps = np.arange(k)
        past = xs[nl + steps[:, None] - lags[None, :]]  # (K, N_t): x_{n-m}
        lead = xs[nl:]
        rows = np.empty((k, n_u, n_u, nl))
        for i in range(n_u):
            for j in range(n_u):
                g = self.table.rail(
                    (lead - a[i])[:, None], past - a[j], np.broadcast_to(lags, past.shape)
                )
                rows[:, i, j] = convolution_weights(g, self.dt)
        d64 = rows.reshape(-1, nl)
        t_row = np.arange(k * n_u * n_u, dtype=np.int64).reshape(k, n_u, n_u, 1)
        return t_row, np.ones(t_row.shape), d64
