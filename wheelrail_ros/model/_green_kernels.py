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
    hit = -1
    for a in range(n):  # no early exit: the loop vectorises
        if x == nodes[a]:
            hit = a
    if hit >= 0:
        for b in range(n):
            out[b] = 0.0
        out[hit] = 1.0
        return
    total = 0.0
    for a in range(n):
        v = weights[a] / (x - nodes[a])
        out[a] = v
        total += v
    inv = 1.0 / total
    for a in range(n):
        out[a] *= inv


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


@njit(cache=True, nogil=True, fastmath=_FAST)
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
    row = table[q - 1, m]
    total = 0.0
    for b in range(nodes.size):
        total += row[b] * lxi[b]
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


@njit(cache=True, nogil=True, parallel=True, fastmath=_FAST)
def _rail_rows(table, nodes, weights, d, positions, offset, step, grid, out):  # noqa: ANN001, ANN202
    """``out[r, m] = g_w(x_r, x_r - offset - step m, m dt)`` from the node table.

    Per lag m, every entry is a bilinear form ``l_resp . table[p, m] . l_load`` in
    which one side is the row's own basis (its position in the bay: the response
    for a load behind, the load for a load ahead by reciprocity). For a run of
    rows with the same pair and side, ``table[p, m]`` times the rows' bases is
    one loop over the rows (it vectorises); each entry then needs only its other
    basis (the load's offset in its bay, or the triangle coordinate) and a dot
    product. With ``grid`` (rows ``step`` apart) the load of entry (r, m) is the
    load of (r - 1, m - 1): its basis is reused when the offsets agree. Loads
    ahead in the same bay take the pointwise route.
    """
    n = nodes.size
    n_rows, n_lags = out.shape
    row_basis = np.empty((n, n_rows))  # row r's basis, transposed: runs of rows are contiguous
    tmp = np.empty(n)
    for r in range(n_rows):
        x0, _, _ = _reduce(positions[r], positions[r], d)
        _basis(x0, nodes, weights, tmp)
        for a in range(n):
            row_basis[a, r] = tmp[a]
    n_chunks = min(n_lags, 64)  # scratch per chunk of lags, not per lag (large mallocs are mmaps)
    for chunk in prange(n_chunks):
        lo = chunk * n_lags // n_chunks
        hi = (chunk + 1) * n_lags // n_chunks
        kind = np.empty(n_rows, dtype=np.int64)  # 2 p + side; -1 pointwise, -2 beyond
        # Stored by diagonal s = r + hi - 1 - m: entry (r, m) finds the basis of (r - 1,
        # m - 1) where it left it (no copy), and a column's entries are contiguous in s.
        load = np.empty(n_rows + hi - lo)  # the load's offset in its bay (-1: none)
        other = np.empty((n, n_rows + hi - lo))  # the entries' other bases, transposed
        u = np.empty((1, n_rows))
        cols = np.empty((hi - lo, n_rows))  # the chunk's columns, each contiguous
        for m in range(lo, hi):
            s0 = hi - 1 - m
            _rail_classify(table, nodes, weights, d, positions, offset, step, m,
                           grid and m > lo, kind, s0, load, other)  # fmt: skip
            _rail_column(table, nodes, weights, d, positions, offset, step, m, row_basis,
                         kind, s0, other, u, cols[m - lo])  # fmt: skip
        _store_columns(cols, lo, out)


@njit(cache=True, nogil=True)
def _store_columns(cols, lo, out):  # noqa: ANN001, ANN202
    """``out[:, lo + j] = cols[j]``: row segments written whole (not one row per entry)."""
    for r in range(out.shape[0]):
        row = out[r]
        for j in range(cols.shape[0]):
            row[lo + j] = cols[j, r]


