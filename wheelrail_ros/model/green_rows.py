"""Where the stepper's weight rows come from: row providers of the N-wheel kernel.

The kernel (:mod:`~._vehicle_kernel`) sums, per step and per (receiver u, source s)
pair, *terms*: a weight row of a stack, times a coefficient, over a range of lags
(term slot l covers ``lo[l] <= m < hi[l]``). A row provider owns the stack and
says, for a block of steps, which rows and coefficients each pair takes. It is the
only part of the stepper that knows the speed, the track's periodicity or the
defects: the ring buffers, the history sums and the coupled solve do not.

:class:`PeriodicRows`
    N wheels at one constant speed on the periodic track (the cross matrices of
    :class:`~.vehicle_green.VehicleGreen`): pair (i, j) takes row
    ``(n + shift_ij) mod N_g`` of its matrix, one term over every lag.
:class:`~.speed_rows.SpeedRows`, :class:`~.speed_rows.ExactRows`
    A speed that changes (issue 20): matrices at neighbouring speeds on a fixed
    position grid, or rows evaluated per step from the Green-function table.

A provider for local support defects (K more sources/receivers) wraps a wheel
provider and adds its pairs (``/work`` design note: docs/multi_wheel.md, "Design").

Interface (what :class:`~.vehicle_stepper.VehicleStepper` calls)
-----------------------------------------------------------------
``n_unknowns``, ``n_lags``, ``dt``
    Sources/receivers (wheels first), lags N_t, the step.
``weights``
    The static stack, a :class:`~._weights.WeightRows` (any representation).
``lo, hi``
    Lag range of each term slot, int64 arrays of length L.
``terms(xs, first)``
    For the chunk of steps ``first .. first + K - 1`` whose leading contact
    positions are ``xs[n_lags:]`` (``xs[:n_lags]`` the n_lags positions before, in
    time order, so that lag m of chunk step k is at ``xs[n_lags + k - m]``), return
    ``(t_row, t_coef, d64)``: int64 (K, U, U, L), float64 (K, U, U, L) (a row
    below 0: no term in that slot) and the rows made for this chunk, float64
    (R, N_t) (their row numbers follow the static stack's).
``speed_range``
    ``(speed_min, speed_max)`` the provider serves, m/s.
``max_chunk``
    The most steps one ``terms`` call may take (memory of the terms and rows).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from ._weights import (
    REPRESENTATIONS,
    WeightRows,
    default_weights,
    rows_from_green,
    stack_rows,
)
from .vehicle_green import VehicleGreen

Real = npt.NDArray[np.float64]
PRECISIONS = ("double", "mixed")


def weight_stack(
    matrices: list[Real] | tuple[Real, ...], dt: float, weights: str, splits: list[int],
    fmax_hz: float | None = None,
) -> WeightRows:  # fmt: skip
    """Stack the convolution weights of ``matrices`` (each N_rows x N_t) as one :class:`WeightRows`.

    ``weights``: the representation (:mod:`._history`); with ``"mixed"``,
    ``splits[q]`` is matrix q's float64 head (float32 from that lag on); ``"decimated"``
    needs the band ``fmax_hz`` of the matrices.
    """
    if weights not in REPRESENTATIONS:
        raise ValueError(f"weights must be one of {', '.join(REPRESENTATIONS)}, got {weights!r}")
    return stack_rows([rows_from_green(m, weights, dt, q, fmax_hz)
                       for m, q in zip(matrices, splits, strict=True)])  # fmt: skip


def static_rows(provider: Any) -> WeightRows:
    """Return the provider's static stack: ``weights``, or the older ``w64, w32, split``."""
    rows = getattr(provider, "weights", None)
    if isinstance(rows, WeightRows):
        return rows
    w64, w32, split = provider.w64, provider.w32, provider.split
    n = w64.shape[0]
    tail = w32 if w32.shape[1] > 1 else np.zeros((n, 0), np.float32)
    head = np.ascontiguousarray(w64, dtype=float)
    split = np.asarray(split, dtype=np.int64)
    return WeightRows(
        "mixed", head, np.zeros((n, 0), np.int16), np.ones(n), tail, np.zeros((n, 0)), split
    )


def stack_row(rows: WeightRows, d64: Real, row: int) -> Real:
    """Row ``row`` of the stack (or of ``d64`` past it) as float64, every lag."""
    if row >= rows.n_rows:
        return d64[row - rows.n_rows]
    return rows.row(row)


