"""Compiled rows between the wheels and the defect sleepers (:mod:`~.defect_rows`).

Per step of a chunk and per (wheel i, defect source s) pair in the zone of
influence, two weight rows of eq. (40) (the stepper's convolution weights):

* wheel i <- source s: the rail at the wheel's present position per impulse of
  the source, by reciprocity the source's receiver per impulse on the rail at
  the wheel: the 1-D table at one position for every lag;
* source s <- wheel i: the source's receiver per impulse on the rail at the
  wheel's past positions, lag m at the position of m steps ago.

A source on sleeper ``k_s`` combines the two 1-D tables (:func:`~.defect_sources.
sleeper_tables`): the sleeper's (a ballast force) or the rail's minus the sleeper's
(a pad pair). Every defect unknown is stored upward (force and receiver negated,
so that the stepper's gap law switches the right way), so both rows are negated.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ._green_kernels import _basis
from ._stepper_kernel import _jit, _jit_sum

Real = npt.NDArray[np.float64]
_SNAP = 1e-12  # as the Green table's kernels: a position at a sleeper within round-off


@_jit
def _bay_basis(x: float, nodes: Real, weights: Real, d: float, lout: Real, cout: Real) -> None:
    """Bases of a position for the 1-D sleeper tables: behind (0) and ahead of (1) a sleeper.

    For a sleeper ``k_s`` at or ahead of x the load is ``q = k_s + c_0`` bays behind it at
    ``u_0 = x + c_0 d`` in its bay; for a sleeper behind x, mirrored, ``q = c_1 - k_s``
    bays at ``u_1 = c_1 d - x`` (the track is symmetric about a sleeper). The bases
    (``lout[v]``) do not depend on the sleeper, so one per position serves them all.
    """
    c0 = math.ceil(-x / d - _SNAP)
    c1 = math.ceil(x / d - _SNAP)
    cout[0] = c0
    cout[1] = c1
    _basis(min(max(x + c0 * d, 0.0), d), nodes, weights, lout[0])
    _basis(min(max(c1 * d - x, 0.0), d), nodes, weights, lout[1])


@_jit
def _combo(
    rail1: Real, sl1: Real, kind: int, m: int, x: float, xs: float, ks: int, lbuf: Real,
    cbuf: Real, i: int, p: int,
) -> float:  # fmt: skip
    """Return the source's combination of the 1-D tables at lag m for a load at x.

    Kind 0 (ballast): the sleeper; kind 1 (pad): the rail minus the sleeper. The
    position's basis is ``lbuf[i, p]`` (indexed, not sliced: a view per lag would cost
    more than the sum).
    """
    v = 0 if x <= xs else 1
    q = ks + int(cbuf[i, p, 0]) if v == 0 else int(cbuf[i, p, 1]) - ks
    n = lbuf.shape[3]
    if q < 1:  # the load at the sleeper itself (within round-off)
        g = sl1[0, m, n - 1]
        return rail1[0, m, n - 1] - g if kind == 1 else g
    if q > sl1.shape[0]:
        return math.nan
    g = 0.0
    if kind == 1:
        for c in range(n):
            g += (rail1[q - 1, m, c] - sl1[q - 1, m, c]) * lbuf[i, p, v, c]
        return g
    for c in range(n):
        g += sl1[q - 1, m, c] * lbuf[i, p, v, c]
    return g


@_jit
def _weights_into(row: Real, dt: float, out: Real) -> None:
    """``out = -convolution_weights(row)`` (the stepper's weights of eq. (40), negated)."""
    n = row.size
    c = -dt / 6.0
    out[0] = c * (2.0 * row[0] + row[1])
    for m in range(1, n - 1):
        out[m] = c * (row[m - 1] + 4.0 * row[m] + row[m + 1])
    out[n - 1] = c * (2.0 * row[n - 1] + row[n - 2])


@_jit_sum
def _dot_rows(rail1: Real, sl1: Real, kind: int, q: int, basis: Real, row: Real) -> None:
    """``row[m] = table[q, m] . basis`` for every lag (the sleeper's, or the rail's minus it)."""
    for m in range(row.size):
        g = 0.0
        if kind == 1:
            for c in range(basis.size):
                g += (rail1[q, m, c] - sl1[q, m, c]) * basis[c]
        else:
            for c in range(basis.size):
                g += sl1[q, m, c] * basis[c]
        row[m] = g


@_jit_sum
def _dynamic_rows(
    xs: Real, n_lags: int, offsets: Real, spos: Real, src_sl: npt.NDArray[np.int64],
    src_kind: npt.NDArray[np.int64], rail1: Real, sl1: Real, nodes: Real, weights: Real,
    d: float, zone: float, dt: float, first_row: int, t_row: npt.NDArray[np.int64],
    t_coef: Real, slots: npt.NDArray[np.int64], d64: Real, lbuf: Real, cbuf: Real, row: Real,
) -> int:  # fmt: skip
    """Fill the wheel <-> source rows of a chunk into ``d64`` and their terms; return the count.

    ``xs`` as :meth:`~.defect_rows.DefectRows.terms` (the leading contact point, the
    ``n_lags`` positions before the chunk first); wheel i is ``offsets[i]`` behind.
    Row r of ``d64`` gets stack number ``first_row + r`` in every slot of ``slots``
    (they tile the lags) of ``t_row``/``t_coef``, pairs (i, N + s) and (N + s, i).
    ``lbuf`` (N, len(xs), 2, nodes) and ``cbuf`` (N, len(xs), 2) are scratch for the
    positions' bases. Returns the number of rows, or -1 if a row is not finite (a
    load beyond the tables' reach: the caller raises).
    """
    n_wheels = offsets.size
    n_src = src_sl.size
    n_steps = xs.size - n_lags
    nq = sl1.shape[0]
    nn = nodes.size
    count = 0
    for i in range(n_wheels):
        for p in range(xs.size):
            _bay_basis(xs[p] - offsets[i], nodes, weights, d, lbuf[i, p], cbuf[i, p])
    for k in range(n_steps):
        now = n_lags + k
        for i in range(n_wheels):
            x = xs[now] - offsets[i]
            for s in range(n_src):
                xs_ = spos[src_sl[s]]
                ks = round(xs_ / d)
                kind = src_kind[s]
                if abs(x - xs_) <= zone:  # wheel i <- source s: one position, every lag
                    v = 0 if x <= xs_ else 1
                    q = ks + int(cbuf[i, now, 0]) if v == 0 else int(cbuf[i, now, 1]) - ks
                    if q < 1 or q > nq:
                        for m in range(n_lags):
                            row[m] = _combo(rail1, sl1, kind, m, x, xs_, ks, lbuf, cbuf, i, now)
                    else:
                        _dot_rows(rail1, sl1, kind, q - 1, lbuf[i, now, v], row)
                    for m in range(n_lags):
                        if not math.isfinite(row[m]):
                            return -1
                    _weights_into(row, dt, d64[count])
                    for slot in slots:
                        t_row[k, i, n_wheels + s, slot] = first_row + count
                        t_coef[k, i, n_wheels + s, slot] = 1.0
                    count += 1
                near = False
                for m in range(n_lags):  # source s <- wheel i: the wheel's past positions
                    p = now - m
                    xp = xs[p] - offsets[i]
                    if abs(xp - xs_) > zone:
                        row[m] = 0.0
                        continue
                    near = True
                    v = 0 if xp <= xs_ else 1
                    q = ks + int(cbuf[i, p, 0]) if v == 0 else int(cbuf[i, p, 1]) - ks
                    if q < 1 or q > nq:
                        row[m] = _combo(rail1, sl1, kind, m, xp, xs_, ks, lbuf, cbuf, i, p)
                        continue
                    g = 0.0  # _combo written out: this is the hot loop
                    if kind == 1:
                        for c in range(nn):
                            g += (rail1[q - 1, m, c] - sl1[q - 1, m, c]) * lbuf[i, p, v, c]
                    else:
                        for c in range(nn):
                            g += sl1[q - 1, m, c] * lbuf[i, p, v, c]
                    row[m] = g
                if near:
                    for m in range(n_lags):
                        if not math.isfinite(row[m]):
                            return -1
                    _weights_into(row, dt, d64[count])
                    for slot in slots:
                        t_row[k, n_wheels + s, i, slot] = first_row + count
                        t_coef[k, n_wheels + s, i, slot] = 1.0
                    count += 1
    return count
