"""Compiled parts of the defect sources of :mod:`~wheelrail_ros.model.defect_sources`.

Three hooks of the stepper's step, each called once per step when the track has
support defects (see ``docs/defects.md``, "Time domain"):

``_defect_history``
    Part (1)-(2) of the step for the defect sources and receivers: the weight rows
    wheel <- defect source (at the wheels' new positions), defect receiver <- wheel
    (at the wheels' past positions) from the Green table, the constant rows defect
    <- defect, and their history sums. The wheels' known rail deflection ``b``
    gains the defect sources' history.
``_defect_solve``
    Part (3): the defect laws eliminated (a Schur complement, so the wheels' contact
    laws are solved by the same coupled solve as without defects), with an active
    set for the gap laws.
``_defect_push``
    Part (4): the new correction forces, positions and law states into their ring
    buffers (the head is the wheels').

Indices: elementary point ``e = 2 j`` is the rail above defect sleeper j, ``e = 2 j
+ 1`` the sleeper itself. Source s acts on sleeper ``src_sl[s]``: kind 0 (ballast)
is a vertical force on the sleeper, kind 1 (pad) a pair, +R on the rail and -R on
the sleeper. Its law receiver is the same combination of displacements (the
sleeper's ``z``; the pad's compression ``w - z``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ._green_kernels import _sleeper_entry
from ._stepper_kernel import _jit
from .coupled_contact import _solve_coupled

Real = npt.NDArray[np.float64]

#: Law kinds and gap states.
LAW_LINEAR, LAW_GAP = 0, 1
GAP_OPEN, GAP_CLOSED, GAP_PINNED = 0, 1, 2
#: Columns of the law parameters: dk, dc (linear); k_r, c_r (regular ballast),
#: k_g, c_g (the ballast under the gap), G (gap).
_L_DK, _L_DC, _L_KR, _L_CR, _L_KG, _L_CG, _L_GAP = range(7)
MAX_ACTIVE_SET = 40


@_jit
def _weighted(g: Real, hist: Real, dt: float) -> tuple[float, float]:
    """(lag-0 weight, history sum) of eq. (40) for the row ``g``: ``sum_{m>=1} W[m] hist[m-1]``.

    ``W = convolution_weights(g)``: force and Green function linear over each step.
    """
    n = g.size
    c = dt / 6.0
    total = 0.0
    for m in range(1, n - 1):
        total += c * (g[m - 1] + 4.0 * g[m] + g[m + 1]) * hist[m - 1]
    total += c * (2.0 * g[n - 1] + g[n - 2]) * hist[n - 2]
    return c * (2.0 * g[0] + g[1]), total


@_jit
def _defect_history(
    x_now: Real, xbuf: Real, pbuf: Real, rbuf: Real, head: int, dt: float, zone: float,
    rail1: Real, sl1: Real, nodes: Real, weights: Real, d: float,
    spos: Real, src_sl: npt.NDArray[np.int64], src_kind: npt.NDArray[np.int64], const_w: Real,
    b: Real, dmat: Real, emat: Real, fmat: Real, hvec: Real, row: Real, lwork: Real,
) -> None:  # fmt: skip
    """Rows and history sums of the defect sources and receivers for the step ahead.

    ``x_now[i]``: wheel i's new contact position; ``xbuf[i, head + m - 1]`` its
    position m steps ago and ``pbuf[2 N_t i + head + m - 1]`` its force then;
    ``rbuf[s, head + m - 1]`` source s's force. Adds the sources' history to the
    wheels' ``b``; fills ``dmat[i, s]`` (wheel i per source s now), ``emat[e, i]``
    (elementary receiver e per wheel i now), ``fmat[e, s]`` and ``hvec[e]`` (the
    receivers' known history). Interactions between a wheel and a sleeper more than
    ``zone`` apart are dropped.
    """
    n_wheels = x_now.size
    n_src = src_sl.size
    n_el = hvec.size
    n_lags = row.size
    # Wheel receivers <- defect sources (fixed source, the wheel's new position).
    for i in range(n_wheels):
        x = x_now[i]
        for s in range(n_src):
            j = src_sl[s]
            dmat[i, s] = 0.0
            if abs(x - spos[j]) > zone:
                continue
            xs = spos[j]
            for m in range(n_lags):
                # By reciprocity the rail at x per impulse on the sleeper is the
                # sleeper per impulse on the rail at x.
                g = _sleeper_entry(sl1, nodes, weights, d, xs, x, m, lwork)
                if src_kind[s] == 1:
                    g = _sleeper_entry(rail1, nodes, weights, d, xs, x, m, lwork) - g
                row[m] = g
            w0, total = _weighted(row, rbuf[s, head : head + n_lags - 1], dt)
            dmat[i, s] = w0
            b[i] += total
    # Elementary receivers <- constant rows of the sources, and <- the wheels.
    for e in range(n_el):
        j = e // 2
        xs = spos[j]
        h = 0.0
        for s in range(n_src):
            w0, total = _weighted(const_w[e, s], rbuf[s, head : head + n_lags - 1], dt)
            fmat[e, s] = w0
            h += total
        for i in range(n_wheels):
            base = 2 * n_lags * i + head
            past = xbuf[i, head : head + n_lags - 1]
            near = abs(x_now[i] - xs) <= zone
            for m in range(1, n_lags):
                if abs(past[m - 1] - xs) <= zone:
                    near = True
                    break
            emat[e, i] = 0.0
            if not near:
                continue
            for m in range(n_lags):
                xi = x_now[i] if m == 0 else past[m - 1]
                if abs(xi - xs) > zone:
                    row[m] = 0.0
                else:
                    row[m] = _sleeper_entry(rail1 if e % 2 == 0 else sl1, nodes, weights, d, xs,
                                            xi, m, lwork)  # fmt: skip
            w0, total = _weighted(row, pbuf[base : base + n_lags - 1], dt)
            emat[e, i] = w0
            h += total
        hvec[e] = h


@_jit
def _solve_multi(a: Real, rhs: Real) -> bool:
    """Solve ``a X = rhs`` in place (X into ``rhs``, several columns), partial pivoting."""
    n = a.shape[0]
    nc = rhs.shape[1]
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(a[r, c]) > abs(a[piv, c]):
                piv = r
        if a[piv, c] == 0.0 or not math.isfinite(a[piv, c]):
            return False
        if piv != c:
            for k in range(n):
                a[c, k], a[piv, k] = a[piv, k], a[c, k]
            for k in range(nc):
                rhs[c, k], rhs[piv, k] = rhs[piv, k], rhs[c, k]
        for r in range(c + 1, n):
            f = a[r, c] / a[c, c]
            if f == 0.0:
                continue
            for k in range(c, n):
                a[r, k] -= f * a[c, k]
            for k in range(nc):
                rhs[r, k] -= f * rhs[c, k]
    for c in range(n - 1, -1, -1):
        for k in range(nc):
            s = rhs[c, k]
            for q in range(c + 1, n):
                s -= a[c, q] * rhs[q, k]
            rhs[c, k] = s / a[c, c]
    return True


@_jit
def _law_coefficients(
    kind: int, law: Real, state: int, u1: float, u2: float, beta: float, dt: float
) -> tuple[float, float, float]:
    """(alpha, kappa, rho) of the law ``alpha R + kappa u = rho`` in its present state.

    The rate of u is BDF2, ``u' = beta u_n + gamma`` with ``beta = 3 / (2 dt)``
    (``beta = 0``: the static law).
    """
    gamma = 0.0 if beta == 0.0 else (u2 - 4.0 * u1) / (2.0 * dt)
    if kind == LAW_LINEAR:  # R = -(dk u + dc u')
        return 1.0, law[_L_DK] + law[_L_DC] * beta, -law[_L_DC] * gamma
    kr, cr, kg, cg, gap = law[_L_KR], law[_L_CR], law[_L_KG], law[_L_CG], law[_L_GAP]
    if state == GAP_PINNED:  # u = G, the force between 0 and the damper's jump
        return 0.0, 1.0, gap
    # R = (regular ballast force) - (the gap ballast's force, when closed)
    kappa = -(kr + cr * beta)
    rho = cr * gamma
    if state == GAP_CLOSED:
        kappa += kg + cg * beta
        rho += kg * gap - cg * gamma
    return 1.0, kappa, rho


@_jit
def _gap_update(
    law: Real, state: int, z: float, force: float, u1: float, u2: float, beta: float,
    dt: float,
) -> int:  # fmt: skip
    """Return the gap state consistent with the solution (z, R) of the present states."""
    kr, cr, kg, cg, gap = law[_L_KR], law[_L_CR], law[_L_KG], law[_L_CG], law[_L_GAP]
    gamma = 0.0 if beta == 0.0 else (u2 - 4.0 * u1) / (2.0 * dt)
    psi = kg * (z - gap) + cg * (beta * z + gamma)  # the closed ballast's force
    psi_gap = cg * (beta * gap + gamma)  # its value as the gap closes (the damper's jump)
    if state == GAP_OPEN:
        if z > gap and psi > 0.0:
            return GAP_CLOSED
        return GAP_OPEN
    if state == GAP_CLOSED:
        if z <= gap:
            return GAP_PINNED if psi_gap > 0.0 else GAP_OPEN
        if psi < 0.0:
            return GAP_OPEN
        return GAP_CLOSED
    contact = kr * gap + cr * (beta * gap + gamma) - force  # ballast force at z = G
    if contact < 0.0:
        return GAP_OPEN
    if contact > max(psi_gap, 0.0):
        return GAP_CLOSED
    return GAP_PINNED


@_jit
def _defect_solve(
    f: Real, comp: Real, params: Real, p: Real, iters: Real, solve_work: Real,
    dmat: Real, emat: Real, fmat: Real, hvec: Real,
    src_sl: npt.NDArray[np.int64], src_kind: npt.NDArray[np.int64],
    law_kind: npt.NDArray[np.int64], law: Real, ubuf: Real, gstate: npt.NDArray[np.int64],
    dt: float, b: Real, rnew: Real, unew: Real, work: Real,
) -> int:  # fmt: skip
    """Solve the wheels' contact laws and the defect laws of one step together.

    The defect laws (``alpha R + kappa u = rho``, u the law receiver, linear in the
    forces) are eliminated: ``R = r0 + Q P``, so the wheels see ``f - D r0`` and the
    compliance ``C + D Q`` and are solved by ``_solve_coupled``. Gap laws repeat this
    with their active set until it is consistent. Afterwards ``b`` includes ``D R``
    (so that ``w = A P + b``). ``ubuf[s] = (u_{n-1}, u_{n-2})``. Returns the
    active-set passes.
    """
    n = f.size
    ns = rnew.size
    # work rows: u0 (1), ep (n), fp (ns), mmat (ns), rhs (1 + n), f2 (1), c2 (n)
    u0 = work[0, :ns]
    ep = work[1 : 1 + ns, :n]
    fp = work[1 + ns : 1 + 2 * ns, :ns]
    mmat = work[1 + 2 * ns : 1 + 3 * ns, :ns]
    rhs = work[1 + 3 * ns : 1 + 4 * ns, : 1 + n]
    f2 = work[1 + 4 * ns, :n]
    c2 = work[2 + 4 * ns : 2 + 4 * ns + n, :n]
    for s in range(ns):
        es = 2 * src_sl[s] + 1
        er = es - 1
        pad = src_kind[s] == 1  # the pad's compression w - z; the ballast's z
        u0[s] = hvec[er] - hvec[es] if pad else hvec[es]
        for i in range(n):
            ep[s, i] = emat[er, i] - emat[es, i] if pad else emat[es, i]
        for t in range(ns):
            fp[s, t] = fmat[er, t] - fmat[es, t] if pad else fmat[es, t]
    beta = 1.5 / dt
    passes = 0
    while True:
        passes += 1
        for s in range(ns):
            alpha, kappa, rho = _law_coefficients(
                law_kind[s], law[s], gstate[s], ubuf[s, 0], ubuf[s, 1], beta, dt
            )
            for t in range(ns):
                mmat[s, t] = kappa * fp[s, t]
            mmat[s, s] += alpha
            rhs[s, 0] = rho - kappa * u0[s]
            for i in range(n):
                rhs[s, 1 + i] = -kappa * ep[s, i]
        if not _solve_multi(mmat, rhs):
            for s in range(ns):
                rnew[s] = math.nan
            return passes
        for i in range(n):
            s0 = f[i]
            for s in range(ns):
                s0 -= dmat[i, s] * rhs[s, 0]
            f2[i] = s0
            for j in range(n):
                c = comp[i, j]
                for s in range(ns):
                    c += dmat[i, s] * rhs[s, 1 + j]
                c2[i, j] = c
        _solve_coupled(f2, c2, params, p, iters, solve_work)
        for s in range(ns):
            r = rhs[s, 0]
            for j in range(n):
                r += rhs[s, 1 + j] * p[j]
            rnew[s] = r
        changed = False
        for s in range(ns):
            u = u0[s]
            for j in range(n):
                u += ep[s, j] * p[j]
            for t in range(ns):
                u += fp[s, t] * rnew[t]
            unew[s] = u
            if law_kind[s] == LAW_GAP:
                new = _gap_update(law[s], gstate[s], u, rnew[s], ubuf[s, 0], ubuf[s, 1], beta, dt)
                if new != gstate[s]:
                    gstate[s] = new
                    changed = True
        if not changed or passes >= MAX_ACTIVE_SET:
            break
    for i in range(n):
        for s in range(ns):
            b[i] += dmat[i, s] * rnew[s]
    return passes


@_jit
def _defect_push(
    head: int, x_now: Real, p: Real, rnew: Real, unew: Real, rbuf: Real, xbuf: Real,
    ubuf: Real, emat: Real, fmat: Real, hvec: Real, out: Real,
) -> None:  # fmt: skip
    """Store the step: forces and positions at ``head`` (the wheels' new head), law history.

    ``out`` (2 K_d + S): the elementary displacements (rail above and sleeper, per
    defect sleeper) and the correction forces.
    """
    n_lags = rbuf.shape[1] // 2
    for s in range(rnew.size):
        rbuf[s, head] = rnew[s]
        rbuf[s, head + n_lags] = rnew[s]
        ubuf[s, 1] = ubuf[s, 0]
        ubuf[s, 0] = unew[s]
        out[hvec.size + s] = rnew[s]
    for i in range(x_now.size):
        xbuf[i, head] = x_now[i]
        xbuf[i, head + n_lags] = x_now[i]
    for e in range(hvec.size):
        y = hvec[e]
        for i in range(p.size):
            y += emat[e, i] * p[i]
        for s in range(rnew.size):
            y += fmat[e, s] * rnew[s]
        out[e] = y
