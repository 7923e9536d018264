"""Weight rows ``"decimated"``: the band-limited part of each row on a coarser grid.

The track's Green functions are band-limited below ``fmax_hz`` (2872 Hz by
default), while the step samples them at ``1 / dt`` (40 kHz). Past a head of
3.2 ms, a weight row is represented by float32 coefficients ``c_k`` on a grid ``D``
steps apart, interpolated by one fixed low-pass kernel ``h`` of ``L`` taps:

    w~[m] = sum_k c_k h[m - k D]

so that the history sum of eq. (40) over those lags is
``sum_k c_k Q_{n - k D}``, with ``Q_j = sum_i h[i] P_{j - i}`` the force history
filtered once per step. A row then streams ``K ~ M / D`` float32 coefficients
instead of ``M`` weights (5.3 KiB per step instead of 8.6 KiB in ``"shaped16"`` for
the default matrix, D = 4).

Layout of a row of ``M`` lags (the :class:`~._weights.WeightRows` fields):

- ``head`` (float64, ``H`` lags, H = 3.2 ms / dt): ``w[0]`` (the compliance of the
  unknown force, exact) and ``w[m] - w~[m]`` for ``1 <= m < H``;
- ``tail`` (float32, ``K`` columns): ``c_k``, ``k = first .. first + K - 1``;
- ``last`` (float64, ``E = L`` lags): ``w[m] - w~[m]`` for ``M - E <= m < M``.

The represented weights are therefore exact below ``H`` and from ``M - E`` on, and
``w~`` between. The coefficients are the least-squares fit of ``w`` over the lags
``H <= m < M - E`` (a banded normal system with a small ridge, the same for every
row, solved once by banded Cholesky), rounded to float32; ``w~`` is evaluated
from the rounded values. Against the exact weights, the contact force of the
default track differs by 1.0e-7 over a 12 um / 60 mm corrugation and 4.3e-8 over
a 1.5 mm x 120 mm wheel flat that lifts the wheel (40000 steps;
``test/test_decimated.py`` holds a bound on a coarser matrix).

``D = floor(1 / (3.4 fmax dt))``: the grid's Nyquist frequency ``1 / (2 D dt)`` is at
least 1.7 ``fmax``, room for the kernel's transition band. ``h`` is a Kaiser-windowed
(beta 10) sinc of ``L = 16 D`` taps cut off at ``1 / (2 D dt)``, scaled to a gain of
``D``. The scheme applies when ``D >= 2`` and the row has room for it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

Real = npt.NDArray[np.float64]

DECIMATION_RATIO = 3.4
"""``D = floor(1 / (DECIMATION_RATIO fmax dt))``."""
TAPS_PER_DECIMATION = 16
KAISER_BETA = 10.0
RIDGE = 1e-9
"""Ridge of the least-squares fit, relative to the mean diagonal of the normal matrix."""


def decimation_factor(dt: float, fmax_hz: float) -> int:
    """Grid spacing ``D`` (steps) of the coefficients for the step ``dt`` (s), band ``fmax_hz``."""
    if not (dt > 0.0 and fmax_hz > 0.0):
        return 1
    return max(1, math.floor(1.0 / (DECIMATION_RATIO * fmax_hz * dt) + 1e-9))


def interpolation_kernel(decimation: int) -> Real:
    """Return the kernel ``h`` (``16 D`` taps): a Kaiser-windowed sinc, cut-off 1/(2D), gain D."""
    n_taps = TAPS_PER_DECIMATION * decimation
    n = np.arange(n_taps) - 0.5 * (n_taps - 1)
    cutoff = 0.5 / decimation  # cycles per step
    h = 2.0 * cutoff * np.sinc(2.0 * cutoff * n) * np.kaiser(n_taps, KAISER_BETA)
    return h * (decimation / h.sum())


def layout(n_lags: int, head: int, decimation: int) -> tuple[int, int] | None:
    """``(first, n_coef)`` for rows of ``n_lags`` lags, or None if the scheme does not fit.

    Coefficient ``k`` covers the lags ``k D .. k D + L - 1``; ``first`` is the first
    whose support reaches lag ``head``, the last the one whose support ends at or
    before lag ``n_lags - 1``.
    """
    n_taps = TAPS_PER_DECIMATION * decimation
    if decimation < 2:
        return None
    first = max(1, -(-(head - n_taps + 1) // decimation))
    last = (n_lags - n_taps) // decimation
    # At least four kernels' worth of fitted lags between the head and the last lags.
    if n_lags - n_taps - head < 4 * n_taps or last < first:
        return None
    return first, last - first + 1


def fit_block(wt: Real, band: Real, h: Real, d: int, first: int, lo: int, hi: int,
              ct: Real) -> None:  # fmt: skip
    """Least-squares coefficients ``ct`` (K x B) of a block of weight rows ``wt`` (M x B).

    ``band`` is the banded Cholesky factor of the normal matrix (:func:`normal_factor`);
    the rows of the block are innermost, so every loop runs over independent rows.
    """
    n_coef, block = ct.shape
    n_taps = h.size
    bw = band.shape[0] - 1
    for j in range(n_coef):  # right-hand side A^T w
        kj = (first + j) * d
        for i in range(block):
            ct[j, i] = 0.0
        for m in range(max(lo, kj), min(hi, kj + n_taps)):
            hm = h[m - kj]
            for i in range(block):
                ct[j, i] += hm * wt[m, i]
    for j in range(n_coef):  # L y = rhs
        for p in range(1, min(bw, j) + 1):
            lp = band[p, j - p]
            for i in range(block):
                ct[j, i] -= lp * ct[j - p, i]
        for i in range(block):
            ct[j, i] /= band[0, j]
    for j in range(n_coef - 1, -1, -1):  # L^T c = y
        for q in range(1, min(bw, n_coef - 1 - j) + 1):
            lq = band[q, j]
            for i in range(block):
                ct[j, i] -= lq * ct[j + q, i]
        for i in range(block):
            ct[j, i] /= band[0, j]


def normal_factor(h: Real, d: int, first: int, n_coef: int, lo: int, hi: int,
                  ridge: float) -> Real:  # fmt: skip
    """Banded Cholesky factor ``band[q, j] = L[j + q, j]`` of the fit's normal matrix.

    The normal matrix is ``A^T A + lambda I`` with ``A[m, j] = h[m - (first + j) D]``
    over the lags ``lo <= m < hi`` and ``lambda = ridge * mean(diag(A^T A))``.
    """
    n_taps = h.size
    bw = (n_taps - 1) // d
    band = np.zeros((bw + 1, n_coef))
    for j in range(n_coef):
        kj = (first + j) * d
        for q in range(min(bw + 1, n_coef - j)):
            kq = (first + j + q) * d
            total = 0.0
            for m in range(max(lo, kq), min(hi, kj + n_taps)):
                total += h[m - kj] * h[m - kq]
            band[q, j] = total
    mean = 0.0
    for j in range(n_coef):
        mean += band[0, j]
    lam = ridge * mean / n_coef
    for j in range(n_coef):
        band[0, j] += lam
    for j in range(n_coef):
        s = band[0, j]
        for p in range(1, min(bw, j) + 1):
            s -= band[p, j - p] * band[p, j - p]
        diag = math.sqrt(s)
        band[0, j] = diag
        for q in range(1, min(bw, n_coef - 1 - j) + 1):
            s = band[q, j]
            for p in range(1, min(bw - q, j) + 1):
                s -= band[q + p, j - p] * band[p, j - p]
            band[q, j] = s / diag
    return band


def make_decimate_green(weight_row_compiled, normal_factor_compiled, fit_block_compiled):  # noqa: ANN001, ANN201
    """Return the fit of ``"decimated"`` rows, straight from Green rows, for a compiler.

    ``decimate_green(green, dt, from_green, h, decimation, first, ridge, head, coef,
    last)`` fills ``head`` (R, H), ``coef`` (R, K) float32 and ``last`` (R, E): the
    rows of ``green`` are first made convolution weights with ``weight_row_compiled``
    (if ``from_green``; else they are the weights already), a block of rows at a time.
    The fit itself (``fit_block_compiled``) may be compiled with reassociation; the
    conversion may not (it is bit for bit the numpy one).
    """

    def decimate_green(green, dt, from_green, h, d, first, ridge, head, coef, last):  # noqa: ANN001, ANN202, PLR0913
        n_rows, n_lags = green.shape
        n_taps = h.size
        n_head = head.shape[1]
        n_coef = coef.shape[1]
        n_last = last.shape[1]
        lo, hi = n_head, n_lags - n_last
        band = normal_factor_compiled(h, d, first, n_coef, lo, hi, ridge)
        block = 16
        w = np.empty(n_lags)
        wt = np.zeros((n_lags, block))
        ct = np.empty((n_coef, block))
        for r0 in range(0, n_rows, block):
            nb = min(block, n_rows - r0)
            for i in range(nb):
                if from_green:
                    weight_row_compiled(green[r0 + i], dt, w)
                else:
                    for m in range(n_lags):
                        w[m] = green[r0 + i, m]
                for m in range(n_lags):
                    wt[m, i] = w[m]
            fit_block_compiled(wt, band, h, d, first, lo, hi, ct)
            for i in range(nb):
                r = r0 + i
                for j in range(n_coef):
                    coef[r, j] = np.float32(ct[j, i])
                for m in range(n_head):
                    head[r, m] = wt[m, i]
                for j in range(n_last):
                    last[r, j] = wt[hi + j, i]
                # Less w~ (from the float32 values) where it reaches the exact lags.
                for j in range(n_coef):
                    kj = (first + j) * d
                    if kj >= lo and kj + n_taps <= hi:
                        continue
                    cj = np.float64(coef[r, j])
                    for m in range(kj, min(lo, kj + n_taps)):
                        head[r, m] -= cj * h[m - kj]
                    for m in range(max(hi, kj), kj + n_taps):
                        last[r, m - hi] -= cj * h[m - kj]

    return decimate_green


def represented(head: Real, coef: npt.NDArray[np.float32], last: Real, h: Real, d: int,
                first: int, n_lags: int) -> Real:  # fmt: skip
    """Return the float64 weights (rows x ``n_lags``) that ``"decimated"`` arrays represent."""
    n_rows, n_head = head.shape
    n_taps, n_last = h.size, last.shape[1]
    wt = np.zeros((n_rows, n_lags + n_taps))
    c = coef.astype(np.float64)
    for j in range(coef.shape[1]):
        k = (first + j) * d
        wt[:, k : k + n_taps] += c[:, j : j + 1] * h
    w = wt[:, :n_lags]
    w[:, :n_head] += head
    w[:, 0] = head[:, 0]
    w[:, n_lags - n_last :] += last
    return np.ascontiguousarray(w)


def q_rings(buf: Real, ring_head: int, steps: int, h: Real, d: int, n_ring: int) -> Real:
    """Return the filtered-force rings of one source of a ``"decimated"`` stepper.

    ``buf[ring_head + a]`` holds ``P_{steps - a}`` (``a < buf.size // 2``). Ring ``p``
    holds ``Q_j`` for the steps ``j = p (mod D)``, newest first: ``qbuf[p, i] =
    qbuf[p, i + n_ring] = Q_{j_p - i D}``, ``j_p`` the last such step up to ``steps``
    (with every ring's head at 0). ``Q_j = sum_i h[i] P_{j - i}``.
    """
    n_taps = h.size
    qbuf = np.zeros((d, 2 * n_ring))
    for p in range(d):
        back = (steps - p) % d  # steps - j_p
        a = back + d * np.arange(n_ring)[:, None] + np.arange(n_taps)[None, :]
        q = buf[ring_head + a] @ h
        qbuf[p, :n_ring] = q
        qbuf[p, n_ring:] = q
    return qbuf


def source_rings(rows: Any, buf: Real, n_sources: int, ring_head: int, steps: int) -> tuple:
    """Return ``(kernel, first, qbuf, qhead)``, the kernels' arguments for ``rows``.

    ``buf`` holds the sources' force rings one after the other (each of ``2 N_t``);
    ``qbuf`` is (sources, D, 2 K_r), built by :func:`q_rings`. Rows of another
    representation get empty arguments, which the kernels do not read.
    """
    if rows.decimation <= 1:
        return np.zeros(0), 0, np.zeros((n_sources, 1, 2)), np.zeros(1, dtype=np.int64)
    size = buf.size // n_sources
    n_ring = rows.first + rows.tail.shape[1] - 1
    qbuf = np.stack([q_rings(buf[size * j : size * (j + 1)], ring_head, steps, rows.kernel,
                             rows.decimation, n_ring) for j in range(n_sources)])  # fmt: skip
    return rows.kernel, rows.first, qbuf, np.zeros(rows.decimation, dtype=np.int64)


def restored_rings(state: Any, current: tuple | None) -> tuple | None:
    """Return the kernels' arguments with a saved ``state``'s rings, or None if it has none."""
    rings = getattr(state, "rings", None)
    if current is None or rings is None or rings.shape != current[2].shape:
        return None
    return current[0], current[1], rings.copy(), state.ring_heads.copy()
