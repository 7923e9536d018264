"""The compiled step loop of :class:`~.stepper.Stepper`, eqs. (35)-(40).

The contact law (eq. (4)) solved for one wheel, the history sums of eq. (40) and
the loop that advances the state in place; numba compiles them when it is
installed, else the same code runs as Python. The state layouts below are shared
with the N-wheel kernel (one row per wheel).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ._history import HAVE_NUMBA, _dot, _jit, _jit_sum, history_decimated, history_range  # noqa: F401 - re-exported
from ._history import history as _history  # noqa: F401 - the old name
from ._layout import (  # noqa: F401 - re-exported: the layouts of the state arrays
    _F_P,
    _F_P0,
    _F_S,
    _F_V,
    _F_W,
    _F_Z,
    _F_ZW_IN,
    _I_HEAD,
    _I_ROW0,
    _I_STEP,
    _O_ITER,
    _O_P,
    _O_S,
    _O_W,
    _O_ZW,
    _P_COUPLING,
    _P_DREF,
    _P_HERTZ,
    _P_KLIN,
    _P_LAW,
    _P_MASS,
    _P_PREF,
    _P_SLEEPER,
    MAX_ITERATIONS,
)

Real = npt.NDArray[np.float64]


@_jit
def _solve_contact(free: float, compliance: float, params: Real) -> tuple[float, int]:
    """Contact force for the approach ``free`` (m) and the compliance ``compliance`` (m/N).

    Solves ``P = law(free - compliance P)``; returns (P, iterations).
    """
    if params[_P_LAW] == 1.0:  # linearised about (P_ref, delta_ref), no tension
        k = params[_P_KLIN]
        p = (params[_P_PREF] + k * (free - params[_P_DREF])) / (1.0 + k * compliance)
        return max(p, 0.0), 1
    if free <= 0.0:
        return 0.0, 0
    # Hertz: delta + c C_H delta^1.5 = free; convex and increasing in delta, so Newton
    # from delta = free decreases monotonically to the root; bisect if it ever fails to.
    ch = params[_P_HERTZ]
    cc = compliance * ch
    lo, hi = 0.0, free
    delta = free
    it = 0
    while it < MAX_ITERATIONS:
        it += 1
        root = math.sqrt(delta)
        h = delta + cc * delta * root - free
        if h > 0.0:
            hi = delta
        else:
            lo = delta
        if h == 0.0:
            break
        new = delta - h / (1.0 + 1.5 * cc * root)
        if not lo < new < hi:
            new = 0.5 * (lo + hi)
        # Converged when the update is at the round-off of delta.
        if abs(new - delta) <= 4e-16 * delta or new == delta:
            delta = new
            break
        delta = new
    return ch * delta * math.sqrt(delta), it


@_jit
def _advance(
    rail: tuple,
    sleeper: tuple,
    kernel: Real,
    first: int,
    qbuf: Real,
    qhead: npt.NDArray[np.int64],
    buf: Real,
    istate: npt.NDArray[np.int64],
    fstate: Real,
    params: Real,
    dt: float,
    roughness: Real,
    static_load: Real,
    wheel_in: Real,
    out: Real,
) -> None:
    """Advance ``roughness.size`` steps in place; see :class:`Stepper`.

    ``rail`` and ``sleeper`` are the :attr:`~._history.WeightRows.arrays` of the
    rail and sleeper weights (any representation).
    """
    rail_head, rail_body, rail_scale, rail_tail, rail_last, rail_split = rail
    sl_head, sl_body, sl_scale, sl_tail, sl_last, sl_split = sleeper
    n_rows = rail_head.shape[0]
    n_lags = buf.size // 2
    mass = params[_P_MASS]
    displacement = params[_P_COUPLING] == 1.0
    with_sleeper = params[_P_SLEEPER] == 1.0
    cw = dt * dt / (6.0 * mass)
    # Row and ring-buffer head advance by one per step; no integer division in the loop.
    # The state lives in locals during the loop and is stored once at its end.
    row = (istate[_I_ROW0] + istate[_I_STEP]) % n_rows
    head = istate[_I_HEAD]
    n = istate[_I_STEP]
    z, v, p, p0_prev = fstate[_F_Z], fstate[_F_V], fstate[_F_P], fstate[_F_P0]
    w, s = fstate[_F_W], fstate[_F_S]
    decimated = kernel.size > 0
    n_phases = qbuf.shape[1]
    n_ring = qbuf.shape[2] // 2
    phase = (n + 1) % n_phases
    for k in range(roughness.size):
        n += 1
        row += 1
        if row == n_rows:
            row = 0
        # History of eq. (40): buf[head + m - 1] holds P_{n-m}, contiguous. This sum
        # streams one weight row per step (5.3 KiB "decimated", 31 KiB exact).
        window = buf[head : head + n_lags - 1]  # window[m - 1] = P_{n-m}, m >= 1
        bs = 0.0
        if decimated:
            qh = qhead[phase]
            qwindow = qbuf[0, phase, qh : qh + n_ring]  # qwindow[k - 1] = Q_{n-kD}
            b = history_decimated(rail_head, rail_tail, rail_last, row, first, window, qwindow)
            if with_sleeper:
                bs = history_decimated(sl_head, sl_tail, sl_last, row, first, window, qwindow)
        else:
            b = history_range(
                rail_head, rail_body, rail_scale, rail_tail, rail_last, rail_split,
                row, 0, n_lags, window,
            )  # fmt: skip
            if with_sleeper:
                bs = history_range(
                    sl_head, sl_body, sl_scale, sl_tail, sl_last, sl_split, row, 0, n_lags,
                    window,
                )  # fmt: skip
        a = rail_head[row, 0]
        p_prev = p
        p0 = static_load[k]
        if displacement:
            z_free = wheel_in[k]
            compliance = a
        else:
            z_free = (
                z
                + v * dt
                + 0.5 * dt * dt / mass * ((p0 + 2.0 * p0_prev) - 2.0 * p_prev) / 3.0
            )
            compliance = a + cw
        p, iterations = _solve_contact(z_free - b - roughness[k], compliance, params)
        w = a * p + b
        if displacement:
            v = 0.0 if n == 1 else (z_free - z) / dt
            z = z_free
        else:
            z = z_free - cw * p
            v = v + dt / mass * (0.5 * (p0 + p0_prev) - 0.5 * (p + p_prev))
        p0_prev = p0
        head = head - 1 if head > 0 else n_lags - 1
        buf[head] = p
        buf[head + n_lags] = p
        if decimated:  # Q_n, into the ring of this step's phase
            q = _dot(kernel, buf[head:])
            qh = qhead[phase] - 1 if qhead[phase] > 0 else n_ring - 1
            qhead[phase] = qh
            qbuf[0, phase, qh] = q
            qbuf[0, phase, qh + n_ring] = q
            phase = phase + 1 if phase + 1 < n_phases else 0
        s = sl_head[row, 0] * p + bs if with_sleeper else math.nan
        out[k, _O_P] = p
        out[k, _O_ZW] = z
        out[k, _O_W] = w
        out[k, _O_S] = s
        out[k, _O_ITER] = iterations
    istate[_I_HEAD] = head
    istate[_I_STEP] = n
    fstate[_F_Z] = z
    fstate[_F_V] = v
    fstate[_F_P] = p
    fstate[_F_P0] = p0_prev
    fstate[_F_W] = w
    fstate[_F_S] = s
