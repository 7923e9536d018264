"""Time stepping of the wheel/rail interaction on the Green matrix, section 4.

A wheel rolls at speed V over the track; every step dt the contact point
moves by ``V dt``, one row of the Green matrix. Per step (eqs. (35)-(40)):

- the rail deflection at the contact point is the convolution of the force
  history with the Green matrix row, eq. (40) (force and Green function both
  linear over each step, Simpson-like weights); only the newest term depends
  on the unknown force ``P_n``: ``w_n = a_n P_n + b_n``;
- the wheel, eqs. (38)-(39): ``z_n = A_n - dt^2 P_n / (6 M_w)``;
- the Hertz law, eq. (4): ``P_n = C_H [z_n - w_n - z_r]_+^(3/2)``, a scalar
  equation monotone in ``P_n``, solved by a safeguarded Newton iteration on the
  contact deflection; ``P_n = 0`` exactly when the wheel leaves the rail.

Two couplings: ``"wheel"`` (the paper's; the wheel mass is inside and a
vehicle model may supply a time-varying static load ``P0(t)``) and
``"displacement"`` (a vehicle model owns the wheel and supplies ``z_w(t)``).

All displacements and forces are positive downward; ``z_r`` is positive for
a dip of the rail surface (docs/model.md, section 3).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from ._decimation import restored_rings, source_rings
from ._layout import (  # noqa: F401 - layouts re-used by the N-wheel stepper
    _F_P,
    _F_P0,
    _F_S,
    _F_V,
    _F_W,
    _F_Z,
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
from ._weights import (
    REPRESENTATIONS,
    WeightRows,
    default_weights,
    rows_from_green,
    weight_rows,
)
from .excitation import Excitation
from .green_matrix import GreenMatrix
from .parameters import Contact, Wheel

Real = npt.NDArray[np.float64]
COUPLINGS = ("wheel", "displacement")
CONTACT_LAWS = ("hertz", "linear")
INITIAL_STATES = ("rest", "preloaded")
# Names of the compiled kernel module, imported (with numba) only when first asked for.
_KERNEL_NAMES = ("HAVE_NUMBA", "_advance", "_history", "_jit", "_jit_sum", "_solve_contact")
_KERNEL: list = []


def __getattr__(name: str):  # noqa: ANN202 - PEP 562: keeps numba out of a plain import
    if name in _KERNEL_NAMES:
        from . import _stepper_kernel

        return getattr(_stepper_kernel, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _kernel():  # noqa: ANN202
    """Return the step loop: compiled ahead of time if built (no numba import), else JIT."""
    if not _KERNEL:
        from . import _aot

        module = _aot.load()
        if module is not None:
            flat = module.advance

            def advance(rail, sleeper, kernel, first, qbuf, qhead, buf, istate, fstate, params,  # noqa: ANN001, ANN202
                        dt, zr, p0, zw, out):  # fmt: skip
                flat(*rail, *sleeper, kernel, first, qbuf, qhead, buf, istate, fstate, params,
                     dt, zr, p0, zw, out)  # fmt: skip

            _KERNEL.append(advance)
        else:
            from ._stepper_kernel import _advance

            _KERNEL.append(_advance)
    return _KERNEL[0]


def round_tail(weights: Real, dt: float, after: float) -> Real:
    """Round the weights of lags at or beyond ``after`` seconds to float32 values.

    The far tail of a Green matrix row is small (beyond 10 ms under a tenth of the
    peak), so float32 there changes the default case's contact force by at most
    0.004 N in 197 kN (2e-8), while a row to stream shrinks from 32 to 17.6 KB.
    The C stepper of the FMU stores that tail as float32; this gives Python the
    very same doubles, so the two stay equal.
    """
    if not (math.isfinite(after) and after >= 0.0):
        raise ValueError(f"tail_float32_after must be a time >= 0 s, got {after!r}")
    split = min(weights.shape[1], max(1, round(after / dt)))
    out = weights.copy()
    out[:, split:] = out[:, split:].astype(np.float32).astype(np.float64)
    return out


def convolution_weights(green: Real, dt: float) -> Real:
    """Per-lag weights of eq. (40): ``w_n = sum_m weights[row, m] P_{n-m}``, m/N.

    With force and Green function linear over each step, the integral over
    one step of their product gives ``dt (g_a P_a / 3 + g_b P_b / 3 + g_a P_b
    / 6 + g_b P_a / 6)``; collected per force sample this is
    ``dt (g_{m-1} + 4 g_m + g_{m+1}) / 6`` inside and one-sided at both ends.
    """
    w = np.empty_like(green)
    w[:, 0] = (2.0 * green[:, 0] + green[:, 1]) / 6.0
    w[:, 1:-1] = (green[:, :-2] + 4.0 * green[:, 1:-1] + green[:, 2:]) / 6.0
    w[:, -1] = (2.0 * green[:, -1] + green[:, -2]) / 6.0
    return dt * w


@dataclasses.dataclass(frozen=True)
class StepResult:
    """The state after one step: time (s), position (m), force (N), displacements (m)."""

    time: float
    position: float
    force: float
    wheel_displacement: float
    rail_displacement: float
    sleeper_displacement: float
    in_contact: bool


@dataclasses.dataclass(frozen=True)
class StepperState:
    """A saved stepper state (for co-simulation masters that retry a step)."""

    buffer: Real
    istate: npt.NDArray[np.int64]
    fstate: Real
    # "decimated" rows: the filtered-force rings and their heads (derived from the
    # force history, kept so that a restored run continues bit for bit).
    rings: Real | None = None
    ring_heads: npt.NDArray[np.int64] | None = None


class Stepper:
    """Wheel/rail contact stepped in time on a Green matrix.

    Parameters
    ----------
    green : GreenMatrix
        The track Green matrix (fixes the speed V, the step dt and the memory).
    wheel : Wheel
        Wheel mass (coupling ``"wheel"``) and static load P0, N.
    contact : Contact
        Hertz constant; ``linear_stiffness`` for the linear law (None: the
        Hertz tangent at P0).
    coupling : {"wheel", "displacement"}
        ``"wheel"``: the wheel mass is inside, driven by P0(t).
        ``"displacement"``: the wheel displacement z_w(t) is an input.
    contact_law : {"hertz", "linear"}
        Eq. (4), or its linearisation about the static state (section 5.1),
        both without tension.
    start : float
        Track position of the contact point at t = 0, m; a multiple of
        ``V dt`` (0: above a sleeper, as in the paper).
    initial : {"rest", "preloaded"}
        ``"rest"``: the paper's start, everything at rest, geometric contact,
        P0 applied at t = 0 (a transient of 0.15-0.2 s). ``"preloaded"``: a
        force history of P0 over the whole memory and the matching static
        deflections, as if the wheel had been rolling for T.
    sleeper : bool
        Also convolve the sleeper matrix for the displacement of the sleeper
        nearest the contact point (NaN otherwise); it costs about a third more
        per step.
    weights : {"decimated", "shaped16", "exact", "mixed"}, optional
        How the convolution weights are held (:mod:`._history`). Default
        :func:`~._weights.default_weights` of dt and the band: ``"decimated"``
        where the step oversamples the band enough (dt <= 1 / (6.8 fmax): 51 us
        at the default 2872 Hz), else ``"shaped16"`` up to dt = 40 us, else
        ``"exact"``. ``"decimated"`` (:mod:`._decimation`): the lags below 3.2 ms
        and the last few in float64, the others interpolated from float32
        coefficients every D steps (D = 4 by default): 5.3 KiB per step instead of
        31 KiB, the contact force within 1.0e-7 of the exact weights at dt = 25 us
        (stepping is bound by memory bandwidth). ``"shaped16"``: the lags below
        3.2 ms and the last two in float64, the others 16-bit with second-order
        error feedback: 8.6 KiB per step, the contact force within 2.1e-7 of the
        exact weights at dt = 25 us even over a wheel flat that lifts the wheel off
        (7.8e-7 at 40 us; it grows about as dt squared). ``"exact"``: every weight
        float64. ``"mixed"``: float64 up to ``tail_float32_after``, float32 after.
    tail_float32_after : float, optional
        The lag time (s) from which ``"mixed"`` stores float32; giving it implies
        ``weights="mixed"`` (:func:`round_tail` gives the same doubles).
    """

    def __init__(
        self,
        green: GreenMatrix,
        wheel: Wheel,
        contact: Contact,
        *,
        coupling: str = "wheel",
        contact_law: str = "hertz",
        start: float = 0.0,
        initial: str = "rest",
        sleeper: bool = False,
        weights: str | None = None,
        tail_float32_after: float | None = None,
    ) -> None:
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling must be one of {', '.join(COUPLINGS)}, got {coupling!r}")
        if contact_law not in CONTACT_LAWS:
            raise ValueError(
                f"contact_law must be one of {', '.join(CONTACT_LAWS)}, got {contact_law!r}"
            )
        if initial not in INITIAL_STATES:
            raise ValueError(f"initial must be one of {', '.join(INITIAL_STATES)}, got {initial!r}")
        s = green.settings
        self.green = green
        self.wheel = wheel
        self.contact = contact
        self.coupling = coupling
        self.contact_law = contact_law
        self.initial = initial
        self.sleeper = bool(sleeper)
        self.speed = s.speed
        self.dt = s.dt
        self.step_length = s.speed * s.dt
        if not math.isfinite(start):
            raise ValueError(f"start must be a finite position in m, got {start!r}")
        k = start / self.step_length
        if abs(k - round(k)) > 1e-6:
            raise ValueError(
                f"start {start!r} m must be a multiple of the step V dt = "
                f"{self.step_length:.6g} m (nearest: {round(k) * self.step_length:.6g} m)"
            )
        self.start = float(start)
        self._start_index = round(k)
        if weights is None:
            weights = (
                "mixed" if tail_float32_after is not None
                else default_weights(s.dt, s.fmax_hz, green.rail.shape[1])
            )  # fmt: skip
        if weights not in REPRESENTATIONS:
            raise ValueError(
                f"weights must be one of {', '.join(REPRESENTATIONS)}, got {weights!r}"
            )
        split = 1
        if tail_float32_after is not None:
            if not (math.isfinite(tail_float32_after) and tail_float32_after >= 0.0):
                raise ValueError(
                    f"tail_float32_after must be a time >= 0 s, got {tail_float32_after!r}"
                )
            weights = "mixed"
            split = round(tail_float32_after / s.dt)
        elif weights == "mixed":
            raise ValueError('weights="mixed" needs tail_float32_after (s)')
        self.weights = weights
        self.tail_float32_after = tail_float32_after
        self.rail_rows: WeightRows = rows_from_green(green.rail, weights, s.dt, split, s.fmax_hz)
        self._row_sums = self.rail_rows.row_sums()
        # Without the sleeper output its weights are never read: skip the 32 MB.
        self.sleeper_rows: WeightRows = (
            rows_from_green(green.sleeper, weights, s.dt, split, s.fmax_hz)
            if self.sleeper
            else weight_rows(np.zeros((1, green.sleeper.shape[1])), "exact", s.dt)
        )
        self._sleeper_sums = self.sleeper_rows.row_sums() if self.sleeper else None
        self._one = (np.zeros(1), np.zeros(1), np.zeros(1), np.zeros((1, 5)))
        self._params = np.zeros(8)
        self.set_parameters(wheel, contact)
        self.reset(initial)

    def set_parameters(self, wheel: Wheel | None = None, contact: Contact | None = None) -> None:
        """Change the wheel or contact parameters, keeping the state (time, history).

        The linear law's reference point (P0 and its Hertz deflection) moves with
        the wheel's static load.
        """
        wheel = wheel or self.wheel
        contact = contact or self.contact
        p_ref = wheel.static_load
        k_lin = contact.linear_stiffness or contact.tangent_stiffness(p_ref)
        if self.contact_law == "linear" and not k_lin > 0.0:
            raise ValueError("the linear contact law needs a stiffness > 0 (static load 0 N?)")
        self._params[:] = [
            wheel.mass,
            contact.hertz_constant,
            1.0 if self.contact_law == "linear" else 0.0,
            k_lin,
            p_ref,
            (p_ref / contact.hertz_constant) ** (2.0 / 3.0),
            1.0 if self.coupling == "displacement" else 0.0,
            1.0 if self.sleeper else 0.0,
        ]
        self.wheel, self.contact = wheel, contact

    @property
    def linear_stiffness(self) -> float:
        """The k_H of the linear contact law, N/m."""
        return float(self._params[_P_KLIN])

    def hertz_deflection(self, load: float) -> float:
        """Contact deflection of the contact law under ``load`` (N), m."""
        if self.contact_law == "linear":
            return float(
                self._params[_P_DREF] + (load - self._params[_P_PREF]) / self._params[_P_KLIN]
            )
        return (max(load, 0.0) / self.contact.hertz_constant) ** (2.0 / 3.0)

    def reset(self, initial: str | None = None, roughness: float = 0.0) -> None:
        """Return to t = 0 in the ``initial`` state (default: the constructor's)."""
        initial = initial or self.initial
        if initial not in INITIAL_STATES:
            raise ValueError(f"initial must be one of {', '.join(INITIAL_STATES)}, got {initial!r}")
        n_rows, n_lags = self.green.rail.shape
        p0 = self.wheel.static_load
        self._buf = np.zeros(2 * n_lags)
        self._istate = np.array([0, 0, self._start_index % n_rows], dtype=np.int64)
        self._fstate = np.zeros(7)
        self._fstate[_F_P0] = p0
        self._fstate[_F_S] = 0.0 if self.sleeper else math.nan
        if initial == "preloaded":
            self._buf[:] = p0
            row = self._istate[_I_ROW0]
            w0 = p0 * self._row_sums[row]
            # Wheel velocity: it follows the static deflection line along the bay.
            ahead = p0 * self._row_sums[(row + 1) % n_rows]
            self._fstate[_F_W] = w0
            self._fstate[_F_S] = p0 * self._sleeper_sums[row] if self.sleeper else math.nan
            self._fstate[_F_P] = p0
            self._fstate[_F_Z] = w0 + self.hertz_deflection(p0) + roughness
            self._fstate[_F_V] = (ahead - w0) / self.dt
        self._fill_rings()
        self.initial = initial

    def _fill_rings(self, state: StepperState | None = None) -> None:
        """Set the filtered-force rings (``"decimated"``): a saved state's, else rebuilt."""
        self._decimation = restored_rings(state, getattr(self, "_decimation", None)) or (
            source_rings(self.rail_rows, self._buf, 1, int(self._istate[_I_HEAD]), self.n_steps)
        )

    # -- state ---------------------------------------------------------------------------
    @property
    def n_steps(self) -> int:
        """Steps taken since t = 0."""
        return int(self._istate[_I_STEP])

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self.n_steps * self.dt

    @property
    def position(self) -> float:
        """Track position of the contact point, m."""
        return self.start + self.n_steps * self.step_length

    @property
    def force(self) -> float:
        """Contact force P, N (downward on the rail)."""
        return float(self._fstate[_F_P])

    @property
    def wheel_displacement(self) -> float:
        """Wheel displacement z_w, m, downward."""
        return float(self._fstate[_F_Z])

    @property
    def wheel_velocity(self) -> float:
        """Wheel velocity, m/s, downward."""
        return float(self._fstate[_F_V])

    @property
    def rail_displacement(self) -> float:
        """Rail displacement at the contact point w, m, downward."""
        return float(self._fstate[_F_W])

    @property
    def sleeper_displacement(self) -> float:
        """Vertical displacement of the sleeper nearest the contact point, m, downward.

        NaN unless the stepper was made with ``sleeper=True``.
        """
        return float(self._fstate[_F_S])

    @property
    def in_contact(self) -> bool:
        """Whether the wheel touches the rail (P > 0)."""
        return self.force > 0.0

    def save_state(self) -> StepperState:
        """Return a copy of the whole state; :meth:`restore_state` brings it back."""
        _, _, qbuf, qhead = self._decimation
        return StepperState(self._buf.copy(), self._istate.copy(), self._fstate.copy(),
                            qbuf.copy(), qhead.copy())  # fmt: skip

    def restore_state(self, state: StepperState) -> None:
        """Return to a state from :meth:`save_state`."""
        if state.buffer.shape != self._buf.shape:
            raise ValueError("the state belongs to a stepper with another Green matrix")
        self._buf[:] = state.buffer
        self._istate[:] = state.istate
        self._fstate[:] = state.fstate
        self._fill_rings(state)

    # -- stepping ------------------------------------------------------------------------
    def positions(self, n_steps: int) -> Real:
        """Contact positions of the next ``n_steps`` steps, m."""
        return self.start + (self.n_steps + 1 + np.arange(n_steps)) * self.step_length

    def step(
        self,
        roughness: float = 0.0,
        *,
        static_load: float | None = None,
        wheel_displacement: float | None = None,
    ) -> StepResult:
        """Advance one time step dt.

        Parameters
        ----------
        roughness : float
            Irregularity z_r at the new contact point, m (positive: a dip).
        static_load : float, optional
            P0 at the new time, N (coupling "wheel"; default: the wheel's).
        wheel_displacement : float, optional
            z_w at the new time, m (required for coupling "displacement").
        """
        p0 = self.wheel.static_load if static_load is None else static_load
        if self.coupling == "displacement":
            if wheel_displacement is None:
                raise ValueError("coupling 'displacement' needs wheel_displacement at every step")
            zw = wheel_displacement
        elif wheel_displacement is not None:
            raise ValueError("wheel_displacement is an input only in coupling 'displacement'")
        else:
            zw = 0.0
        for name, value in (
            ("roughness", roughness),
            ("static_load", p0),
            ("wheel_displacement", zw),
        ):
            if not math.isfinite(value):
                raise ValueError(f"{name} is not finite ({value!r}); nothing was advanced")
        if p0 < 0.0:
            raise ValueError("static_load must be >= 0 N (downward); nothing was advanced")
        zr1, p01, zw1, out = self._one
        zr1[0], p01[0], zw1[0] = roughness, p0, zw
        _kernel()(
            self.rail_rows.arrays, self.sleeper_rows.arrays, *self._decimation, self._buf,
            self._istate, self._fstate,
            self._params, self.dt, zr1, p01, zw1, out,
        )  # fmt: skip
        p = float(out[0, _O_P])
        return StepResult(
            self.time,
            self.position,
            p,
            float(out[0, _O_ZW]),
            float(out[0, _O_W]),
            float(out[0, _O_S]),
            p > 0.0,
        )

    def advance(
        self,
        n_steps: int | None = None,
        *,
        roughness: npt.ArrayLike | None = None,
        excitation: Excitation | None = None,
        static_load: npt.ArrayLike | None = None,
        wheel_displacement: npt.ArrayLike | None = None,
    ) -> dict[str, Real]:
        """Advance several steps; inputs are given per step (or evaluated per step).

        Parameters
        ----------
        n_steps : int, optional
            Number of steps (else the length of the given input arrays).
        roughness : array_like, optional
            z_r at each new contact point, m.
        excitation : Excitation, optional
            Evaluated at each new contact point instead of ``roughness``.
        static_load, wheel_displacement : array_like, optional
            P0 (N) or z_w (m) at each new time.

        Returns
        -------
        dict of ndarray
            ``time``, ``position``, ``roughness``, ``force``,
            ``wheel_displacement``, ``rail_displacement``,
            ``sleeper_displacement``, ``iterations``.
        """
        lengths = {
            name: np.size(value)
            for name, value in (
                ("roughness", roughness),
                ("static_load", static_load),
                ("wheel_displacement", wheel_displacement),
            )
            if value is not None
        }
        if n_steps is None:
            if not lengths:
                raise ValueError("give n_steps or per-step input arrays")
            n_steps = next(iter(lengths.values()))
        if int(n_steps) != n_steps or n_steps < 0:
            raise ValueError(f"n_steps must be a whole number >= 0, got {n_steps!r}")
        n_steps = int(n_steps)
        for name, size in lengths.items():
            if size != n_steps:
                raise ValueError(f"{name} has {size} values for {n_steps} steps")
        if roughness is not None and excitation is not None:
            raise ValueError("give roughness or excitation, not both")
        x = self.positions(n_steps)
        if excitation is not None:
            zr = np.asarray(excitation(x), dtype=float)
        elif roughness is not None:
            zr = np.asarray(roughness, dtype=float).ravel()
        else:
            zr = np.zeros(n_steps)
        p0 = (
            np.full(n_steps, self.wheel.static_load)
            if static_load is None
            else np.asarray(static_load, dtype=float).ravel()
        )
        if self.coupling == "displacement":
            if wheel_displacement is None:
                raise ValueError("coupling 'displacement' needs wheel_displacement at every step")
            zw = np.asarray(wheel_displacement, dtype=float).ravel()
        else:
            if wheel_displacement is not None:
                raise ValueError("wheel_displacement is an input only in coupling 'displacement'")
            zw = np.zeros(n_steps)
        for name, arr in (("roughness", zr), ("static_load", p0), ("wheel_displacement", zw)):
            if not np.all(np.isfinite(arr)):
                bad = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ValueError(
                    f"{name} is not finite at step {bad} ({arr[bad]!r}); nothing was advanced"
                )
        if np.any(p0 < 0.0):
            raise ValueError("static_load must be >= 0 N (downward); nothing was advanced")
        out = np.empty((n_steps, 5))
        first = self.n_steps + 1
        _kernel()(
            self.rail_rows.arrays, self.sleeper_rows.arrays, *self._decimation, self._buf,
            self._istate, self._fstate,
            self._params, self.dt, np.ascontiguousarray(zr), np.ascontiguousarray(p0),
            np.ascontiguousarray(zw), out,
        )  # fmt: skip
        return {
            "time": (first + np.arange(n_steps)) * self.dt,
            "position": x,
            "roughness": zr,
            "force": out[:, _O_P],
            "wheel_displacement": out[:, _O_ZW],
            "rail_displacement": out[:, _O_W],
            "sleeper_displacement": out[:, _O_S],
            "iterations": out[:, _O_ITER],
        }
