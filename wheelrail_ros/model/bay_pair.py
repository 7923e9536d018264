"""The periodic track's response between two bays in separable form, for the Green table.

A response point in bay 0 and a load ``p`` bays behind: the vertical response
is a sum over the three Bloch waves of (a factor of the response position) x
(a power of the wave's bay multiplier) x (a factor of the load position). The
load factors (the Bloch amplitudes of :class:`~wheelrail_ros.model.track.PeriodicTrack`)
are six exponentials in the load position, one 6 x 6 inverse per frequency for
all of them; so the receptance at every node pair of every bay pair costs a few
small products (:mod:`wheelrail_ros.model.green_table`).
"""

# The functions use PeriodicTrack's eigen-decomposition and Bloch waves directly.
# ruff: noqa: SLF001

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ._blas import single_threaded
from .track import _Q_INDEX, PeriodicTrack, _check_positions

ArrayLike = npt.ArrayLike
Complex = npt.NDArray[np.complex128]


def _closed_amplitudes(
    self: PeriodicTrack, xi0: npt.NDArray[np.float64]
) -> tuple[Complex, Complex]:
    """:meth:`PeriodicTrack._amplitudes` in closed form: a sum of six exponentials in xi0.

    With ``exp(A L) = V diag(exp(mu L)) V^-1`` the matching system of a load at
    xi0 is ``V diag(exp(mu xi0)) S`` with S independent of xi0, so the
    amplitudes are ``S^-1 diag(V^-1 rhs) exp(-mu xi0)``: one 6 x 6 inverse per
    frequency for every load position. Frequencies below 1 Hz (no
    eigen-decomposition there) take :meth:`PeriodicTrack._amplitudes` of a sub-solver.
    """
    if self._eig is None:
        self._propagator(np.zeros(1))
    mu, vec, inv = self._eig
    if getattr(self, "_amp_kernel", None) is None:
        d = self.track.sleeper.spacing
        zr = inv @ ((np.eye(6) - self._support_jump) @ self._vec_right)
        zl = inv @ self._vec_left
        s = np.concatenate([np.exp(-mu * d)[:, :, None] * zr, -zl], axis=2)
        rhs = np.zeros((self.omega.size, 6), dtype=complex)
        rhs[:, 5] = -1.0 / self._scale[5]
        r0 = np.einsum("fij,fj->fi", inv, rhs)
        s[self._dense] = np.eye(6)  # placeholder: replaced by the sub-solver below
        self._amp_kernel = np.linalg.inv(s) * r0[:, None, :]
    e = np.exp(-mu[:, None, :] * xi0[None, :, None])
    a = np.einsum("fij,fnj->fni", self._amp_kernel, e)
    if self._dense.size:
        right, left = _dense(self)._amplitudes(xi0)
        a[self._dense] = np.concatenate([right, left], axis=2)
    return a[..., :3], a[..., 3:]


def _dense(self: PeriodicTrack) -> PeriodicTrack:
    """Return a solver for the frequencies below 1 Hz (no eigen-decomposition there)."""
    if getattr(self, "_dense_solver", None) is None:
        self._dense_solver = PeriodicTrack(self.track, self.frequency_hz[self._dense])
    return self._dense_solver


def _observed_propagator(self: PeriodicTrack, observe: Complex, lengths: npt.NDArray) -> Complex:
    """``observe @ exp(A L)`` for every length: (nf, nL, 6), one row of each propagator.

    ``observe (V diag(exp(mu L)) V^-1)``, so only the observed row is formed; the
    frequencies below 1 Hz take :meth:`PeriodicTrack._propagator` of a sub-solver.
    """
    if self._eig is None:
        self._propagator(np.zeros(1))
    mu, vec, inv = self._eig
    seen = np.einsum("fi,fij->fj", observe, vec)
    row = (seen[:, None, :] * np.exp(mu[:, None, :] * lengths[None, :, None])) @ inv
    if self._dense.size:
        full = _dense(self)._propagator(lengths)
        row[self._dense] = np.einsum("fi,fpij->fpj", observe[self._dense], full)
    return row


