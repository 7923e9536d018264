"""The history sums of eq. (40), shared by the one-wheel and the N-wheel kernels.

Per step, a receiver's rail deflection needs the known part of the convolution,
``b_n = sum_{m>=1} w[r, m] P_{n-m}``, for one weight row ``r`` per source. A
matrix of weight rows is held as :class:`WeightRows`, in one of three
representations (``REPRESENTATIONS``):

``"exact"``
    every weight a float64;
``"mixed"``
    a float64 head and a float32 tail (the FMU's ``precision="mixed"``);
``"shaped16"`` (the fast option of the steppers)
    the lags below 3.2 ms (the peak of the row) and the last two lags in float64;
    the lags between as 16-bit integers times a per-row power of two, rounded with
    second-order error feedback along the lags (:func:`shaped16_rows`). The
    rounding error of the sum then multiplies the *second difference* of the
    force history, not the force itself: a default row streams 8.8 kB instead of
    32 kB, and the contact force stays within a few 1e-7 of the exact weights
    (``bench/run_all.py`` measures it, ``test/test_stepper.py`` holds it).

One sum, :func:`history_range` (any lag range of any row), serves every
representation and both kernels. The rows themselves are built in :mod:`._weights`
(re-exported here). The numba decorators live here, so that both kernels compile
the same way.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ._weights import (  # noqa: F401 - re-exported: the rows these sums take
    REPRESENTATIONS,
    SHAPED16_HEAD_S,
    SHAPED16_RANGE,
    WeightRows,
    exact_from_green,
    exact_rows,
    make_shape_green,
    make_weights,
    mixed_rows,
    shape_rows,
    shaped16_from_green,
    shaped16_head,
    shaped16_rows,
    stack_rows,
    weight_row,
    weight_rows,
)

try:  # numba compiles the step loops; without it the same code runs as Python.
    from numba import njit as _njit

    def _jit(func):  # noqa: ANN001, ANN202
        return _njit(cache=True, nogil=True)(func)

    def _jit_sum(func):  # noqa: ANN001, ANN202
        # Reassociation lets the history sum vectorise; nothing else is relaxed.
        return _njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})(func)

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only without numba

    def _jit(func):  # noqa: ANN001, ANN202
        return func

    _jit_sum = _jit
    HAVE_NUMBA = False

Real = npt.NDArray[np.float64]

_shape_rows = _jit(shape_rows)
_weight_row = _jit(weight_row)
_conv_weights = _jit(make_weights(_weight_row))
_shape_green = _jit(make_shape_green(_shape_rows, _weight_row))


# -- the sums ----------------------------------------------------------------------------
@_jit_sum
def history(weights: Real, window: Real) -> float:
    """``sum_{m>=1} weights[m] window[m-1]``: the known part of eq. (40), one exact row."""
    w = weights[1:]
    total = 0.0
    for k in range(w.size):
        total += w[k] * window[k]
    return total


@_jit_sum
def history_part(weights: Real, window: Real, first: int, last: int) -> float:
    """``sum_{first<=m<last} weights[m] window[m-1]`` (``first >= 1``), one row.

    The weights may be float64, float32 or int16 (summed in float64). Written over
    zero-based views, which numba vectorises (an offset loop index runs 2-4x slower).
    """
    w = weights[first:last]
    x = window[first - 1 : last - 1]
    total = 0.0
    for k in range(w.size):
        total += np.float64(w[k]) * x[k]
    return total


@_jit
def history_range(
    head: Real,
    body: npt.NDArray[np.int16],
    scale: Real,
    tail: npt.NDArray[np.float32],
    last: Real,
    split: npt.NDArray[np.int64],
    row: int,
    lo: int,
    hi: int,
    window: Real,
) -> float:
    """``sum_{lo<=m<hi, m>=1} w[row, m] window[m-1]`` for :class:`WeightRows` arrays.

    Any representation; ``window[m - 1]`` holds ``P_{n-m}``. Over the whole row
    (``lo = 0``, ``hi = n_lags``) this is the history sum of eq. (40).
    """
    n_last = last.shape[1]
    n_lags = body.shape[1] if n_last > 0 else max(head.shape[1], body.shape[1], tail.shape[1])
    lo = max(lo, 1)
    hi = min(hi, n_lags)
    s = split[row]
    e = n_lags - n_last
    total = 0.0
    if min(hi, s) > lo:
        total += history_part(head[row], window, lo, min(hi, s))
    a = max(lo, s)
    b = min(hi, e)
    if b > a:
        if body.shape[1] > 0:
            total += scale[row] * history_part(body[row], window, a, b)
        else:
            total += history_part(tail[row], window, a, b)
    for m in range(max(lo, e), hi):
        total += last[row, m - e] * window[m - 1]
    return total
