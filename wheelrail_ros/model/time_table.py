"""The time table of the node receptances: the Filon product, or resampling a finer table.

:mod:`wheelrail_ros.model.green_table` tabulates the track's real Green functions at
Chebyshev-Lobatto node pairs and lags ``t_m = m dt``. Here that table is made from
the receptances at the node pairs (arrays ``rail[p, a, b, k]``, ``sleeper[q, b, k]``,
k the frequency), by one of two routes:

* :func:`transform`: the Filon rule of :mod:`wheelrail_ros.model.impulse` taken
  exactly, as a product of the rule's weights with every node pair's receptance
  (:func:`~wheelrail_ros.model.impulse.filon_matrix`, the spline folded in), per
  block of lags;
* :func:`resample`: for a new dt on a track whose table is cached at another dt.
  Each entry ``g(t) = (2/pi) int_0^Omega s(omega) cos(omega t) d omega`` (s the
  spline through the receptance) is the same function of t at every dt, band-limited
  to ``Omega = 2 pi fmax`` and even in t; sampled finely enough (``fmax dt`` at most
  :data:`MAX_BAND_STEP`, 12.5 samples per period of the band limit), a local Lagrange
  interpolation through :data:`POINTS` samples gives it at any t to round-off
  (measured 2e-15 of the peak, 25 us to 20 us at the defaults). The last lags,
  whose stencil would pass the cached memory, and a few check lags are taken by the
  Filon rule; a check that differs by more than :data:`CHECK_TOLERANCE` of the peak
  falls back to :func:`transform`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import matrix_file
from .impulse import filon_matrix, frequency_grid

Real = npt.NDArray[np.float64]
Progress = Callable[[str, float], None]

LAG_BLOCK = 512
"""Lags transformed per product: the weights and the product of a block stay small (a few
MB, reused), where the whole (n_lags x nf) and (n_lags x node pairs) would be ~100 MB."""
POINTS = 20
"""Samples of the cached table per resampled lag (Lagrange stencil)."""
MAX_BAND_STEP = 0.08
"""Largest ``fmax_hz * dt`` of a cached table that :func:`resample` uses."""
CHECK_TOLERANCE = 1e-11
"""Largest difference (of the table's peak) of a resampled check lag from the Filon rule."""


def _symmetry(nodes: int) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Return the node pairs transformed and the column of each of the n x n (square pairs).

    A square bay pair's table is persymmetric, ``g(x_a, x_b - p d) = g(x_{n-1-b},
    x_{n-1-a} - p d)`` (the mirror about a sleeper, then reciprocity; the nodes are
    symmetric in the bay): only the n (n + 1) / 2 pairs with ``a + b <= n - 1`` are
    transformed, the others copied.
    """
    nn = nodes * nodes
    a, b = np.divmod(np.arange(nn), nodes)
    mirror = a + b > nodes - 1
    unique = np.flatnonzero(~mirror)
    image = np.where(mirror, (nodes - 1 - b) * nodes + nodes - 1 - a, np.arange(nn))
    return unique, np.searchsorted(unique, image)


def transform(
    dt: float, n_lags: int, fmax_hz: float, df_hz: float, rail_f: Real, sleeper_f: Real,
    out: dict[str, Real], first_pair: int = 0, first_lag: int = 0,
    progress: Progress | None = None,
) -> None:  # fmt: skip
    """Write lags ``first_lag .. n_lags - 1`` of the time table into ``out``: the Filon rule.

    ``rail_f`` (pairs, n, n, nf) and ``sleeper_f`` (pairs, n, nf): receptances of bay
    pairs ``first_pair ..``; ``out["rail"]`` (pairs, n_lags, n, n) and
    ``out["sleeper"]`` (pairs, n_lags, n). Square bay pairs transform only their
    persymmetric half (:func:`_symmetry`): 1032 rows instead of 1632 at the defaults.
    """
    report = progress or (lambda stage, fraction: None)
    f = frequency_grid(fmax_hz, df_hz)
    n_pairs, nodes = rail_f.shape[0], rail_f.shape[1]
    nn = nodes * nodes
    unique, column = _symmetry(nodes)
    flat = rail_f.reshape(n_pairs, nn, -1)
    blocks, gather, start = [], [], 0
    for p in range(n_pairs):
        if first_pair + p == 0:  # the triangle nodes of bay pair 0: no such symmetry
            blocks.append(flat[p])
            gather.append(start + np.arange(nn))
        else:
            blocks.append(flat[p, unique])
            gather.append(start + column)
        start += blocks[-1].shape[0]
    blocks.append(sleeper_f.reshape(-1, sleeper_f.shape[-1]))
    rows = np.concatenate(blocks).T  # (nf, node pairs), Fortran order: BLAS takes it as is
    rail, sleeper = out["rail"], out["sleeper"]
    product = np.empty((min(LAG_BLOCK, n_lags - first_lag), rows.shape[1]))
    for lo in range(first_lag, n_lags, LAG_BLOCK):
        hi = min(lo + LAG_BLOCK, n_lags)
        part = product[: hi - lo]
        np.matmul(filon_matrix(f, dt, hi, first=lo), rows, out=part)
        for p in range(n_pairs):
            np.take(part, gather[p], axis=1, out=rail[p, lo:hi].reshape(hi - lo, nn),
                    mode="clip")  # valid indices; "raise" would buffer the output  # fmt: skip
        for q in range(sleeper_f.shape[0]):
            sleeper[q, lo:hi] = part[:, start + q * nodes : start + (q + 1) * nodes]
        report("time transform", (hi - first_lag) / (n_lags - first_lag))


def can_resample(fmax_hz: float, dt_source: float) -> bool:
    """Return True if a table at ``dt_source`` is fine enough for :func:`resample`."""
    return fmax_hz * dt_source <= MAX_BAND_STEP


def finer_table(
    directory: Path, meta: dict[str, Any], n_pairs: int, n_lags: int
) -> tuple[float, Path, dict[str, Any]] | None:
    """(dt, file, its metadata) of a cached time table to resample for ``meta``'s, or None.

    Same track, band and nodes, at least ``n_pairs`` bay pairs and the memory of
    ``n_lags`` lags, fine enough (:func:`can_resample`): the finest such. Only the
    headers are read; the caller loads (and checks) the one chosen.
    """
    want = {k: v for k, v in meta.items() if k not in ("dt", "n_lags")}
    memory = (n_lags - 1) * meta["dt"]
    best = None
    for path in directory.glob("table-*.wrgm"):
        try:
            stored = matrix_file.read_header(path)
            dt = float(stored["dt"])
            pairs, lags = stored["arrays"]["rail"]["shape"][:2]
        except (matrix_file.MatrixFileError, KeyError, TypeError, ValueError):
            continue
        if ({k: stored.get(k) for k in want} != want or dt == meta["dt"] or pairs < n_pairs
                or (lags - 1) * dt < memory * (1 - 1e-9) or lags < POINTS
                or not can_resample(meta["fmax_hz"], dt)):  # fmt: skip
            continue
        if best is None or dt < best[0]:
            best = (dt, path, {k: v for k, v in stored.items() if k not in _LAYOUT_KEYS})
    return best


_LAYOUT_KEYS = ("arrays", "content_sha256", "file_size")


def _stencils(dt_source: float, dt: float, n_lags: int) -> tuple[npt.NDArray[np.int64], Real]:
    """First source lag and Lagrange weights of the :data:`POINTS` samples of each lag."""
    x = np.arange(n_lags) * (dt / dt_source)  # each lag, in source samples
    start = np.floor(x + 1e-9).astype(np.int64) - (POINTS // 2 - 1)
    u = x - start  # in [POINTS/2 - 1, POINTS/2): the stencil is centred
    weights = np.ones((n_lags, POINTS))
    for j in range(POINTS):
        for k in range(POINTS):
            if k != j:
                weights[:, j] *= (u - k) / (j - k)
    return start, weights


def resample(
    source: dict[str, Real], dt_source: float, dt: float, n_lags: int, fmax_hz: float,
    df_hz: float, rail_f: Real, sleeper_f: Real, out: dict[str, Real],
    progress: Progress | None = None,
) -> bool:  # fmt: skip
    """Write the time table at ``dt`` into ``out``, resampled from a cached one at ``dt_source``.

    ``source``: the cached table's ``rail`` and ``sleeper`` (at least as many bay pairs
    as ``out``); ``rail_f``, ``sleeper_f``: the receptances (for the lags the stencil
    cannot reach, and the check). Returns False (``out`` then undefined) if a check lag
    differs from the Filon rule by more than :data:`CHECK_TOLERANCE` of the peak.
    """
    from ._aot_green import kernel

    resample_lags = kernel("resample_lags")

    report = progress or (lambda stage, fraction: None)
    n_pairs = out["rail"].shape[0]
    src_lags = source["rail"].shape[1]
    start, weights = _stencils(dt_source, dt, n_lags)
    inside = int(np.searchsorted(start + POINTS - 1, src_lags))  # lags the table covers
    report("time transform", 0.0)
    for name in ("rail", "sleeper"):
        src = source[name][:n_pairs]
        dst = out[name]
        resample_lags(src.reshape(n_pairs, src_lags, -1), start[:inside], weights[:inside],
                       dst.reshape(n_pairs, n_lags, -1))  # fmt: skip
    report("time transform", 0.9)
    # The last lags (their stencil would pass the cached memory) by the Filon rule, and
    # check lags against it (every node pair of every bay pair): one product for both.
    check = np.unique(np.linspace(0, max(inside - 1, 0), 5).astype(np.int64))
    f = frequency_grid(fmax_hz, df_hz)
    rule = [filon_matrix(f, dt, int(m) + 1, first=int(m)) for m in check]
    if inside < n_lags:
        rule.append(filon_matrix(f, dt, n_lags, first=inside))
    rule = np.concatenate(rule)  # (lags, nf)
    worst = 0.0
    for name, values in (("rail", rail_f), ("sleeper", sleeper_f)):
        want = values.reshape(-1, values.shape[-1]) @ rule.T  # (node pairs, lags)
        want = want.reshape(n_pairs, -1, rule.shape[0]).transpose(0, 2, 1)
        dst = out[name].reshape(n_pairs, n_lags, -1)
        dst[:, inside:] = want[:, check.size :]
        worst = max(worst, np.abs(dst[:, check] - want[:, : check.size]).max())
    if not worst <= CHECK_TOLERANCE * np.abs(out["rail"][0, : min(n_lags, 8)]).max():
        return False
    report("time transform", 1.0)
    return True