@njit(cache=True, nogil=True, fastmath=_FAST)
def _rail_classify(table, nodes, weights, d, positions, offset, step, m, reuse, kind, s0,  # noqa: ANN001, ANN202, E501
                   load, other):  # fmt: skip
    """Pair, side and the other basis of every entry of column m (see :func:`_rail_rows`).

    Entry r's load offset and basis go to diagonal ``s0 + r`` of ``load`` and ``other``,
    which hold those of entry (r - 1, m - 1): reused when the offsets agree.
    """
    n = nodes.size
    n_pairs = table.shape[0]
    tmp = np.empty(n)
    for r in range(positions.size):
        x = positions[r]
        xi = x - offset - step * m
        if xi > x:  # reciprocity: the response point is the load's, ahead
            x0, _, p = _reduce(xi, x, d)
            kind[r] = -2 if p >= n_pairs else (-1 if p == 0 else 2 * p + 1)
            offset_in_bay = x0
        else:
            x0, xi0, p = _reduce(x, xi, d)
            kind[r] = -2 if p >= n_pairs else 2 * p
            offset_in_bay = -1.0 if p == 0 else xi0  # the triangle's basis is not a load's
        here = offset_in_bay if kind[r] >= 0 else -1.0
        s = s0 + r
        before = load[s]  # entry (r - 1, m - 1)'s, when reuse
        load[s] = here
        if kind[r] < 0:
            continue
        if (reuse and r > 0 and here >= 0.0 and before >= 0.0
                and abs(here - before) <= 1e-12 * d):  # fmt: skip
            continue  # other[:, s] holds that basis
        if kind[r] % 2 == 1:
            _basis(x0, nodes, weights, tmp)
        else:
            _xi_basis(x0, xi0, p, nodes, weights, d, tmp)
        for c in range(n):
            other[c, s] = tmp[c]


