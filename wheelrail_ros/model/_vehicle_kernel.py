"""The compiled step loop of :class:`~.vehicle_stepper.VehicleStepper` (eq. (40), sources).

Kept apart from the stepper class so that each module stays readable. The loop
knows *unknowns*: each is a source (a force whose history is convolved, one ring
buffer each) and a receiver (a displacement that enters the unknown's law). The
first N are the wheels (the single-wheel stepper's layouts ``_F_*``, ``_O_*``,
``_P_*``, one row each); any further ones (local support defects) have a law of
:mod:`~.coupled_contact` and no wheel.

Per step and per (receiver u, source s) pair the weights are given as *terms*:
term slot l covers the lags ``lo[l] <= m < hi[l]`` with the weight row
``t_row[k, u, s, l]`` of the weight stack times ``t_coef[k, u, s, l]`` (a row
below 0: no term in that slot). A row index below the static stack's row count is
a row of that stack (a :class:`~._weights.WeightRows`, any representation, summed
by :func:`~._history.history_range`), one above it a row of ``d64`` (float64, rows
made for this call). A constant speed on the
periodic track is one term of coefficient 1 over every lag; an interpolation
between matrices or a lag-dependent speed are several; rows evaluated per step
(the exact route, a wheel near a defective sleeper) go through ``d64``. The
caller (a row provider, :mod:`~.green_rows`) fills the terms; this loop only sums.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ._history import _dot, _jit, history_part, history_range, history_rows, history_rows_decimated
from ._layout import (
    _F_P,
    _F_P0,
    _F_S,
    _F_V,
    _F_W,
    _F_Z,
    _I_HEAD,
    _I_STEP,
    _O_ITER,
    _O_P,
    _O_S,
    _O_W,
    _O_ZW,
    _P_COUPLING,
    _P_MASS,
)
from .coupled_contact import _solve_coupled, _solve_law

Real = npt.NDArray[np.float64]


@_jit
def _term_sum(
    head: Real, body: npt.NDArray[np.int16], scale: Real, tail: npt.NDArray[np.float32],
    last: Real, split: npt.NDArray[np.int64], d64: Real, row: int, lo: int, hi: int,
    window: Real,
) -> float:  # fmt: skip
    """``sum_{lo<=m<hi, m>=1} W[row, m] window[m-1]`` for a row of either stack."""
    n_static = head.shape[0]
    if row >= n_static:
        lo = max(lo, 1)
        return history_part(d64[row - n_static], window, lo, hi, 1) if hi > lo else 0.0
    return history_range(head, body, scale, tail, last, split, row, lo, hi, window)


def slot_groups(lo: npt.ArrayLike, hi: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Return the starts of the runs of term slots with one lag range, and the end."""
    lo, hi = np.asarray(lo, dtype=np.int64), np.asarray(hi, dtype=np.int64)
    new = np.flatnonzero((np.diff(lo) != 0) | (np.diff(hi) != 0)) + 1
    return np.concatenate(([0], new, [lo.size])).astype(np.int64)


def kernel_work(n_unknowns: int, lo: npt.ArrayLike, hi: npt.ArrayLike) -> tuple:
    """Return the scratch arrays of :func:`_advance_vehicle` (its arguments after ``out``)."""
    u, n_slots = n_unknowns, int(np.asarray(lo).size)
    return (
        np.zeros((6, u)), np.zeros((5 + u, u)), np.zeros((u, u)), np.zeros((u, u)),
        slot_groups(lo, hi), np.zeros((2, u * n_slots), dtype=np.int64),
        np.zeros((2, u * n_slots)), np.zeros((3, n_slots + 1), dtype=np.int64),
    )  # fmt: skip


