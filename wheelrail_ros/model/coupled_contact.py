"""The contact laws of N wheels solved together, one time step (eq. (4) per wheel).

Per step the N unknown forces satisfy ``P_i = law_i(f_i - sum_j C_ij P_j)``: the
free approach ``f_i`` of wheel i less the rail's (and wheel's) deflection under it
from every wheel's new force (:mod:`~wheelrail_ros.model.vehicle_stepper`). Without
coupling (``C`` diagonal) each wheel is the scalar equation of the single-wheel
stepper, solved by its safeguarded Newton iteration. With coupling, a Newton
iteration on the contact deflections ``delta``, ``R(delta) = delta + C h(delta) - f``
with ``h`` the contact law (no tension), starts from the deflections the
prediction (the last step's forces) gives: a wheel without contact has ``h = 0``
and drops out of the Jacobian (the active set moves with the iterate). Each Newton
step backtracks until the residual decreases; should that fail, a nonlinear
Gauss-Seidel sweep of exact scalar solves is taken instead. Two Hertz wheels (a
bogie) take the same iteration written out in scalars (:func:`_solve_pair`, the
same operations in the same order, so the same bits); it hands back to the
general solver at the first step that would need the safeguard.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ._history import _jit_inline
from .parameters import Contact
from .stepper import (
    _P_DREF,
    _P_HERTZ,
    _P_KLIN,
    _P_LAW,
    _P_PREF,
    MAX_ITERATIONS,
    _jit,
    _solve_contact,
)

Real = npt.NDArray[np.float64]


# --------------------------------------------------------------------------- the coupled solve


# Kernel parameters of the laws past the wheels' (columns 8.. of a row of the vehicle
# stepper's parameters; the first 8 are the single-wheel stepper's layout).
_P_DAMP, _P_GAP, _P_KGAP, _P_DGAP = 8, 9, 10, 11
N_PARAMS = 12
LAW_HERTZ, LAW_LINEAR, LAW_PIECEWISE = 0.0, 1.0, 2.0


@_jit_inline
def _rate(delta: float, prev1: float, prev2: float, dt: float) -> tuple[float, float]:
    """Rate of the deflection and its slope in ``delta``: BDF2 on the step grid.

    ``(3 delta - 4 prev1 + prev2) / (2 dt)``, with the deflections one and two steps
    back: second order, as the convolutions of eq. (40) (a backward difference was
    first order, and its error dominated a defect's effect on the force). Two floats,
    not a row: a view made per call costs more than the law.
    """
    return (3.0 * delta - 4.0 * prev1 + prev2) / (2.0 * dt), 1.5 / dt


@_jit_inline
def _piecewise(
    delta: float, prev1: float, prev2: float, params: Real, dt: float
) -> tuple[float, float]:
    """Return force and slope of the piecewise-linear law (``LAW_PIECEWISE``) at ``delta``.

    ``P = P_ref + k (delta - delta_ref) + c delta'``, and while ``delta > gap`` also
    ``+ [k_gap (delta - gap) + c_gap delta']_+``: the gap's contact (a hanging sleeper
    on its ballast) pushes and never pulls. ``delta'`` is :func:`_rate` (BDF2).
    """
    rate, drate = _rate(delta, prev1, prev2, dt)
    p = params[_P_PREF] + params[_P_KLIN] * (delta - params[_P_DREF]) + params[_P_DAMP] * rate
    slope = params[_P_KLIN] + params[_P_DAMP] * drate
    if delta > params[_P_GAP]:
        extra = params[_P_KGAP] * (delta - params[_P_GAP]) + params[_P_DGAP] * rate
        if extra > 0.0:
            p += extra
            slope += params[_P_KGAP] + params[_P_DGAP] * drate
    return p, slope


@_jit
def _solve_law(
    free: float, compliance: float, params: Real, prev1: float, prev2: float, dt: float
) -> tuple[float, int]:
    """Solve ``P = law(free - compliance P)`` for one unknown of any law: (P, iterations).

    ``prev1``, ``prev2``: the unknown's deflections one and two steps back (the rate
    terms of ``LAW_PIECEWISE``; unused by the wheels' laws).
    """
    if params[_P_LAW] != LAW_PIECEWISE:
        return _solve_contact(free, compliance, params)
    # Affine on each side of the gap: P = alpha + beta delta; take the consistent side.
    # The rate is affine too: delta' = r1 delta + r0.
    r0, r1 = _rate(0.0, prev1, prev2, dt)
    alpha = params[_P_PREF] - params[_P_KLIN] * params[_P_DREF] + params[_P_DAMP] * r0
    beta = params[_P_KLIN] + params[_P_DAMP] * r1
    delta = (free - compliance * alpha) / (1.0 + compliance * beta)
    if delta <= params[_P_GAP]:
        return alpha + beta * delta, 1
    open_p = alpha + beta * delta
    alpha += params[_P_DGAP] * r0 - params[_P_KGAP] * params[_P_GAP]
    beta += params[_P_KGAP] + params[_P_DGAP] * r1
    delta = (free - compliance * alpha) / (1.0 + compliance * beta)
    if params[_P_KGAP] * (delta - params[_P_GAP]) + params[_P_DGAP] * (r1 * delta + r0) < 0.0:
        return open_p, 3  # past the gap but the contact would pull: it is open
    return alpha + beta * delta, 2


@_jit_inline
def _hertz(delta: float, ch: float) -> tuple[float, float]:
    """Hertz force and slope at ``delta`` (eq. (4)), the ``LAW_HERTZ`` case of :func:`_law`."""
    if delta <= 0.0:
        return 0.0, 0.0
    root = math.sqrt(delta)
    return ch * delta * root, 1.5 * ch * root


@_jit_inline
def _law(
    delta: float, params: Real, prev1: float, prev2: float, dt: float
) -> tuple[float, float]:
    """Force and its slope at the deflection ``delta`` (eq. (4), linear, or piecewise)."""
    if params[_P_LAW] == LAW_PIECEWISE:
        return _piecewise(delta, prev1, prev2, params, dt)
    if params[_P_LAW] == 1.0:
        p = params[_P_PREF] + params[_P_KLIN] * (delta - params[_P_DREF])
        if p > 0.0:
            return p, params[_P_KLIN]
        return 0.0, 0.0
    return _hertz(delta, params[_P_HERTZ])


@_jit_inline
def _residual(
    delta: Real, f: Real, comp: Real, params: Real, p: Real, res: Real, slope: Real, prev: Real,
    dt: float,
) -> float:  # fmt: skip
    """``R = delta + C h(delta) - f`` into ``res``, ``h`` into ``p``, ``h'`` into ``slope``.

    Returns max |R|.
    """
    n = delta.size
    for j in range(n):
        p[j], slope[j] = _law(delta[j], params[j], prev[j, 0], prev[j, 1], dt)
    worst = 0.0
    for i in range(n):
        s = delta[i] - f[i]
        for j in range(n):
            s += comp[i, j] * p[j]
        res[i] = s
        worst = max(worst, abs(s))
    return worst


@_jit_inline
def _newton_step(jac: Real, comp: Real, slope: Real, res: Real, step: Real) -> bool:
    """Solve ``(I + C diag(h')) step = -R`` into ``step`` (the Newton step); False if singular."""
    n = res.size
    if n == 2:  # the bogie: Cramer's rule
        a = 1.0 + comp[0, 0] * slope[0]
        b = comp[0, 1] * slope[1]
        c = comp[1, 0] * slope[0]
        d = 1.0 + comp[1, 1] * slope[1]
        det = a * d - b * c
        if det == 0.0 or not math.isfinite(det):
            return False
        step[0] = (-res[0] * d + res[1] * b) / det
        step[1] = (-res[1] * a + res[0] * c) / det
        return True
    for i in range(n):
        for j in range(n):
            jac[i, j] = comp[i, j] * slope[j]
        jac[i, i] += 1.0
        step[i] = -res[i]
    return _lin_solve(jac, step)


@_jit
def _lin_solve(jac: Real, rhs: Real) -> bool:
    """Solve ``jac x = rhs`` in place (x into ``rhs``), Gaussian elimination with pivoting."""
    n = rhs.size
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(jac[r, c]) > abs(jac[piv, c]):
                piv = r
        if jac[piv, c] == 0.0 or not math.isfinite(jac[piv, c]):
            return False
        if piv != c:
            for k in range(n):
                jac[c, k], jac[piv, k] = jac[piv, k], jac[c, k]
            rhs[c], rhs[piv] = rhs[piv], rhs[c]
        for r in range(c + 1, n):
            m = jac[r, c] / jac[c, c]
            for k in range(c, n):
                jac[r, k] -= m * jac[c, k]
            rhs[r] -= m * rhs[c]
    for c in range(n - 1, -1, -1):
        s = rhs[c]
        for k in range(c + 1, n):
            s -= jac[c, k] * rhs[k]
        rhs[c] = s / jac[c, c]
    return True


@_jit
def _solve_pair(f: Real, comp: Real, params: Real, p: Real, iters: Real) -> bool:
    """:func:`_solve_newton` for two Hertz unknowns, in scalars; False where it needs the safeguard.

    The same operations in the same order as the general iteration (so the same
    forces, bit for bit) without its arrays and calls, which cost more than the
    arithmetic of two wheels (0.14 us a solve against 0.51 us). It stops, touching
    nothing, at the first Newton step that is singular or whose backtracking fails:
    the general solver then takes the step from the start.
    """
    c00, c01, c10, c11 = comp[0, 0], comp[0, 1], comp[1, 0], comp[1, 1]
    f0, f1 = f[0], f[1]
    ch0, ch1 = params[0, _P_HERTZ], params[1, _P_HERTZ]
    d0 = f0 - c00 * p[0] - c01 * p[1]
    d1 = f1 - c10 * p[0] - c11 * p[1]
    scale = max(max(0.0, abs(f0), abs(d0)), abs(f1), abs(d1))
    tol = 1e-14 * scale
    h0, s0 = _hertz(d0, ch0)
    h1, s1 = _hertz(d1, ch1)
    r0 = d0 - f0 + c00 * h0 + c01 * h1
    r1 = d1 - f1 + c10 * h0 + c11 * h1
    norm = max(max(0.0, abs(r0)), abs(r1))
    extra = 0
    while norm > tol and extra < MAX_ITERATIONS:
        extra += 1
        a = 1.0 + c00 * s0
        b = c01 * s1
        c = c10 * s0
        d = 1.0 + c11 * s1
        det = a * d - b * c
        if det == 0.0 or not math.isfinite(det):
            return False
        step0 = (-r0 * d + r1 * b) / det
        step1 = (-r1 * a + r0 * c) / det
        t = 1.0
        accepted = False
        for _ in range(40):
            t0 = d0 + t * step0
            t1 = d1 + t * step1
            h0, s0 = _hertz(t0, ch0)
            h1, s1 = _hertz(t1, ch1)
            r0 = t0 - f0 + c00 * h0 + c01 * h1
            r1 = t1 - f1 + c10 * h0 + c11 * h1
            new = max(max(0.0, abs(r0)), abs(r1))
            if new < norm:
                accepted = True
                break
            t *= 0.5
        if not accepted:
            return False
        moved = max(max(0.0, abs(t0 - d0)), abs(t1 - d1))
        d0, d1 = t0, t1
        norm = new
        if moved <= 4e-16 * scale:
            break
    p[0] = _hertz(d0, ch0)[0]
    p[1] = _hertz(d1, ch1)[0]
    iters[0] = extra
    iters[1] = extra
    return True


@_jit
def _solve_coupled(
    f: Real, comp: Real, params: Real, p: Real, iters: Real, work: Real, prev: Real, dt: float
) -> None:
    """Solve ``P_i = law_i(f_i - sum_j comp_ij P_j)`` into ``p``, iterations into ``iters``.

    On entry ``p`` holds a prediction of the forces (the last step's; zeros will
    do), the start of the Newton iteration. ``work`` is scratch of shape (5 + n, n);
    ``prev`` the previous deflections (the rate terms of ``LAW_PIECEWISE``) and
    ``dt`` the step. Without coupling each unknown is its scalar solve; two Hertz
    wheels take :func:`_solve_pair`.
    """
    n = f.size
    coupled = False
    for i in range(n):
        for j in range(n):
            if j != i and comp[i, j] != 0.0:
                coupled = True
    if not coupled:
        for i in range(n):  # each wheel is exactly a single wheel
            p[i], iters[i] = _solve_law(f[i], comp[i, i], params[i], prev[i, 0], prev[i, 1], dt)
        return
    if n == 2 and params[0, _P_LAW] == LAW_HERTZ and params[1, _P_LAW] == LAW_HERTZ:
        if _solve_pair(f, comp, params, p, iters):
            return
    _solve_newton(f, comp, params, p, iters, work, prev, dt)


@_jit
def _solve_newton(
    f: Real, comp: Real, params: Real, p: Real, iters: Real, work: Real, prev: Real, dt: float
) -> None:
    """Solve the coupled step of :func:`_solve_coupled` for any laws (module docstring)."""
    n = f.size
    delta, res, trial, step, slope = work[0], work[1], work[2], work[3], work[4]
    jac = work[5:]
    # The contact deflections the prediction gives, then Newton on them.
    scale = 0.0
    for i in range(n):
        s = f[i]
        for j in range(n):
            s -= comp[i, j] * p[j]
        delta[i] = s
        scale = max(scale, abs(f[i]), abs(s))
    tol = 1e-14 * scale
    norm = _residual(delta, f, comp, params, p, res, slope, prev, dt)
    extra = 0
    while norm > tol and extra < MAX_ITERATIONS:
        extra += 1
        accepted = False
        new = norm
        if _newton_step(jac, comp, slope, res, step):
            t = 1.0
            for _ in range(40):
                for i in range(n):
                    trial[i] = delta[i] + t * step[i]
                new = _residual(trial, f, comp, params, p, res, slope, prev, dt)
                if new < norm:
                    accepted = True
                    break
                t *= 0.5
        if accepted:
            moved = 0.0
            for i in range(n):
                moved = max(moved, abs(trial[i] - delta[i]))
                delta[i] = trial[i]
            norm = new
            if moved <= 4e-16 * scale:
                break
            continue
        # Safeguard: one nonlinear Gauss-Seidel sweep of exact scalar solves.
        for i in range(n):
            s = f[i]
            for j in range(n):
                if j != i:
                    s -= comp[i, j] * _law(delta[j], params[j], prev[j, 0], prev[j, 1], dt)[0]
            pi, _ = _solve_law(s, comp[i, i], params[i], prev[i, 0], prev[i, 1], dt)
            delta[i] = s - comp[i, i] * pi
        new = _residual(delta, f, comp, params, p, res, slope, prev, dt)
        if not new < norm:
            norm = new
            break  # at round-off: nothing decreases any more
        norm = new
    _residual(delta, f, comp, params, p, res, slope, prev, dt)
    for i in range(n):
        iters[i] = extra


def solve_coupled_contact(
    free: npt.ArrayLike,
    compliance: npt.ArrayLike,
    contacts: Sequence[Contact],
    *,
    contact_law: str = "hertz",
    static_loads: Sequence[float] | None = None,
) -> tuple[Real, Real]:
    """Solve ``P_i = law_i(free_i - sum_j compliance_ij P_j)`` for N wheels (no tension).

    Parameters
    ----------
    free : array_like, shape (N,)
        Free approaches ``f_i``, m (positive: towards the rail).
    compliance : array_like, shape (N, N)
        ``C_ij``, m/N: the deflection at contact i per unit force at j this step.
    contacts : sequence of Contact
        The wheels' contacts (Hertz constants; linear stiffness for the linear law).
    contact_law : {"hertz", "linear"}
        Eq. (4) or its linearisation about the static loads.
    static_loads : sequence of float, optional
        The wheels' P0, N, the linear law's reference (required for it).

    Returns
    -------
    (forces, iterations) : ndarray, ndarray
        P_i (N) and the iterations spent per wheel.
    """
    f = np.ascontiguousarray(free, dtype=float).ravel()
    n = f.size
    comp = np.ascontiguousarray(compliance, dtype=float).reshape(n, n)
    loads = [0.0] * n if static_loads is None else list(static_loads)
    params = np.zeros((n, N_PARAMS))
    for i, contact in enumerate(contacts):
        params[i, :8] = _contact_params(contact, loads[i], contact_law, 1.0, "wheel")
    p = np.zeros(n)
    iters = np.zeros(n)
    _solve_coupled(f, comp, params, p, iters, np.zeros((5 + n, n)), np.zeros((n, 2)), 1.0)
    return p, iters


@dataclasses.dataclass(frozen=True)
class SourceLaw:
    """The law of an unknown past the wheels (a local support defect's correction force).

    In terms of the displacement ``w`` at the unknown's receiver (downward) and its
    rate, BDF2 on the step grid ``(3 w_n - 4 w_{n-1} + w_{n-2}) / (2 dt)`` (second
    order, as the convolutions), the force is::

        P = p_ref - stiffness (w - w_ref) - damping dw/dt
            + [w < -gap] [-(gap_stiffness (w + gap) + gap_damping dw/dt)]_+

    the gap's term a contact that pushes, never pulls (a hanging sleeper meeting its
    ballast). With every gap term 0 it is linear; a gap makes it
    piecewise linear, switching where ``w = -gap``. The stepper solves it together
    with the wheels' contact laws (``LAW_PIECEWISE``: the solver's deflection is
    ``delta = -w``, so ``w < -gap`` is ``delta > gap``).

    Attributes
    ----------
    stiffness, damping : float
        N/m and N s/m.
    p_ref, w_ref : float
        The force (N) at ``w = w_ref`` (m), at rest.
    gap, gap_stiffness, gap_damping : float
        The switch (m) and what is added beyond it (N/m, N s/m); gap = inf: none.
    """

    stiffness: float = 0.0
    damping: float = 0.0
    p_ref: float = 0.0
    w_ref: float = 0.0
    gap: float = math.inf
    gap_stiffness: float = 0.0
    gap_damping: float = 0.0

    def params(self) -> Real:
        """Return the row of kernel parameters (``N_PARAMS`` values)."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) or (f.name == "gap" and value == math.inf)):
                raise ValueError(f"SourceLaw.{f.name} must be finite, got {value!r}")
        row = np.zeros(N_PARAMS)
        row[_P_LAW] = LAW_PIECEWISE
        row[_P_PREF] = self.p_ref
        row[_P_KLIN] = self.stiffness
        row[_P_DREF] = -self.w_ref
        row[_P_DAMP] = self.damping
        row[_P_GAP] = self.gap if self.gap != math.inf else np.finfo(float).max
        row[_P_KGAP] = self.gap_stiffness
        row[_P_DGAP] = self.gap_damping
        return row


def _contact_params(
    contact: Contact, static_load: float, contact_law: str, mass: float, coupling: str
) -> list[float]:
    """One row of kernel parameters, the single-wheel stepper's layout."""
    k_lin = contact.linear_stiffness or contact.tangent_stiffness(static_load)
    if contact_law == "linear" and not k_lin > 0.0:
        raise ValueError("the linear contact law needs a stiffness > 0 (static load 0 N?)")
    return [
        mass,
        contact.hertz_constant,
        1.0 if contact_law == "linear" else 0.0,
        k_lin,
        static_load,
        (static_load / contact.hertz_constant) ** (2.0 / 3.0),
        1.0 if coupling == "displacement" else 0.0,
        0.0,
    ]