@njit(cache=True, nogil=True, fastmath=_FAST)
def _rail_column(table, nodes, weights, d, positions, offset, step, m, row_basis, kind, s0,  # noqa: ANN001, ANN202, E501
                 other, u, col):  # fmt: skip
    """Column m of :func:`_rail_rows` into ``col``, from the entries' kinds and bases.

    Entry r's other basis is ``other[:, s0 + r]`` (:func:`_rail_classify`). For a run of
    rows, per node c of the other side, the sum over the row's own basis takes four of
    its nodes per pass over the run (a quarter of the loads and stores of one pass per
    node pair), then adds its product with the other basis' c-th value.
    """
    n = nodes.size
    n_rows = positions.size
    lx = np.empty(n)
    lxi = np.empty(n)
    v = np.empty(n)
    r = 0
    while r < n_rows:
        k = kind[r]
        end = r + 1
        while end < n_rows and kind[end] == k:
            end += 1
        count = end - r  # loops from 0 over row slices: they vectorise (no index wraparound)
        if k >= 0:
            tm = table[k // 2, m]
            total = col[r:end]
            for i in range(count):
                total[i] = 0.0
            acc = u[0, r:end]  # sum over the row's side, per node c of the other side
            even = k % 2 == 0
            for c in range(n):  # c: the other side's node
                for i in range(count):
                    acc[i] = 0.0
                a = 0
                while a + 4 <= n:  # four rows of the basis per pass over the run
                    if even:
                        t0, t1, t2, t3 = tm[a, c], tm[a + 1, c], tm[a + 2, c], tm[a + 3, c]
                    else:
                        t0, t1, t2, t3 = tm[c, a], tm[c, a + 1], tm[c, a + 2], tm[c, a + 3]
                    s0_ = row_basis[a, r:end]
                    s1_ = row_basis[a + 1, r:end]
                    s2_ = row_basis[a + 2, r:end]
                    s3_ = row_basis[a + 3, r:end]
                    for i in range(count):
                        acc[i] += t0 * s0_[i] + t1 * s1_[i] + t2 * s2_[i] + t3 * s3_[i]
                    a += 4
                while a < n:
                    t0 = tm[a, c] if even else tm[c, a]
                    s0_ = row_basis[a, r:end]
                    for i in range(count):
                        acc[i] += t0 * s0_[i]
                    a += 1
                oc = other[c, s0 + r : s0 + end]
                for i in range(count):
                    total[i] += acc[i] * oc[i]
        elif k == -2:
            for i in range(r, end):
                col[i] = math.nan
        else:
            for i in range(r, end):
                x = positions[i]
                col[i] = _rail_entry(table, nodes, weights, d, x, x - offset - step * m,
                                        m, lx, lxi, v)  # fmt: skip
        r = end


@njit(cache=True, nogil=True, parallel=True, fastmath=_FAST)
def _sleeper_rows(table, nodes, weights, d, positions, offset, step, grid, out):  # noqa: ANN001, ANN202
    """Fill the nearest sleeper's rows (ties: the one ahead); load bases reused as in rail.

    The load's offset and basis of entry (r, m) are kept on diagonal ``r + hi - 1 - m`` of
    the chunk, where entry (r + 1, m + 1) finds them (no copy).
    """
    n = nodes.size
    n_rows, n_lags = out.shape
    sleeper = np.empty(n_rows)
    for r in range(n_rows):  # the nearest sleeper (ties: ahead)
        sleeper[r] = math.floor(positions[r] / d + 0.5 + 1e-9) * d
    n_chunks = min(n_lags, 64)
    for chunk in prange(n_chunks):
        lo = chunk * n_lags // n_chunks
        hi = (chunk + 1) * n_lags // n_chunks
        basis = np.empty((n_rows + hi - lo, n))
        load = np.empty(n_rows + hi - lo)
        cols = np.empty((hi - lo, n_rows))
        for m in range(lo, hi):
            col = cols[m - lo]
            s0 = hi - 1 - m
            for r in range(n_rows):
                s = s0 + r
                before = load[s]  # entry (r - 1, m - 1)'s, when m > lo and r > 0
                y = positions[r] - offset - step * m - sleeper[r]
                if y > 0.0:  # mirror: the track is symmetric about a sleeper
                    y = -y
                q = max(1, math.ceil(-y / d - _SNAP))
                if q > table.shape[0]:
                    col[r] = math.nan
                    load[s] = -1.0
                    continue
                u = min(max(y + q * d, 0.0), d)
                load[s] = u
                lxi = basis[s]
                if not (grid and m > lo and r > 0 and before >= 0.0
                        and abs(u - before) <= 1e-12 * d):  # fmt: skip
                    _basis(u, nodes, weights, lxi)
                row = table[q - 1, m]
                total = 0.0
                for b in range(n):
                    total += row[b] * lxi[b]
                col[r] = total
        _store_columns(cols, lo, out)


@njit(cache=True, nogil=True, parallel=True)
def _filon_rows(omega, t, lags, coef, n_fft, cos_table, sin_table, sub, upper, inv_diag, z, scale, out):  # noqa: ANN001, ANN202, E501
    """Rows ``out[m]`` of the Filon matrix (:func:`~wheelrail_ros.model.impulse.filon_matrix`).

    Row m is lag ``lags[m]``, at ``t[m] = lags[m] dt``.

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
        step = lags[m] % n_fft if n_fft > 0 else 0  # t[m] = lags[m] dt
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


@njit(cache=True, nogil=True, parallel=True, fastmath=_FAST)
def _resample_lags(src, start, weights, out):  # noqa: ANN001, ANN202
    """``out[p, m] = sum_j weights[m, j] src[p, |start[m] + j|]`` (g is even in t).

    :func:`~wheelrail_ros.model.time_table.resample`: lags m < len(start) of the
    table at a new dt from a cached one, each entry row (the node pairs) contiguous.
    """
    n_pairs, _, width = src.shape
    for m in prange(start.size):
        for p in range(n_pairs):
            dst = out[p, m]
            for c in range(width):
                dst[c] = 0.0
            for j in range(weights.shape[1]):
                w = weights[m, j]
                row = src[p, abs(start[m] + j)]
                for c in range(width):
                    dst[c] += w * row[c]