def row_sums(provider: Any, rows: WeightRows, xs: Real, first: int) -> Real:
    """``sum_m W_us[m]`` per step and pair (K, U, U) for the steps of ``xs`` (``terms``)."""
    t_row, t_coef, d64 = provider.terms(xs, first)
    out = np.zeros(t_row.shape[:3])
    for k, i, j in np.ndindex(*out.shape):
        for ell in range(t_row.shape[3]):
            row = int(t_row[k, i, j, ell])
            if row >= 0:
                w = stack_row(rows, d64, row)
                out[k, i, j] += t_coef[k, i, j, ell] * w[provider.lo[ell] : provider.hi[ell]].sum()
    return out


class PeriodicRows:
    """Rows of N wheels at one constant speed on the periodic track (a :class:`VehicleGreen`).

    Parameters
    ----------
    green : VehicleGreen
        The cross matrices (fix V, dt, the memory and the offsets).
    precision : {"double", "mixed"}
        ``"mixed"``: each wheel's own weights from ``tail_float32_after`` on, and
        the cross weights from lag 1 on, are stored as float32 (``weights="mixed"``).
    tail_float32_after : float
        With ``"mixed"``: the lag (s) from which a wheel's own weights are float32.
    weights : {"decimated", "shaped16", "exact", "mixed"}, optional
        The representation (:mod:`._history`); default: ``"mixed"`` with
        ``precision="mixed"``, else :func:`~._weights.default_weights` of dt and the
        band, as the one-wheel Stepper: ``"decimated"`` where the step oversamples the
        band (:mod:`._decimation`), else ``"shaped16"`` up to 40 us, ``"exact"`` above.
    """

    max_chunk = 1 << 30

    def __init__(
        self, green: VehicleGreen, precision: str = "double", tail_float32_after: float = 0.01,
        weights: str | None = None,
    ) -> None:  # fmt: skip
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
        if not (math.isfinite(tail_float32_after) and tail_float32_after >= 0.0):
            raise ValueError(f"tail_float32_after must be >= 0 s, got {tail_float32_after!r}")
        s = green.settings
        self.green = green
        self.offsets = tuple(green.offsets)
        self.n_unknowns = len(green.offsets)
        self.dt = s.dt
        self.speed = s.speed
        self.speed_range = (s.speed, s.speed)
        self.step_length = s.speed * s.dt
        n_rows, n_lags = green.shape
        self.n_rows = n_rows
        self.n_lags = n_lags
        if weights is None:
            weights = (
                "mixed" if precision == "mixed"
                else default_weights(s.dt, s.fmax_hz, green.shape[1])
            )  # fmt: skip
        own = min(n_lags, max(1, round(tail_float32_after / s.dt)))
        splits = [own if d == 0.0 else 1 for _, d in green.keys]
        self.weights = weight_stack(green.matrices, s.dt, weights, splits, s.fmax_hz)
        self.lo = np.array([0], dtype=np.int64)
        self.hi = np.array([n_lags], dtype=np.int64)
        index = np.asarray(green.pair_index, dtype=np.int64)
        self._base = np.where(index >= 0, index * n_rows, -1)
        self._shift = np.asarray(green.pair_shift, dtype=np.int64)
        self._d64 = np.zeros((0, n_lags))

    def step_index(self, positions: Real) -> npt.NDArray[np.int64]:
        """Whole steps ``x / (V dt)`` of leading contact positions; refuse one off the grid."""
        k = np.asarray(positions, dtype=float) / self.step_length
        idx = np.round(k)
        bad = np.abs(k - idx) > 1e-6
        if bad.any():
            x = float(np.asarray(positions)[np.flatnonzero(bad)[0]])
            raise ValueError(
                f"position {x!r} m is not on the constant-speed step grid V dt = "
                f"{self.step_length:.6g} m of this Green matrix ({self.speed:g} m/s): "
                "a speed that changes needs a varying-speed row provider (speed_rows)"
            )
        return idx.astype(np.int64)

    def terms(self, xs: Real, first: int) -> tuple[npt.NDArray[np.int64], Real, Real]:
        """Rows ``(n + shift_ij) mod N_g`` of each pair's matrix, coefficient 1 (module docs)."""
        lead = xs[self.n_lags :]
        idx = self.step_index(lead)
        k = idx.size
        if k:
            step = np.diff(xs[self.n_lags - 1 :]) / self.step_length
            if np.any(np.abs(step - 1.0) > 1e-6):
                bad = int(np.flatnonzero(np.abs(step - 1.0) > 1e-6)[0])
                raise ValueError(
                    f"step {first + bad}: the contact moved {step[bad] * self.step_length:.6g} m, "
                    f"not V dt = {self.step_length:.6g} m ({self.speed:g} m/s): this Green "
                    "matrix is for one constant speed"
                )
        rows = (idx[:, None, None] + self._shift[None]) % self.n_rows + self._base[None]
        rows = np.where(self._base[None] >= 0, rows, -1)
        t_row = np.ascontiguousarray(rows[..., None], dtype=np.int64)
        return t_row, np.ones(t_row.shape), self._d64
