"""N wheels on one rail, coupled through the track: the stepper of section 4 for a vehicle.

Wheel i rolls ``a_i`` behind the leading wheel (``a_0 = 0``); all move at V. With
the leading contact point at ``x_n`` after step n, wheel i's is at ``x_n - a_i``.
The rail deflection under wheel i is the sum over the wheels j of the
convolution of wheel j's force history with the cross Green matrix ``G_ij``
(eq. (40) with the load at another wheel)::

    w_i,n = sum_j sum_m W_ij[row, m] P_j,n-m = sum_j A_ij P_j,n + b_i,n

with the weights ``W = convolution_weights(G)`` of the single wheel, ``A_ij`` their
lag-0 column and ``b_i`` the known history. Each wheel has its own mass, static
load and Hertz contact (eq. (4)), so per step the N forces satisfy N coupled
equations ``P_i = C_H,i [f_i - sum_j C_ij P_j]_+^(3/2)``, with ``f_i`` the free
approach (wheel, history and irregularity) and ``C = A + diag(dt^2 / (6 M_i))``
(coupling ``"wheel"``; ``C = A`` in coupling ``"displacement"``).
:mod:`~.coupled_contact` solves them (a safeguarded Newton iteration with an active
set; uncoupled wheels are solved exactly as single wheels).

Design (see ``docs/multi_wheel.md``). The kernel (:mod:`~._vehicle_kernel`) is
organised around *unknowns*, each a source (a force whose history is convolved,
one ring buffer each) and a receiver (a displacement that enters its law); the
first N are the wheels' contact points. Per step it (1) takes, for each
receiver/source pair, weight terms from a *row provider* (:mod:`~.green_rows`),
(2) sums the histories, (3) solves the unknowns together, (4) pushes the new
forces into the ring buffers. Only the provider knows the speed, the track's
periodicity or the defects: :class:`~.green_rows.PeriodicRows` for one speed
(row ``(n + shift_ij) mod N_g`` of matrix ``pair_index[i, j]``),
:mod:`~.speed_rows` for a speed that changes (the contact position is then an
input per step), and a defect provider adds K sources/receivers whose laws
(:class:`~.coupled_contact.SourceLaw`) join step (3).

All displacements and forces are positive downward; ``z_r`` is positive for a
dip of the rail surface.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ._decimation import restored_rings, source_rings
from ._vehicle_inputs import kernel_input, lead_trajectory, per_wheel, step_inputs
from ._vehicle_kernel import _advance_vehicle, kernel_work
from .coupled_contact import N_PARAMS, SourceLaw, _contact_params
from .excitation import Excitation
from .green_rows import PRECISIONS, PeriodicRows, row_sums, static_rows
from .parameters import Contact, Wheel
from .stepper import (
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
    _O_W,
    _O_ZW,
    _P_DREF,
    _P_HERTZ,
    _P_KLIN,
    _P_PREF,
    CONTACT_LAWS,
    COUPLINGS,
    INITIAL_STATES,
)
from .vehicle_green import VehicleGreen

Real = npt.NDArray[np.float64]

__all__ = ["PRECISIONS", "VehicleStepResult", "VehicleStepper", "VehicleStepperState"]


# --------------------------------------------------------------------------- the stepper


@dataclasses.dataclass(frozen=True)
class VehicleStepResult:
    """The state after one step: time (s), and per wheel positions (m), forces (N), ... (m)."""

    time: float
    position: Real
    force: Real
    wheel_displacement: Real
    rail_displacement: Real
    in_contact: npt.NDArray[np.bool_]


@dataclasses.dataclass(frozen=True)
class VehicleStepperState:
    """A saved state of a :class:`VehicleStepper` (for masters that retry a step)."""

    buffer: Real
    istate: npt.NDArray[np.int64]
    fstate: Real
    positions: Real | None = None
    speed: float = math.nan
    # "decimated" rows: the sources' filtered-force rings and their heads.
    rings: Real | None = None
    ring_heads: npt.NDArray[np.int64] | None = None


class VehicleStepper:
    """N wheels on one rail stepped in time together, coupled through the track.

    Parameters
    ----------
    green : VehicleGreen or row provider
        The cross Green matrices of the wheel offsets at one speed (fix V, dt, the
        memory and the offsets ``a_i``), or a row provider (:mod:`~.green_rows`):
        :class:`~.speed_rows.SpeedRows` for a speed that changes, or one that adds
        local support defects. A provider has an ``offsets`` attribute.
    wheels : Wheel or sequence of Wheel
        Mass and static load P0 per wheel (one for all, or one each).
    contacts : Contact or sequence of Contact
        Hertz constant (and linear k_H) per wheel.
    coupling : {"wheel", "displacement"}
        As :class:`~wheelrail_ros.model.stepper.Stepper`, for every wheel:
        ``"wheel"``, the wheel masses are inside, driven by P0_i(t);
        ``"displacement"``, the wheel displacements z_w,i(t) are inputs.
    contact_law : {"hertz", "linear"}
        Eq. (4) or its linearisation about each wheel's static load.
    start : float
        Track position of the *leading* contact point at t = 0, m; wheel i is at
        ``start - a_i``. At one speed (a :class:`VehicleGreen`) a multiple of V dt.
    initial : {"rest", "preloaded"}
        ``"rest"``: everything at rest, geometric contact, the loads applied at
        t = 0. ``"preloaded"``: every wheel's force history is its P0 over the
        whole memory, with the static deflections of all wheels together (each
        wheel sits in the deflection line of the others), as if the vehicle had
        rolled at ``speed`` for T.
    precision : {"double", "mixed"}
        With a :class:`VehicleGreen`: ``"double"``, every weight in float64;
        ``"mixed"``, the weights of each wheel's own matrix from
        ``tail_float32_after`` on, and those of the cross matrices from lag 1 on,
        are stored as float32 (80 instead of 128 MB for a bogie, the contact force
        within 0.003 N in 100 kN, ``docs/multi_wheel.md``). A provider has its own.
    tail_float32_after : float
        With ``"mixed"``: the lag (s) from which a wheel's own weights are float32.
    weights : {"shaped16", "decimated", "exact", "mixed"}, optional
        With a :class:`VehicleGreen`: the representation (:mod:`._history`); default
        ``"mixed"`` for ``precision="mixed"``, else :class:`~.green_rows.PeriodicRows`'.
    speed : float, optional
        The speed at t = 0 (and before it, for the preloaded history), m/s; with
        a provider that serves a range of speeds (default: the lowest). A
        :class:`VehicleGreen` fixes it.
    laws : sequence of SourceLaw, optional
        The laws of the provider's unknowns past the wheels (one each).
    """

    def __init__(
        self,
        green: VehicleGreen | Any,
        wheels: Wheel | Sequence[Wheel],
        contacts: Contact | Sequence[Contact],
        *,
        coupling: str = "wheel",
        contact_law: str = "hertz",
        start: float = 0.0,
        initial: str = "rest",
        precision: str = "double",
        tail_float32_after: float = 0.01,
        weights: str | None = None,
        speed: float | None = None,
        laws: Sequence[SourceLaw] = (),
    ) -> None:
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling must be one of {', '.join(COUPLINGS)}, got {coupling!r}")
        if contact_law not in CONTACT_LAWS:
            raise ValueError(
                f"contact_law must be one of {', '.join(CONTACT_LAWS)}, got {contact_law!r}"
            )
        if initial not in INITIAL_STATES:
            raise ValueError(f"initial must be one of {', '.join(INITIAL_STATES)}, got {initial!r}")
        if isinstance(green, VehicleGreen):
            rows: Any = PeriodicRows(green, precision, tail_float32_after, weights)
            self.green: VehicleGreen | None = green
            offsets = green.offsets
        else:
            rows, self.green, offsets = green, getattr(green, "green", None), green.offsets
        self.rows = rows
        self._static = static_rows(rows)
        self.weights = self._static.representation
        self.n_wheels = len(offsets)
        self.offsets = np.asarray(offsets, dtype=float)
        self.n_unknowns = int(rows.n_unknowns)
        if self.n_unknowns != self.n_wheels + len(laws):
            raise ValueError(
                f"the row provider has {self.n_unknowns} unknowns: {self.n_wheels} wheels "
                f"and {self.n_unknowns - self.n_wheels} more, but {len(laws)} laws were given"
            )
        self.laws = tuple(laws)
        self.coupling = coupling
        self.contact_law = contact_law
        self.dt = float(rows.dt)
        self.speed_range = tuple(float(v) for v in rows.speed_range)
        v0 = self.speed_range[0] if speed is None else float(speed)
        if not (math.isfinite(v0) and self._in_range(np.array([v0])).all()):
            raise ValueError(
                f"speed {speed!r} m/s is outside the range {self._range_text()} of the matrices"
            )
        self.speed = v0
        self.step_length = v0 * self.dt
        if not math.isfinite(start):
            raise ValueError(f"start must be a finite position in m, got {start!r}")
        if isinstance(rows, PeriodicRows):
            k = start / rows.step_length
            if abs(k - round(k)) > 1e-6:
                raise ValueError(
                    f"start {start!r} m must be a multiple of the step V dt = "
                    f"{rows.step_length:.6g} m (nearest: {round(k) * rows.step_length:.6g} m)"
                )
        self.start = float(start)
        n, u = self.n_wheels, self.n_unknowns
        self._params = np.zeros((u, N_PARAMS))
        for q, law in enumerate(self.laws):
            self._params[n + q] = law.params()
        self._work = kernel_work(u, self.rows.lo, self.rows.hi)
        self.wheels: list[Wheel] = per_wheel("wheels", wheels, n)
        self.contacts: list[Contact] = per_wheel("contacts", contacts, n)
        self.set_parameters(self.wheels, self.contacts)
        self.initial = initial
        self.reset(initial)

    def _in_range(self, v: Real) -> npt.NDArray[np.bool_]:
        lo, hi = self.speed_range
        return (v >= lo * (1.0 - 1e-9)) & (v <= hi * (1.0 + 1e-9))

    def _range_text(self) -> str:
        return "[{:g}, {:g}] m/s".format(*self.speed_range)

    # -- parameters ----------------------------------------------------------------------
    def set_parameters(
        self,
        wheels: Wheel | Sequence[Wheel] | None = None,
        contacts: Contact | Sequence[Contact] | None = None,
    ) -> None:
        """Change the wheels' or contacts' parameters (one for all, or one each), keeping the state.

        The linear law's reference point moves with each wheel's static load.
        """
        n = self.n_wheels
        new_wheels = self.wheels if wheels is None else per_wheel("wheels", wheels, n)
        new_contacts = self.contacts if contacts is None else per_wheel("contacts", contacts, n)
        params = np.array(
            [
                _contact_params(c, w.static_load, self.contact_law, w.mass, self.coupling)
                for w, c in zip(new_wheels, new_contacts, strict=True)
            ]
        )
        self._params[:n, : params.shape[1]] = params
        self.wheels, self.contacts = new_wheels, new_contacts

    @property
    def static_loads(self) -> Real:
        """The wheels' P0, N."""
        return np.array([w.static_load for w in self.wheels])

    @property
    def linear_stiffness(self) -> Real:
        """The k_H of the linear contact law per wheel, N/m."""
        return self._params[: self.n_wheels, _P_KLIN].copy()

    def hertz_deflection(self, i: int, load: float) -> float:
        """Contact deflection of wheel i's contact law under ``load`` (N), m."""
        prm = self._params[i]
        if self.contact_law == "linear":
            return float(prm[_P_DREF] + (load - prm[_P_PREF]) / prm[_P_KLIN])
        return (max(load, 0.0) / prm[_P_HERTZ]) ** (2.0 / 3.0)

    def _row_sums(self, xs: Real, first: int) -> Real:
        """``sum_m W_us[m]`` per pair for the steps of ``xs`` (the provider's convention)."""
        return row_sums(self.rows, self._static, xs, first)

    def reset(self, initial: str | None = None, roughness: npt.ArrayLike = 0.0) -> None:
        """Return to t = 0 in the ``initial`` state (default: the constructor's).

        ``roughness``: z_r under each wheel at t = 0 (one value or one per wheel), m; a
        preloaded wheel sits on it. The history before t = 0 is at the constructor's speed.
        """
        initial = initial or self.initial
        if initial not in INITIAL_STATES:
            raise ValueError(f"initial must be one of {', '.join(INITIAL_STATES)}, got {initial!r}")
        n, u = self.n_wheels, self.n_unknowns
        zr = np.broadcast_to(np.asarray(roughness, dtype=float), (n,))
        n_lags = int(self.rows.n_lags)
        p0 = self.static_loads
        self._buf = np.zeros(u * 2 * n_lags)
        self._istate = np.array([0, 0, 0, n_lags, 0], np.int64)
        self._fstate = np.zeros((u, 7))
        self._fstate[:n, _F_P0] = p0
        self._fstate[:n, _F_S] = math.nan
        # The leading contact point before t = 0, at the initial speed: lag m at xs[-1 - m].
        self._xs = self.start - self.step_length * np.arange(n_lags - 1, -1, -1, dtype=float)
        self._v = self.speed
        if initial == "preloaded":
            self._buf[: n * 2 * n_lags] = np.repeat(p0, 2 * n_lags)
            # x_{-N_t} .. x_1: step 0 (now) and step 1 (ahead), each after n_lags positions.
            ext = self.start - self.step_length * np.arange(n_lags, -2, -1, dtype=float)
            ext[n_lags] = self.start
            sums = self._row_sums(ext[:-1], 0), self._row_sums(ext[1:], 1)
            loads = self.rows.preload(self, sums[0][0], p0) if u > n else p0  # defects
            now, nxt = sums[0][0, :n, : loads.size], sums[1][0, :n, : loads.size]
            for i in range(n):
                w0 = float(now[i] @ loads)
                self._fstate[i, _F_W] = w0
                self._fstate[i, _F_P] = p0[i]
                self._fstate[i, _F_Z] = w0 + self.hertz_deflection(i, p0[i]) + zr[i]
                # The wheel follows the static deflection line along the bay.
                self._fstate[i, _F_V] = (float(nxt[i] @ loads) - w0) / self.dt
        self._fill_rings()
        self.initial = initial

    def _fill_rings(self, state: VehicleStepperState | None = None) -> None:
        """Set the filtered-force rings (``"decimated"``): a saved state's, else rebuilt."""
        head, u = int(self._istate[_I_HEAD]), self.n_unknowns
        self._decimation = restored_rings(state, getattr(self, "_decimation", None)) or (
            source_rings(self._static, self._buf, u, head, self.n_steps))  # fmt: skip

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
    def lead_position(self) -> float:
        """Track position of the leading wheel's contact point, m."""
        return float(self._xs[-1])

    @property
    def current_speed(self) -> float:
        """The speed of the last step, m/s (the initial speed before the first)."""
        return float(self._v)

    @property
    def position(self) -> Real:
        """Track positions of the wheels' contact points, m."""
        return self.lead_position - self.offsets

    @property
    def force(self) -> Real:
        """Contact forces P_i, N (downward on the rail)."""
        return self._fstate[: self.n_wheels, _F_P].copy()

    @property
    def wheel_displacement(self) -> Real:
        """Wheel displacements z_w,i, m, downward."""
        return self._fstate[: self.n_wheels, _F_Z].copy()

    @property
    def wheel_velocity(self) -> Real:
        """Wheel velocities, m/s, downward."""
        return self._fstate[: self.n_wheels, _F_V].copy()

    @property
    def rail_displacement(self) -> Real:
        """Rail displacements at the contact points w_i, m, downward."""
        return self._fstate[: self.n_wheels, _F_W].copy()

    @property
    def in_contact(self) -> npt.NDArray[np.bool_]:
        """Whether each wheel touches the rail (P > 0)."""
        return self._fstate[: self.n_wheels, _F_P] > 0.0

    @property
    def source_force(self) -> Real:
        """Forces of every unknown (wheels first, then the provider's others), N."""
        return self._fstate[:, _F_P].copy()

    @property
    def receiver_displacement(self) -> Real:
        """Displacements at every unknown's receiver (wheels first), m."""
        return self._fstate[:, _F_W].copy()

    def save_state(self) -> VehicleStepperState:
        """Return a copy of the whole state; :meth:`restore_state` brings it back."""
        rings = (a.copy() for a in self._decimation[2:])
        return VehicleStepperState(self._buf.copy(), self._istate.copy(), self._fstate.copy(),
                                   self._xs.copy(), self._v, *rings)  # fmt: skip

    def restore_state(self, state: VehicleStepperState) -> None:
        """Return to a state from :meth:`save_state`."""
        if state.buffer.shape != self._buf.shape or state.fstate.shape != self._fstate.shape:
            raise ValueError("the state belongs to a stepper with other matrices or wheels")
        self._buf[:] = state.buffer
        self._istate[:] = state.istate
        self._fstate[:] = state.fstate
        if state.positions is not None:
            self._xs[:] = state.positions
            self._v = state.speed
        self._fill_rings(state)

    # -- stepping ------------------------------------------------------------------------
    def trajectory(
        self,
        n_steps: int,
        position: npt.ArrayLike | None = None,
        speed: npt.ArrayLike | None = None,
    ) -> Real:
        """Leading contact positions of the next ``n_steps`` steps, m, checked against the range.

        ``position``: given (one per step); ``speed``: the speed at each new time,
        m/s, integrated by the trapezoidal rule from the present speed; neither:
        the present speed held. A speed outside the matrices' range is refused.
        """
        return self._lead(n_steps, position, speed)[0]

    def _lead(
        self, n_steps: int, position: npt.ArrayLike | None, speed: npt.ArrayLike | None
    ) -> tuple[Real, Real]:
        """Positions (m) and speeds (m/s) of the next steps, checked (:meth:`trajectory`)."""
        periodic = self.rows if isinstance(self.rows, PeriodicRows) else None
        x, v = lead_trajectory(
            n_steps, self.lead_position, self._v, self.dt, position, speed,
            None if periodic is None else (self.start, self.n_steps, periodic.step_length),
        )  # fmt: skip
        bad = ~self._in_range(v)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"the speed {v[k]:.6g} m/s at step {self.n_steps + 1 + k} (t = "
                f"{(self.n_steps + 1 + k) * self.dt:.6g} s) is outside the range "
                f"{self._range_text()} of the Green matrices; nothing was advanced"
            )
        return x, v

    def positions(self, n_steps: int) -> Real:
        """Contact positions of the next ``n_steps`` steps at the present speed, m, (n_steps, N)."""
        lead = self.trajectory(n_steps)
        return lead[:, None] - self.offsets[None, :]

    def _inputs(
        self,
        lead: Real,
        roughness: npt.ArrayLike | None,
        excitation: Excitation | None,
        wheel_excitation: Mapping[int, Excitation] | None,
        static_load: npt.ArrayLike | None,
        wheel_displacement: npt.ArrayLike | None,
    ) -> tuple[Real, Real, Real, Real]:
        return step_inputs(
            lead, self.offsets, self.static_loads, self.coupling, roughness, excitation,
            wheel_excitation, static_load, wheel_displacement,
        )  # fmt: skip

    def _run(self, lead: Real, speed: float, zr: Real, p0: Real, zw: Real) -> Real:
        n_steps, n, u = lead.size, self.n_wheels, self.n_unknowns
        out = np.empty((n_steps, u, 5))
        n_lags = int(self.rows.n_lags)
        chunk = max(1, int(self.rows.max_chunk))
        if u > n:  # the unknowns past the wheels: no wheel inputs
            zr = np.concatenate([zr, np.zeros((n_steps, u - n))], axis=1)
            p0 = np.concatenate([p0, np.zeros((n_steps, u - n))], axis=1)
            zw = np.concatenate([zw, np.zeros((n_steps, u - n))], axis=1)
        r = self.rows
        for lo in range(0, n_steps, chunk):
            hi = min(n_steps, lo + chunk)
            xs = np.concatenate([self._xs, lead[lo:hi]])
            t_row, t_coef, d64 = r.terms(xs, self.n_steps + 1)
            _advance_vehicle(
                *self._static.arrays, *self._decimation, d64, t_row, t_coef, r.lo, r.hi, self._buf,
                self._istate, self._fstate, self._params, n, self.dt,
                kernel_input(zr[lo:hi]), kernel_input(p0[lo:hi]), kernel_input(zw[lo:hi]),
                out[lo:hi], *self._work,
            )  # fmt: skip
            self._xs = xs[-n_lags:].copy()
        # The speed at the end is the last one given, not the last step's chord, so that
        # speeds given over several calls integrate as one call would.
        self._v = float(speed)
        return out

    def step(
        self,
        roughness: npt.ArrayLike = 0.0,
        *,
        static_load: npt.ArrayLike | None = None,
        wheel_displacement: npt.ArrayLike | None = None,
        position: float | None = None,
        speed: float | None = None,
    ) -> VehicleStepResult:
        """Advance one time step dt; inputs are one value for all wheels or one per wheel.

        Parameters
        ----------
        roughness : float or array_like, shape (N,)
            Irregularity z_r at each new contact point, m (positive: a dip).
        static_load : float or array_like, optional
            P0_i at the new time, N (coupling "wheel"; default the wheels').
        wheel_displacement : float or array_like, optional
            z_w,i at the new time, m (required for coupling "displacement").
        position, speed : float, optional
            The leading contact point (m) or the speed (m/s) at the new time
            (:meth:`trajectory`); default: the present speed held.
        """
        n = self.n_wheels

        def row(value: npt.ArrayLike | None) -> Real | None:
            return None if value is None else np.broadcast_to(np.asarray(value, float), (n,))

        lead, v = self._lead(
            1, None if position is None else [position], None if speed is None else [speed]
        )
        _, zr, p0, zw = self._inputs(
            lead, row(roughness)[None, :], None, None,
            None if static_load is None else row(static_load)[None, :],
            None if wheel_displacement is None else row(wheel_displacement)[None, :],
        )  # fmt: skip
        out = self._run(lead, v[-1], zr, p0, zw)[0]
        p = out[:n, _O_P].copy()
        return VehicleStepResult(
            self.time, self.position, p, out[:n, _O_ZW].copy(), out[:n, _O_W].copy(), p > 0.0
        )

    def advance(
        self,
        n_steps: int | None = None,
        *,
        roughness: npt.ArrayLike | None = None,
        excitation: Excitation | None = None,
        wheel_excitation: Mapping[int, Excitation] | None = None,
        static_load: npt.ArrayLike | None = None,
        wheel_displacement: npt.ArrayLike | None = None,
        position: npt.ArrayLike | None = None,
        speed: npt.ArrayLike | None = None,
    ) -> dict[str, Real]:
        """Advance several steps; inputs are per step and per wheel, shape (n_steps, N).

        Parameters
        ----------
        n_steps : int, optional
            Number of steps (else the length of the given input arrays).
        roughness : array_like, optional
            z_r under each wheel at each step, m.
        excitation : Excitation, optional
            A rail irregularity, evaluated under every wheel at its own contact point.
        wheel_excitation : mapping of int to Excitation, optional
            A defect of wheel i (a flat, out-of-roundness), evaluated at wheel i's
            contact position along the track and added to its z_r only.
        static_load, wheel_displacement : array_like, optional
            P0 (N) or z_w (m) per step and wheel.
        position, speed : array_like, shape (n_steps,), optional
            The leading contact point (m) or the speed (m/s) at each new time
            (:meth:`trajectory`); default: the present speed held.

        Returns
        -------
        dict of ndarray, shape (n_steps, N)
            ``position``, ``roughness``, ``force``, ``wheel_displacement``,
            ``rail_displacement``, ``iterations``; ``time`` and ``speed``, shape
            (n_steps,); with unknowns past the wheels also ``source_force`` and
            ``receiver_displacement``, shape (n_steps, U).
        """
        if n_steps is None:
            given = [
                v for v in (roughness, static_load, wheel_displacement, position, speed)
                if v is not None
            ]  # fmt: skip
            if not given:
                raise ValueError("give n_steps or per-step input arrays")
            n_steps = np.shape(given[0])[0] if np.ndim(given[0]) else 1
        if int(n_steps) != n_steps or n_steps < 0:
            raise ValueError(f"n_steps must be a whole number >= 0, got {n_steps!r}")
        n_steps = int(n_steps)
        first = self.n_steps + 1
        x_prev = self.lead_position
        lead, v = self._lead(n_steps, position, speed)
        x, zr, p0, zw = self._inputs(
            lead, roughness, excitation, wheel_excitation, static_load, wheel_displacement
        )
        out = self._run(lead, v[-1] if v.size else self._v, zr, p0, zw)
        n = self.n_wheels
        result = {
            "time": (first + np.arange(n_steps)) * self.dt,
            "position": x,
            "speed": np.diff(np.concatenate(([x_prev], lead))) / self.dt,
            "roughness": zr,
            "force": out[:, :n, _O_P],
            "wheel_displacement": out[:, :n, _O_ZW],
            "rail_displacement": out[:, :n, _O_W],
            "iterations": out[:, :n, _O_ITER],
        }
        if self.n_unknowns > n:
            result["source_force"] = out[:, :, _O_P]
            result["receiver_displacement"] = out[:, :, _O_W]
        return result
