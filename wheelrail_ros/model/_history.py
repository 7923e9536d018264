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

from ._decimation import fit_block, make_decimate_green, normal_factor
from ._weights import (  # noqa: F401 - re-exported: the rows these sums take
    REPRESENTATIONS,
    SHAPED16_HEAD_S,
    SHAPED16_RANGE,
    WeightRows,
    decimated_rows,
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

    # numpy's error model: a division is the IEEE one (no ZeroDivisionError check). With
    # Python's, a function that divides (a law with a rate term) cannot be inlined and
    # costs ~30 ns a call instead of ~2; the kernels never divide by zero on purpose.
    def _jit(func):  # noqa: ANN001, ANN202
        return _njit(cache=True, nogil=True, error_model="numpy")(func)

    def _jit_sum(func):  # noqa: ANN001, ANN202
        # Reassociation lets the history sum vectorise; nothing else is relaxed.
        return _njit(
            cache=True, nogil=True, error_model="numpy", fastmath={"reassoc", "contract"}
        )(func)

    def _jit_inline(func):  # noqa: ANN001, ANN202
        # Inlined into its caller (no loop of its own to vectorise): saves a call's set-up.
        return _njit(cache=True, nogil=True, error_model="numpy", inline="always")(func)


    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only without numba

    def _jit(func):  # noqa: ANN001, ANN202
        return func

    _jit_sum = _jit_inline = _jit
    HAVE_NUMBA = False

Real = npt.NDArray[np.float64]

_shape_rows = _jit(shape_rows)
_weight_row = _jit(weight_row)
_conv_weights = _jit(make_weights(_weight_row))
_shape_green = _jit(make_shape_green(_shape_rows, _weight_row))
_fit_block = _jit_sum(fit_block)
_normal_factor = _jit(normal_factor)
_decimate_green = _jit(make_decimate_green(_weight_row, _normal_factor, _fit_block))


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
def history_part(weights: Real, x: Real, first: int, last: int, lag: int) -> float:
    """``sum_{first<=c<last} weights[c] x[c - lag]``, one row.

    A history sum over lags ``m >= 1`` takes the window (``x[m - 1]`` holds
    ``P_{n-m}``) and ``lag = 1``; a sum over coefficient columns its zero-based
    vector and ``lag = 0``. The weights may be float64, float32 or int16 (summed in
    float64). Written over zero-based views, which numba vectorises (an offset loop
    index runs 2-4x slower).
    """
    w = weights[first:last]
    xs = x[first - lag : last - lag]
    total = 0.0
    for k in range(w.size):
        total += np.float64(w[k]) * xs[k]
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
        total += history_part(head[row], window, lo, min(hi, s), 1)
    a = max(lo, s)
    b = min(hi, e)
    if b > a:
        if body.shape[1] > 0:
            total += scale[row] * history_part(body[row], window, a, b, 1)
        else:
            total += history_part(tail[row], window, a, b, 1)
    for m in range(max(lo, e), hi):
        total += last[row, m - e] * window[m - 1]
    return total


@_jit_sum
def _dot(a: npt.NDArray, x: Real) -> float:
    """``sum_k a[k] x[k]`` over ``a`` (float64 or float32, summed in float64)."""
    total = 0.0
    for k in range(a.size):
        total += np.float64(a[k]) * x[k]
    return total


@_jit
def history_decimated(
    head: Real,
    tail: npt.NDArray[np.float32],
    last: Real,
    row: int,
    first: int,
    window: Real,
    qwindow: Real,
) -> float:
    """Return the history sum of eq. (40) for ``"decimated"`` rows (:mod:`._decimation`).

    ``window[m - 1]`` holds ``P_{n-m}``, ``qwindow[k - 1]`` the filtered force
    ``Q_{n-kD}``: ``sum_{1<=m<H} head[row, m] P_{n-m} + sum_k c_k Q_{n-kD} +
    sum_j last[row, j] P_{n-(M-E+j)}``.
    """
    n_head = head.shape[1]
    n_last = last.shape[1]
    n_lags = window.size + 1
    total = history_part(head[row], window, 1, n_head, 1)
    total += _dot(tail[row], qwindow[first - 1 :])
    total += _dot(last[row], window[n_lags - 1 - n_last :])
    return total


# -- several rows over one window --------------------------------------------------------
# The rows are sliced inside these sums, from the whole array and the row numbers: views
# made by the caller and passed in cost ~70 ns a call (reference counts, arguments).
@_jit_sum
def _dot4(
    a: npt.NDArray, r0: int, r1: int, r2: int, r3: int, x: Real, first: int, last: int,
    lag: int,
) -> tuple[float, float, float, float]:  # fmt: skip
    """``sum_{first<=c<last} a[r_q, c] x[c - lag]`` for four rows, in one pass."""
    w0, w1, w2, w3 = a[r0, first:last], a[r1, first:last], a[r2, first:last], a[r3, first:last]
    xs = x[first - lag : last - lag]
    t0 = t1 = t2 = t3 = 0.0
    for k in range(xs.size):
        xk = xs[k]
        t0 += np.float64(w0[k]) * xk
        t1 += np.float64(w1[k]) * xk
        t2 += np.float64(w2[k]) * xk
        t3 += np.float64(w3[k]) * xk
    return t0, t1, t2, t3


@_jit_sum
def _dot2(
    a: npt.NDArray, r0: int, r1: int, x: Real, first: int, last: int, lag: int
) -> tuple[float, float]:
    """``sum_{first<=c<last} a[r_q, c] x[c - lag]`` for two rows, in one pass."""
    w0, w1 = a[r0, first:last], a[r1, first:last]
    xs = x[first - lag : last - lag]
    t0 = t1 = 0.0
    for k in range(xs.size):
        xk = xs[k]
        t0 += np.float64(w0[k]) * xk
        t1 += np.float64(w1[k]) * xk
    return t0, t1


@_jit_inline
def _part_rows(
    a: npt.NDArray, rows: npt.NDArray[np.int64], q: int, n: int, first: int, last: int,
    x: Real, lag: int, out: Real, scale: Real, scaled: bool,
) -> None:  # fmt: skip
    """``out[t] += c_t sum_{first<=c<last} a[rows[t], c] x[c - lag]`` for t = q .. q+n-1.

    ``c_t = scale[rows[t]]`` if ``scaled``, else 1. Rows are summed four, then two at
    a time in one pass over ``x``; ``x`` and ``lag`` as in :func:`history_part`.
    """
    t = q
    while t + 4 <= q + n:
        s0, s1, s2, s3 = _dot4(
            a, rows[t], rows[t + 1], rows[t + 2], rows[t + 3], x, first, last, lag
        )
        if scaled:
            s0 *= scale[rows[t]]
            s1 *= scale[rows[t + 1]]
            s2 *= scale[rows[t + 2]]
            s3 *= scale[rows[t + 3]]
        out[t] += s0
        out[t + 1] += s1
        out[t + 2] += s2
        out[t + 3] += s3
        t += 4
    if t + 2 <= q + n:
        s0, s1 = _dot2(a, rows[t], rows[t + 1], x, first, last, lag)
        if scaled:
            s0 *= scale[rows[t]]
            s1 *= scale[rows[t + 1]]
        out[t] += s0
        out[t + 1] += s1
        t += 2
    if t < q + n:
        s0 = history_part(a[rows[t]], x, first, last, lag)
        out[t] += scale[rows[t]] * s0 if scaled else s0


@_jit
def history_rows(
    head: Real,
    body: npt.NDArray[np.int16],
    scale: Real,
    tail: npt.NDArray[np.float32],
    last: Real,
    split: npt.NDArray[np.int64],
    rows: npt.NDArray[np.int64],
    starts: npt.NDArray[np.int64],
    lo: npt.NDArray[np.int64],
    hi: npt.NDArray[np.int64],
    n_groups: int,
    window: Real,
    out: Real,
) -> None:
    """``out[t] = sum_{lo_g<=m<hi_g, m>=1} w[rows[t], m] window[m-1]``, rows read together.

    :func:`history_range` for several rows of a :class:`WeightRows` stack over one
    window, in groups: group g is the rows ``t`` in ``starts[g] <= t < starts[g + 1]``
    over the lags ``lo[g] <= m < hi[g]`` (the N-wheel kernel: per source, the rows of
    every receiver and every interpolation term of each lag block). Each part of a
    group's rows (head, body or tail, last) is read together, with one pass over the
    window; consecutive rows with the same ``split`` are summed together. A group of
    one row is :func:`history_range`.
    """
    n_last = last.shape[1]
    n_lags = body.shape[1] if n_last > 0 else max(head.shape[1], body.shape[1], tail.shape[1])
    e = n_lags - n_last
    for g in range(n_groups):
        t0, t1 = starts[g], starts[g + 1]
        if t1 - t0 == 1:
            out[t0] = history_range(
                head, body, scale, tail, last, split, rows[t0], lo[g], hi[g], window
            )
            continue
        first = max(lo[g], 1)
        end = min(hi[g], n_lags)
        for t in range(t0, t1):
            out[t] = 0.0
        if end <= first:
            continue
        q = t0
        while q < t1:
            s = split[rows[q]]
            r = q + 1
            while r < t1 and split[rows[r]] == s:
                r += 1
            if min(end, s) > first:
                _part_rows(head, rows, q, r - q, first, min(end, s), window, 1, out, scale, False)
            a = max(first, s)
            b = min(end, e)
            if b > a:
                if body.shape[1] > 0:
                    _part_rows(body, rows, q, r - q, a, b, window, 1, out, scale, True)
                else:
                    _part_rows(tail, rows, q, r - q, a, b, window, 1, out, scale, False)
            for t in range(q, r):
                for m in range(max(first, e), end):
                    out[t] += last[rows[t], m - e] * window[m - 1]
            q = r


@_jit
def history_rows_decimated(
    head: Real,
    tail: npt.NDArray[np.float32],
    last: Real,
    scale: Real,
    rows: npt.NDArray[np.int64],
    starts: npt.NDArray[np.int64],
    lo: npt.NDArray[np.int64],
    hi: npt.NDArray[np.int64],
    n_groups: int,
    first: int,
    n_taps: int,
    decimation: int,
    window: Real,
    qwindow: Real,
    out: Real,
) -> None:
    """:func:`history_rows` for a ``"decimated"`` stack (:mod:`._decimation`).

    ``qwindow[k - 1]`` holds the filtered force ``Q_{n-kD}`` of the window's source.
    Over a lag range ``lo <= m < hi`` a row sums its float64 head and last lags in the
    range and the coefficients whose kernel is centred in it (lag ``k D + L // 2``):
    over the whole row, the history sum of eq. (40); ranges that tile the lags tile
    the sum.
    """
    n_head = head.shape[1]
    n_last = last.shape[1]
    n_coef = tail.shape[1]
    n_lags = window.size + 1
    e = n_lags - n_last
    half = n_taps // 2
    for g in range(n_groups):
        t0, t1 = starts[g], starts[g + 1]
        n = t1 - t0
        for t in range(t0, t1):
            out[t] = 0.0
        a, b = max(lo[g], 1), min(hi[g], n_head)
        if b > a:
            _part_rows(head, rows, t0, n, a, b, window, 1, out, scale, False)
        # ceil((lo - half) / D) .. ceil((hi - half) / D), as coefficient columns
        k0 = max(first, -((half - lo[g]) // decimation))
        k1 = min(first + n_coef, -((half - hi[g]) // decimation))
        if k1 > k0:  # column c of the coefficients against qwindow[first - 1 + c]
            _part_rows(tail, rows, t0, n, k0 - first, k1 - first, qwindow[first - 1 :], 0,
                       out, scale, False)  # fmt: skip
        a, b = max(lo[g], e), min(hi[g], n_lags)
        if b > a:  # column c of the last lags against window[e - 1 + c]
            _part_rows(last, rows, t0, n, a - e, b - e, window[e - 1 :], 0, out, scale, False)