@single_threaded
def bay_pair_response(
    self: PeriodicTrack, x0: ArrayLike, xi0: ArrayLike, pairs: ArrayLike, sleeper: bool = False
) -> Complex:
    """Vertical response at ``x0`` to unit vertical loads at ``xi0 - p d``, p in ``pairs``.

    The separable form of :meth:`PeriodicTrack.rail_response` for the Green-function table:
    the response point lies in bay 0 (``0 <= x0 <= d``), the load in bay ``-p``
    at offset ``0 <= xi0 <= d``; within a bay pair the response is a sum of
    three products (the Bloch waves) of a factor of x0 and one of xi0, so
    every pair costs one small product once the factors are known.

    Parameters
    ----------
    x0 : array_like, shape (nx,)
        Response positions in [0, d], m. With ``sleeper=True``: 0 (the sleeper
        at x = 0).
    xi0 : array_like, shape (nxi,) or (nx, nxi)
        Load offsets in their bay, in [0, d], m (per response point if 2-D).
    pairs : int or array_like of int, shape (npairs,)
        The load's bay is p bays behind the response point's (p >= 0; for
        p = 0 loads ahead of x0 are allowed too).
    sleeper : bool
        The vertical displacement of the sleeper at x0 instead of the rail's.

    Returns
    -------
    ndarray, shape (nf, npairs, nx, nxi) (no npairs axis for a scalar ``pairs``),
    complex, m/N
    """
    d = self.track.sleeper.spacing
    scalar = np.ndim(pairs) == 0
    pairs = np.atleast_1d(np.asarray(pairs))
    x0 = np.atleast_1d(np.asarray(x0, dtype=float))
    grid = np.asarray(xi0, dtype=float)
    per_row = grid.ndim == 2
    grid = np.broadcast_to(grid, (x0.size, grid.shape[-1]))
    _check_positions(x0, grid)
    if np.any((x0 < 0) | (x0 > d)) or np.any((grid < 0) | (grid > d)):
        raise ValueError(f"x0 and xi0 must lie in [0, {d}] m")
    if np.any(pairs != np.round(pairs)) or np.any(pairs < 0):
        raise ValueError("pairs must be whole numbers >= 0")
    # Fold the far edge of a bay onto the next sleeper, as rail_response does.
    fx = (x0 >= d).astype(int)
    x0 = x0 - fx * d
    fxi = (grid >= d).astype(int)
    grid = grid - fxi * d
    uxi, inverse = np.unique(grid, return_inverse=True)
    inverse = inverse.reshape(grid.shape)
    a_right, a_left = _closed_amplitudes(self, uxi)  # (nf, nu, 3)
    nf, nx, nxi = self.omega.size, x0.size, grid.shape[1]
    observe = np.zeros((nf, 6), dtype=complex)
    if sleeper:
        if np.any(x0 != 0.0):
            raise ValueError("a sleeper response needs x0 = 0 or d (at the sleeper)")
        observe[:, _Q_INDEX] = self.T[:, 1, :]
    else:
        observe[:, 2] = 1.0  # w in the state (u, N, w, theta, M, Q)
    row = _observed_propagator(self, observe, np.concatenate([x0, x0 - d]))  # (nf, 2 nx, 6)
    back = (np.eye(6) - self._support_jump) @ self._vec_right
    far = row[:, :nx] @ self._vec_right  # (nf, nx, 3)
    near = row[:, nx:] @ back
    left = row[:, :nx] @ self._vec_left
    out = np.empty((nf, pairs.size, nx, nxi), dtype=complex)
    if per_row:
        ar, al = a_right[:, inverse], a_left[:, inverse]  # (nf, nx, nxi, 3)

        def combine(factor: Complex, amp: Complex, rows: npt.NDArray[np.int64]) -> Complex:
            return np.einsum("fic,fijc->fij", factor[:, rows], amp[:, rows])
    else:
        ar, al = a_right[:, inverse[0]], a_left[:, inverse[0]]  # (nf, nxi, 3)

        def combine(factor: Complex, amp: Complex, rows: npt.NDArray[np.int64]) -> Complex:
            return factor[:, rows] @ np.swapaxes(amp, 1, 2)

    lam_r, lam_l = self._lam_right[:, None, :], self._lam_left[:, None, :]
    for k, pair in enumerate(pairs.astype(int)):
        for fold in (0, 1):  # the response point's fold: a set of rows
            rows = np.flatnonzero(fx == fold)
            if rows.size == 0:
                continue
            for shift in (0, 1):
                c = pair + fold - shift
                if c >= 1:
                    val = combine(far * lam_r ** (c - 1), ar, rows)
                elif c == 0:
                    val = np.where(
                        (x0[rows, None] >= grid[rows])[None],
                        combine(near, ar, rows),
                        combine(left, al, rows),
                    )
                else:
                    val = combine(left * lam_l**c, al, rows)
                mask = fxi[rows] == shift
                out[:, k, rows] = np.where(mask[None], val, out[:, k, rows])
    return out[:, 0] if scalar else out