@_jit
def _advance_vehicle(
    head: Real,
    body: npt.NDArray[np.int16],
    scale: Real,
    tail: npt.NDArray[np.float32],
    last: Real,
    split: npt.NDArray[np.int64],
    kernel: Real,
    first: int,
    qbuf: Real,
    qhead: npt.NDArray[np.int64],
    d64: Real,
    t_row: npt.NDArray[np.int64],
    t_coef: Real,
    t_lo: npt.NDArray[np.int64],
    t_hi: npt.NDArray[np.int64],
    buf: Real,
    istate: npt.NDArray[np.int64],
    fstate: Real,
    params: Real,
    n_wheels: int,
    dt: float,
    roughness: Real,
    static_load: Real,
    wheel_in: Real,
    out: Real,
    scratch: Real,
    solve_work: Real,
    comp: Real,
    amat: Real,
    groups: npt.NDArray[np.int64],
    g_idx: npt.NDArray[np.int64],
    g_work: Real,
    g_bounds: npt.NDArray[np.int64],
) -> None:
    """Advance ``roughness.shape[0]`` steps of all unknowns in place; see the module docstring.

    Unknown s's force history is the ring buffer ``buf[2 N_t s : 2 N_t (s + 1)]``
    (the single-wheel layout, doubled so that a window is contiguous). For the
    unknowns past the wheels, ``roughness[k, u]`` is a known displacement added to
    the receiver's (0 for a plain defect) and ``static_load``/``wheel_in`` are unused.
    ``groups`` are the starts of the runs of term slots with one lag range (and its
    end), :func:`slot_groups`; ``g_idx`` (2, U L), ``g_work`` (2, U L) and
    ``g_bounds`` (3, L + 1) are scratch. For a ``"decimated"`` stack (``kernel`` not
    empty), ``qbuf[s]`` (D, 2 K_r) are source s's rings of the filtered force and
    ``qhead`` (D,) their heads (:func:`._decimation.q_rings`), advanced here.
    """
    n_unknowns = fstate.shape[0]
    n_lags = istate[3]
    n_static = head.shape[0]
    b, f, cw, zfree, p, iters = (
        scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5],
    )  # fmt: skip
    decimated = kernel.size > 0
    n_phases = qbuf.shape[1]
    n_ring = qbuf.shape[2] // 2
    for k in range(roughness.shape[0]):
        n = istate[_I_STEP] + 1
        ring = istate[_I_HEAD]
        phase = n % n_phases
        # (1)-(2): the weight terms of every receiver/source pair, the history of eq. (40).
        # Per source and lag range, the rows of all its terms are summed in one pass
        # over the source's window (history_rows).
        for i in range(n_unknowns):
            b[i] = 0.0
            for j in range(n_unknowns):
                amat[i, j] = 0.0
        for j in range(n_unknowns):
            base = 2 * n_lags * j + ring
            window = buf[base : base + n_lags - 1]
            n_t = 0
            n_g = 0
            for g in range(groups.size - 1):
                l0, l1 = groups[g], groups[g + 1]
                lo, hi = t_lo[l0], t_hi[l0]
                g_bounds[0, n_g] = n_t
                for i in range(n_unknowns):
                    for ell in range(l0, l1):
                        r = t_row[k, i, j, ell]
                        if r < 0:
                            continue
                        c = t_coef[k, i, j, ell]
                        if lo == 0:
                            w0 = head[r, 0] if r < n_static else d64[r - n_static, 0]
                            amat[i, j] += w0 if c == 1.0 else c * w0
                        if r >= n_static:
                            part = _term_sum(
                                head, body, scale, tail, last, split, d64, r, lo, hi, window
                            )
                            b[i] += part if c == 1.0 else c * part
                        else:
                            g_idx[0, n_t] = r
                            g_idx[1, n_t] = i
                            g_work[0, n_t] = c
                            n_t += 1
                if n_t > g_bounds[0, n_g]:
                    g_bounds[1, n_g] = lo
                    g_bounds[2, n_g] = hi
                    n_g += 1
            if n_t == 0:
                continue
            g_bounds[0, n_g] = n_t
            if decimated:
                qh = qhead[phase]
                history_rows_decimated(
                    head, tail, last, scale, g_idx[0], g_bounds[0], g_bounds[1], g_bounds[2],
                    n_g, first, kernel.size, n_phases, window, qbuf[j, phase, qh : qh + n_ring],
                    g_work[1],
                )  # fmt: skip
            else:
                history_rows(
                    head, body, scale, tail, last, split, g_idx[0], g_bounds[0], g_bounds[1],
                    g_bounds[2], n_g, window, g_work[1],
                )  # fmt: skip
            for t in range(n_t):
                c = g_work[0, t]
                part = g_work[1, t]
                b[g_idx[1, t]] += part if c == 1.0 else c * part
        # (3): the wheels (eqs. (38)-(39)) and every unknown's law, solved together.
        for i in range(n_unknowns):
            if i >= n_wheels:
                zfree[i] = 0.0
                cw[i] = 0.0
            elif params[i, _P_COUPLING] == 1.0:
                zfree[i] = wheel_in[k, i]
                cw[i] = 0.0
            else:
                mass = params[i, _P_MASS]
                zfree[i] = (
                    fstate[i, _F_Z]
                    + fstate[i, _F_V] * dt
                    + 0.5 * dt * dt / mass
                    * ((static_load[k, i] + 2.0 * fstate[i, _F_P0]) - 2.0 * fstate[i, _F_P]) / 3.0
                )  # fmt: skip
                cw[i] = dt * dt / (6.0 * mass)
            f[i] = zfree[i] - b[i] - roughness[k, i]
            for j in range(n_unknowns):
                comp[i, j] = amat[i, j]
            comp[i, i] = amat[i, i] + cw[i]
            p[i] = fstate[i, _F_P]  # the prediction the coupled solve starts from
        if n_unknowns == 1:  # a single wheel: the scalar solve, without the coupled one's set-up
            p[0], iters[0] = _solve_law(
                f[0], comp[0, 0], params[0], fstate[0, _F_S], fstate[0, _F_S + 1], dt
            )
        else:
            _solve_coupled(
                f, comp, params, p, iters, solve_work, fstate[:, _F_S : _F_S + 2], dt
            )
        # (4): the new state and the ring buffers.
        ring = (ring - 1) % n_lags
        for i in range(n_unknowns):
            w = amat[i, i] * p[i] + b[i]  # the single-wheel stepper's expression
            for j in range(n_unknowns):
                if j != i:
                    w += amat[i, j] * p[j]
            base = 2 * n_lags * i
            buf[base + ring] = p[i]
            buf[base + ring + n_lags] = p[i]
            if i < n_wheels:
                p0 = static_load[k, i]
                if params[i, _P_COUPLING] == 1.0:
                    z = zfree[i]
                    v = 0.0 if n == 1 else (z - fstate[i, _F_Z]) / dt
                else:
                    z = zfree[i] - cw[i] * p[i]
                    mass = params[i, _P_MASS]
                    v = fstate[i, _F_V] + dt / mass * (
                        0.5 * (p0 + fstate[i, _F_P0]) - 0.5 * (p[i] + fstate[i, _F_P])
                    )
                fstate[i, _F_Z] = z
                fstate[i, _F_V] = v
                fstate[i, _F_P0] = p0
            else:
                z = math.nan
                # The law's previous deflection (its rate terms): delta = -(w + known).
                fstate[i, _F_S + 1] = fstate[i, _F_S]  # two steps back (BDF2 rates)
                fstate[i, _F_S] = -(w + roughness[k, i])
            fstate[i, _F_P] = p[i]
            fstate[i, _F_W] = w
            out[k, i, _O_P] = p[i]
            out[k, i, _O_ZW] = z
            out[k, i, _O_W] = w
            out[k, i, _O_S] = math.nan
            out[k, i, _O_ITER] = iters[i]
        if decimated:  # each source's Q_n, into the rings of this step's phase
            qh = qhead[phase] - 1 if qhead[phase] > 0 else n_ring - 1
            qhead[phase] = qh
            for i in range(n_unknowns):
                base = 2 * n_lags * i + ring
                q = _dot(kernel, buf[base : base + kernel.size])
                qbuf[i, phase, qh] = q
                qbuf[i, phase, qh + n_ring] = q
        istate[_I_HEAD] = ring
        istate[_I_STEP] = n
