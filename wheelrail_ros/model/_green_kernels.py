"""Compiled kernels of the Green table: barycentric interpolation at node pairs.

See :mod:`wheelrail_ros.model.green_table`. The tables are indexed
``rail[p, m, a, b]`` (bay pair, lag, response node, load node) and
``sleeper[q - 1, m, b]``; a load outside the table gives NaN, which the caller
turns into a clear error.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

try:
    from numba import njit, prange

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only without numba
    HAVE_NUMBA = False

    def njit(*args, **kwargs):  # noqa: ANN002, ANN003, ANN201, D103
        if args and callable(args[0]):
            return args[0]
        return lambda func: func

    prange = range

Real = npt.NDArray[np.float64]
# Reassociation lets the small sums of the interpolation vectorise; nothing else is relaxed.
_FAST = {"reassoc", "contract"}
_SNAP = 1e-12  # relative round-off of a position at a sleeper


@njit(cache=True, nogil=True, fastmath=_FAST)
def _basis(x: float, nodes: Real, weights: Real, out: Real) -> None:
    """Barycentric Lagrange basis at x for the nodes (Chebyshev-Lobatto weights)."""
    n = nodes.size
    for a in range(n):
        if x == nodes[a]:
            for b in range(n):
                out[b] = 0.0
            out[a] = 1.0
            return
    total = 0.0
    for a in range(n):
        out[a] = weights[a] / (x - nodes[a])
        total += out[a]
    for a in range(n):
        out[a] /= total


@njit(cache=True, nogil=True)
def _reduce(x: float, xi: float, d: float) -> tuple[float, float, int]:
    """(x0, xi0, p): the response point in bay 0, the load ``p`` bays behind (xi <= x)."""
    # Positions within round-off of a sleeper go to the bay behind it, as integer
    # row/lag arithmetic would put them (g is continuous there; the table stays short).
    k = math.floor(x / d)
    x0 = x - k * d
    if x0 >= d * (1.0 - _SNAP):
        x0 = 0.0
        k += 1
    x0 = max(x0, 0.0)
    y = xi - k * d
    p = -math.floor(y / d)
    xi0 = y + p * d
    if xi0 >= d * (1.0 - _SNAP):
        xi0 = 0.0
        p -= 1
    return x0, max(xi0, 0.0), p


@njit(cache=True, nogil=True, fastmath=_FAST)
def _bilinear(table: Real, p: int, m: int, lx: Real, lxi: Real, u: Real) -> float:
    """``lx . table[p, m] . lxi``; the inner loop runs over b, unit stride, so it vectorises."""
    n = lx.size
    for b in range(n):
        u[b] = 0.0
    for a in range(n):
        la = lx[a]
        for b in range(n):
            u[b] += la * table[p, m, a, b]
    total = 0.0
    for b in range(n):
        total += u[b] * lxi[b]
    return total


@njit(cache=True, nogil=True)
def _xi_basis(
    x0: float, xi0: float, p: int, nodes: Real, weights: Real, d: float, lxi: Real
) -> None:
    if p == 0:  # triangle nodes (x0, s) with xi0 = s x0
        s = xi0 / x0 if x0 > 0.0 else 0.0
        _basis(min(max(s, 0.0), 1.0) * d, nodes, weights, lxi)
    else:
        _basis(xi0, nodes, weights, lxi)


@njit(cache=True, nogil=True)
def _rail_entry(
    table: Real, nodes: Real, weights: Real, d: float, x: float, xi: float, m: int,
    lx: Real, lxi: Real, u: Real,
) -> float:  # fmt: skip
    """g_w(x, xi, m dt) from the node table; NaN when the load is beyond the table."""
    if xi > x:  # reciprocity: the response point is the one ahead
        x, xi = xi, x
    x0, xi0, p = _reduce(x, xi, d)
    if p >= table.shape[0]:
        return math.nan
    _basis(x0, nodes, weights, lx)
    _xi_basis(x0, xi0, p, nodes, weights, d, lxi)
    return _bilinear(table, p, m, lx, lxi, u)


@njit(cache=True, nogil=True)
def _sleeper_entry(
    table: Real, nodes: Real, weights: Real, d: float, xs: float, xi: float, m: int,
    lxi: Real,
) -> float:  # fmt: skip
    """Return the sleeper at xs per impulse at xi, m dt earlier; NaN beyond the table."""
    y = xi - xs
    if y > 0.0:  # mirror: the track is symmetric about a sleeper
        y = -y
    q = max(1, math.ceil(-y / d - _SNAP))
    u = y + q * d
    if q > table.shape[0]:
        return math.nan
    _basis(min(max(u, 0.0), d), nodes, weights, lxi)
    total = 0.0
    for b in range(nodes.size):
        total += table[q - 1, m, b] * lxi[b]
    return total


@njit(cache=True, nogil=True, parallel=True)
def _rail_points(table, nodes, weights, d, x, xi, lag, out):  # noqa: ANN001, ANN202
    n = nodes.size
    for e in prange(x.size):
        lx = np.empty(n)
        lxi = np.empty(n)
        u = np.empty(n)
        out[e] = _rail_entry(table, nodes, weights, d, x[e], xi[e], lag[e], lx, lxi, u)


@njit(cache=True, nogil=True, parallel=True)
def _sleeper_points(table, nodes, weights, d, xs, xi, lag, out):  # noqa: ANN001, ANN202
    n = nodes.size
    for e in prange(xs.size):
        lxi = np.empty(n)
        out[e] = _sleeper_entry(table, nodes, weights, d, xs[e], xi[e], lag[e], lxi)


@njit(cache=True, nogil=True, parallel=True)
def _rail_rows(table, nodes, weights, d, positions, offset, step, out):  # noqa: ANN001, ANN202
    n = nodes.size
    n_rows, n_lags = out.shape
    # Each row's own basis, for the loads behind it (the usual case).
    row_lx = np.empty((n_rows, n))
    for r in range(n_rows):
        x0, _, _ = _reduce(positions[r], positions[r], d)
        _basis(x0, nodes, weights, row_lx[r])
    # Lag outermost: the node table of one lag (2 KB) serves every row.
    for m in prange(n_lags):
        lx = np.empty(n)
        lxi = np.empty(n)
        u = np.empty(n)
        for r in range(n_rows):
            x = positions[r]
            xi = x - offset - step * m
            if xi > x:
                out[r, m] = _rail_entry(table, nodes, weights, d, x, xi, m, lx, lxi, u)
                continue
            x0, xi0, p = _reduce(x, xi, d)
            if p >= table.shape[0]:
                out[r, m] = math.nan
                continue
            _xi_basis(x0, xi0, p, nodes, weights, d, lxi)
            out[r, m] = _bilinear(table, p, m, row_lx[r], lxi, u)


@njit(cache=True, nogil=True, parallel=True)
def _sleeper_rows(table, nodes, weights, d, positions, offset, step, out):  # noqa: ANN001, ANN202
    n = nodes.size
    n_rows, n_lags = out.shape
    for m in prange(n_lags):
        lxi = np.empty(n)
        for r in range(n_rows):
            x = positions[r]
            xs = math.floor(x / d + 0.5 + 1e-9) * d  # the nearest sleeper (ties: ahead)
            out[r, m] = _sleeper_entry(table, nodes, weights, d, xs, x - offset - step * m, m, lxi)


# --------------------------------------------------------------------- the Filon matrix


@njit(cache=True, nogil=True, parallel=True)
def _filon_rows(omega, t, coef, n_fft, cos_table, sin_table, sub, upper, inv_diag, z, scale, out):  # noqa: ANN001, ANN202, E501
    """Rows ``out[m]`` of the Filon matrix (:func:`~wheelrail_ros.model.impulse.filon_matrix`).

    Per lag m: the real knot weights ``wf`` and curvature weights ``wm`` (``coef[m]``
    holds ``a0, a1, b0, b1``, real and imaginary; the phase ``omega_k t_m`` is
    ``2 pi (k m mod N) / N`` from the tables when ``n_fft = N > 0``, else computed);
    then ``y = A^-T wm`` (the spline system: a tridiagonal T by its factors ``sub``,
    ``upper``, ``inv_diag``, plus the not-a-knot corner by Sherman-Morrison with
    ``z = T^-1 e_{n-3}``) and ``out[m] = (2/pi) (wf + scale D^T y)``.
    """
    n = omega.size
    two_pi = 2.0 / math.pi
    for m in prange(t.size):
        a0r, a0i, a1r, a1i = coef[m, 0], coef[m, 1], coef[m, 2], coef[m, 3]
        b0r, b0i, b1r, b1i = coef[m, 4], coef[m, 5], coef[m, 6], coef[m, 7]
        wf = out[m]
        wm = np.zeros(n)
        for k in range(n):
            wf[k] = 0.0
        step = m % n_fft if n_fft > 0 else 0
        j = 0
        for k in range(n - 1):
            if n_fft > 0:
                c = cos_table[j]
                s = sin_table[j]
                j += step
                if j >= n_fft:
                    j -= n_fft
            else:
                c = math.cos(omega[k] * t[m])
                s = math.sin(omega[k] * t[m])
            wf[k] += c * a0r - s * a0i
            wf[k + 1] += c * a1r - s * a1i
            wm[k] += c * b0r - s * b0i
            wm[k + 1] += c * b1r - s * b1i
        # T y = wm: forward then back substitution (Thomas, factors precomputed).
        wm[0] *= inv_diag[0]
        for i in range(1, n):
            wm[i] = (wm[i] - sub[i] * wm[i - 1]) * inv_diag[i]
        for i in range(n - 2, -1, -1):
            wm[i] -= upper[i] * wm[i + 1]
        corner = wm[n - 1] / (1.0 + z[n - 1])
        for i in range(n):
            wm[i] -= corner * z[i]
        # D^T y: row 0 of D is (-1, 1) (zero slope at 0), rows 1..n-2 (1, -2, 1), row n-1 0.
        wf[0] -= scale * wm[0]
        wf[1] += scale * wm[0]
        for i in range(1, n - 1):
            v = scale * wm[i]
            wf[i - 1] += v
            wf[i] -= 2.0 * v
            wf[i + 1] += v
        for k in range(n):
            wf[k] *= two_pi
