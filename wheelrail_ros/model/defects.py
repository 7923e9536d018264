"""Local support defects of the periodic track: voided sleepers, soft pads, ...

The track is periodic everywhere except at K sleepers, each with its own pad,
sleeper or ballast parameters (:class:`Defect`). In the frequency domain the
defect changes the support's dynamic stiffness of eq. (16) at those sleepers,
``K -> K + dK_j``: a rank-3K change of the periodic track's dynamic stiffness.
The defective track is the periodic one loaded, in addition, by the support
correction forces ``-dK_j q_j`` at the K sleepers (substructuring). With the
periodic track's 3 x 3 Green tensor ``H`` between those sleepers the rail
displacements ``q_j`` there solve the ``3K x 3K`` system per frequency

    (I + H_SS dK) q_S = q_S^periodic(xi),

and the rail anywhere else follows as
``alpha(x, xi) = alpha_P(x, xi) - H_xS dK q_S``: exact (no truncation, the
periodic responses are exact), and the extra work is bounded by K, not by the
length of track (:class:`DefectiveTrack`).

A ``gap=G`` defect (a sleeper hanging over a void that meets the ballast only
after its deflection exceeds G) is nonlinear. It is parsed and validated here
for a time-domain route; it has no receptance, and the frequency-domain
functions refuse it.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.linalg

from . import impulse
from ._blas import single_threaded
from .beam import evaluate_waves
from .parameters import ParameterError, Track, parameter_hash
from .track import FiniteTrack, PeriodicTrack, support_stiffness

ArrayLike = npt.ArrayLike
Complex = npt.NDArray[np.complex128]

#: Fields a defect may override, by section (the names the presets use). The bay
#: ``sleeper.spacing`` belongs to the periodic track and is not a support property.
SUPPORT_FIELDS: dict[str, tuple[str, ...]] = {
    "pad": (
        "stiffness_x",
        "stiffness_z",
        "stiffness_theta",
        "damping_x",
        "damping_z",
        "damping_theta",
    ),
    "sleeper": ("mass", "rotary_inertia", "pad_height", "ballast_depth"),
    "ballast": ("stiffness_x", "stiffness_z", "damping_x", "damping_z"),
}
_POSITIVE = {"sleeper.mass", "sleeper.rotary_inertia"}
#: Farthest sleeper position, m (as the command line's positions).
MAX_POSITION_M = 1e6
#: The shorthand ``voided``: a sleeper hanging over a void, no vertical ballast.
VOIDED: dict[str, float] = {"ballast.stiffness_z": 0.0, "ballast.damping_z": 0.0}


class DefectError(ParameterError):
    """A support defect is malformed, out of range or not valid for this track."""


@dataclasses.dataclass(frozen=True)
class Defect:
    """A sleeper whose support differs from the periodic track's.

    Parameters
    ----------
    sleeper_x : float
        Position of the sleeper along the track, m: a multiple of the bay d
        (sleepers stand at ``k d``; checked against the track by
        :func:`sleeper_number`).
    overrides : mapping of str to float
        Dotted names of the pad, sleeper and ballast fields (``"pad.stiffness_z"``,
        ``"ballast.stiffness_z"``, ...; see :data:`SUPPORT_FIELDS`), SI units.
        Values are >= 0 (a zero ballast stiffness is a void); sleeper mass and
        rotary inertia are > 0.
    gap : float or None
        A hanging sleeper that meets the ballast after a gap ``G`` > 0, m, with
        the (possibly overridden) ballast below it: nonlinear, time domain only.
    """

    sleeper_x: float
    overrides: Any = dataclasses.field(default_factory=dict)
    gap: float | None = None

    def __post_init__(self) -> None:
        x = _number(self.sleeper_x, "sleeper position")
        object.__setattr__(self, "sleeper_x", x)
        where = f"support defect at {x:g} m"
        if abs(x) > MAX_POSITION_M:
            raise DefectError(
                f"{where}: beyond +-{MAX_POSITION_M:g} m from the origin (the position within "
                "a bay would be lost to round-off)"
            )
        if not isinstance(self.overrides, (Mapping, tuple)):
            raise DefectError(f"{where}: overrides must be a mapping of dotted names to values")
        items = dict(self.overrides)
        clean: dict[str, float] = {}
        for key, value in items.items():
            section, _, name = str(key).partition(".")
            if section not in SUPPORT_FIELDS or name not in SUPPORT_FIELDS[section]:
                known = ", ".join(f"{s}.{f}" for s, fs in SUPPORT_FIELDS.items() for f in fs)
                raise DefectError(f"{where}: unknown parameter {key!r}; known: {known}")
            v = _number(value, f"{where}: {key}")
            if key in _POSITIVE and not v > 0.0:
                raise DefectError(f"{where}: {key} must be > 0, got {v!r}")
            if v < 0.0:
                raise DefectError(f"{where}: {key} must be >= 0, got {v!r}")
            clean[str(key)] = v
        # A sorted tuple: hashable, and one canonical order for the parameter hash.
        object.__setattr__(self, "overrides", tuple(sorted(clean.items())))
        if self.gap is not None:
            g = _number(self.gap, f"{where}: gap")
            if not g > 0.0:
                raise DefectError(f"{where}: gap must be > 0 m, got {g!r}")
            object.__setattr__(self, "gap", g)
        if self.gap is None and not clean:
            raise DefectError(f"{where}: no parameter is changed (give KEY=VALUE, voided or gap)")

    @classmethod
    def voided(cls, sleeper_x: float) -> Defect:
        """Return a sleeper over a void: ``ballast.stiffness_z = ballast.damping_z = 0``."""
        return cls(sleeper_x, VOIDED)

    @property
    def is_linear(self) -> bool:
        """True unless the defect has a gap (which makes it nonlinear)."""
        return self.gap is None

    def as_dict(self) -> dict[str, Any]:
        """Plain data of the defect for files and the parameter hash (SI units)."""
        out: dict[str, Any] = {"sleeper_x_m": self.sleeper_x, "overrides": dict(self.overrides)}
        if self.gap is not None:
            out["gap_m"] = self.gap
        return out

    def spec(self) -> str:
        """Return the ``X:KEY=VALUE,...`` text of ``--support-defect`` (see :func:`parse`)."""
        items = dict(self.overrides)
        parts = []
        if all(items.get(k) == v for k, v in VOIDED.items()):
            parts.append("voided")
            items = {k: v for k, v in items.items() if k not in VOIDED}
        parts += [f"{k}={v!r}" for k, v in items.items()]
        if self.gap is not None:
            parts.append(f"gap={self.gap!r}")
        x = repr(self.sleeper_x)
        return (x[:-2] if x.endswith(".0") else x) + ":" + ",".join(parts)


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise DefectError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise DefectError(f"{what} must be finite, got {value!r}")
    return v


def parse(text: str) -> Defect:
    """Parse ``X:KEY=VALUE[,KEY=VALUE...]``, ``X:voided[,...]`` or ``X:gap=G[,...]``.

    X is the sleeper position in m (a multiple of the bay d). Later keys win
    over the ``voided`` shorthand, so ``0:voided,ballast.damping_z=1e4`` is a
    void with some damping left.
    """
    where = f"support defect {text!r}"
    head, sep, body = str(text).partition(":")
    if not sep or not body.strip():
        raise DefectError(f"{where}: expected X:KEY=VALUE[,KEY=VALUE...], X:voided or X:gap=G")
    try:
        x = float(head)
    except ValueError:
        raise DefectError(f"{where}: sleeper position {head!r} is not a number (m)") from None
    overrides: dict[str, float] = {}
    gap = None
    for token in body.split(","):
        token = token.strip()
        if token == "voided":
            overrides.update(VOIDED)
            continue
        key, eq, value = token.partition("=")
        key = key.strip()
        if not eq or not key:
            raise DefectError(f"{where}: {token!r} is not KEY=VALUE (or voided)")
        try:
            v = float(value)
        except ValueError:
            bad = value.strip()
            raise DefectError(f"{where}: value of {key} {bad!r} is not a number") from None
        if key == "gap":
            gap = v
        elif key in overrides and key not in VOIDED:
            raise DefectError(f"{where}: {key} is given twice")
        else:
            overrides[key] = v
    if gap is not None and overrides.get("ballast.stiffness_z") == 0.0:
        raise DefectError(f"{where}: a gap needs ballast below it (not voided)")
    return Defect(x, overrides, gap)  # its errors name the sleeper and the key


def sleeper_number(defect: Defect, spacing: float) -> int:
    """Return k with ``k d = defect.sleeper_x``; refuse a position between sleepers."""
    x = defect.sleeper_x
    k = round(x / spacing)
    if abs(x - k * spacing) > 1e-9 * max(1.0, abs(x)):
        raise DefectError(
            f"support defect at {x:g} m: not at a sleeper, a multiple of the bay "
            f"d = {spacing:g} m (nearest: {k * spacing:g} m)"
        )
    return int(k)


def check(track: Track, defects: Iterable[Defect], *, linear: bool = True) -> tuple[Defect, ...]:
    """Validate ``defects`` for ``track``: sorted by position, one per sleeper.

    With ``linear=True`` (the frequency domain) a ``gap`` defect is refused.
    """
    out = tuple(sorted(defects, key=lambda dft: dft.sleeper_x))
    seen: dict[int, Defect] = {}
    for dft in out:
        if not isinstance(dft, Defect):
            raise DefectError(f"expected Defect objects, got {dft!r}")
        k = sleeper_number(dft, track.sleeper.spacing)
        if k in seen:
            raise DefectError(
                f"two support defects on the sleeper at {k * track.sleeper.spacing:g} m; "
                "give all its changes in one"
            )
        seen[k] = dft
        if linear and not dft.is_linear:
            raise DefectError(
                f"support defect at {dft.sleeper_x:g} m: gap={dft.gap:g} is nonlinear (the "
                "sleeper meets the ballast only once the gap closes) and has no receptance; "
                "its linear states are X:voided (gap open) and the regular sleeper (closed)"
            )
    return out


def support_track(track: Track, defect: Defect) -> Track:
    """Return the track whose pad, sleeper and ballast are those of the defective support.

    Built without the periodic track's validation: a zero ballast stiffness
    (a void) is a valid local support though not a valid periodic track.
    """
    sections = {name: copy.copy(getattr(track, name)) for name in SUPPORT_FIELDS}
    for key, value in defect.overrides:
        section, _, name = key.partition(".")
        object.__setattr__(sections[section], name, value)
    return dataclasses.replace(track, **sections)


def defects_hash(track: Track, defects: Sequence[Defect]) -> str:
    """Return the parameter hash of the track with its defects (the periodic one's if none)."""
    return parameter_hash(track, support_defects=check(track, defects, linear=False))


class FiniteDefectiveTrack(FiniteTrack):
    """The paper's finite track of eq. (24) with each support's own stiffness assembled in.

    An independent check of :class:`DefectiveTrack`: the ``3n x 3n`` system of
    eq. (24) with the supports' dynamic stiffness ``K_k`` sleeper by sleeper.
    """

    @single_threaded
    def __init__(
        self, track: Track, frequency_hz: ArrayLike, n_sleepers: int, supports: Mapping[int, Track]
    ) -> None:
        super().__init__(track, frequency_hz, n_sleepers)
        n, nf, d = self.n_sleepers, self.omega.size, track.sleeper.spacing
        self._k_each = np.repeat(self.K[:, None], n, axis=1)
        self._t_each = np.repeat(self.T[:, None], n, axis=1)
        for k, local in supports.items():
            i = int(k) + n // 2
            if not 0 <= i < n:
                raise DefectError(f"sleeper {k} is not on this finite track of {n} sleepers")
            self._k_each[:, i], self._t_each[:, i] = support_stiffness(local, self.omega)
        index = np.arange(n)[:, None] - np.arange(n)[None, :] + (n - 1)
        h = evaluate_waves(self.waves, np.arange(-(n - 1), n) * d)[:, index]
        system = (h @ self._k_each[:, None]).transpose(0, 1, 3, 2, 4).reshape(nf, 3 * n, 3 * n)
        self._lu = scipy.linalg.lu_factor(system + np.eye(3 * n))

    def _support_forces(self, xi: npt.NDArray[np.float64]) -> tuple[Complex, Complex]:
        _, q = super()._support_forces(xi)
        return np.einsum("fnij,fknj->fkni", self._k_each, q), q

    @single_threaded
    def sleeper_response(self, sleeper: ArrayLike, xi: ArrayLike) -> Complex:
        """Sleeper ``(x, z, alpha)`` of sleeper number ``k`` with its own transfer, eq. (15)."""
        k, xi = np.broadcast_arrays(np.asarray(sleeper), np.asarray(xi, dtype=float))
        index = np.round(k.ravel()).astype(int) + self.n_sleepers // 2
        if np.any(k.ravel() != np.round(k.ravel())) or np.any(
            (index < 0) | (index >= self.n_sleepers)
        ):
            raise ValueError(f"sleeper numbers must be integers on this {self.n_sleepers}-track")
        uxi, inverse = np.unique(xi.ravel(), return_inverse=True)
        _, q = self._support_forces(uxi)
        out = np.einsum("fpij,fpj->fpi", self._t_each[:, index], q[:, inverse, index])
        return out.reshape(out.shape[:1] + k.shape + (3,))


def finite_track(
    track: Track, frequency_hz: ArrayLike, n_sleepers: int, defects: Sequence[Defect]
) -> FiniteDefectiveTrack:
    """Return the paper's finite track of eq. (24) with the defective supports assembled in."""
    defects = check(track, defects)
    d = track.sleeper.spacing
    supports = {sleeper_number(dft, d): support_track(track, dft) for dft in defects}
    return FiniteDefectiveTrack(track, frequency_hz, n_sleepers, supports)


class DefectiveTrack:
    """The periodic infinite track with local support defects, exactly.

    Parameters
    ----------
    track : Track
        The regular (periodic) track.
    frequency_hz : array_like, shape (nf,)
        Frequencies, Hz, in [0, cut-off); 0 Hz is the static limit.
    defects : sequence of Defect
        Linear defects at distinct sleepers.

    Attributes
    ----------
    periodic : PeriodicTrack
        The regular track's solver, whose exact responses the correction uses.
    sleepers : ndarray of int, shape (K,)
        Sleeper numbers of the defects.
    dK : ndarray, shape (nf, K, 3, 3)
        Change of each defective support's dynamic stiffness, eq. (16).
    """

    @single_threaded
    def __init__(self, track: Track, frequency_hz: ArrayLike, defects: Sequence[Defect]) -> None:
        self.track = track
        self.defects = check(track, defects)
        self.periodic = PeriodicTrack(track, frequency_hz)
        self.omega = self.periodic.omega
        self.frequency_hz = self.periodic.frequency_hz
        d = track.sleeper.spacing
        self.sleepers = np.array([sleeper_number(x, d) for x in self.defects], dtype=np.int64)
        nf, nk = self.omega.size, len(self.defects)
        self.dK = np.zeros((nf, nk, 3, 3), dtype=complex)
        self.T_defect = np.zeros((nf, nk, 3, 3), dtype=complex)
        for j, dft in enumerate(self.defects):
            try:
                with np.errstate(all="raise"):
                    k_j, t_j = support_stiffness(support_track(track, dft), self.omega)
            except (np.linalg.LinAlgError, FloatingPointError):
                k_j = t_j = np.full((nf, 3, 3), np.nan + 0j)
            if not (np.all(np.isfinite(k_j)) and np.all(np.isfinite(t_j))):
                raise DefectError(
                    f"support defect at {dft.sleeper_x:g} m leaves its sleeper without static "
                    "support (e.g. pad.stiffness_z and ballast.stiffness_z both 0): its 0 Hz "
                    "response is undefined; keep one stiffness or start above 0 Hz"
                )
            self.dK[:, j] = k_j - self.periodic.K
            self.T_defect[:, j] = t_j
        s = self.sleepers * d
        h_ss = self.periodic.rail_response_tensor(s[:, None], s[None, :])  # (nf, K, K, 3, 3)
        system = np.einsum("fiajb,fjbc->fiajc", h_ss.transpose(0, 1, 3, 2, 4), self.dK)
        system = system.reshape(nf, 3 * nk, 3 * nk) + np.eye(3 * nk)
        self._system = system
        self._positions = s.astype(float)

    def support_corrections(self, xi: ArrayLike) -> Complex:
        """Correction forces on the rail at the defect sleepers for unit loads at ``xi``.

        ``-dK_j q_j`` with the defective track's rail displacements ``q_j``:
        shape ``(nf,) + xi.shape + (K, 3)``, generalised forces (F_x, F_z, M), N/N.
        """
        xi = np.asarray(xi, dtype=float)
        nf, nk = self.omega.size, self.sleepers.size
        if nk == 0:
            return np.zeros((nf,) + xi.shape + (0, 3), dtype=complex)
        xif = xi.ravel()
        q_p = self.periodic.rail_response(self._positions[:, None], xif[None, :])  # (nf,K,n,3)
        rhs = q_p.transpose(0, 1, 3, 2).reshape(nf, 3 * nk, xif.size)
        q = np.linalg.solve(self._system, rhs).reshape(nf, nk, 3, xif.size)
        force = -np.einsum("fjbc,fjcn->fnjb", self.dK, q)
        return force.reshape((nf,) + xi.shape + (nk, 3))

    @single_threaded
    def rail_response(self, x: ArrayLike, xi: ArrayLike) -> Complex:
        """Rail ``(u, w, theta)`` at ``x`` for a unit vertical force at ``xi``, m/N.

        As :meth:`PeriodicTrack.rail_response`: ``(nf,) + broadcast shape + (3,)``.
        """
        x, xi = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(xi, dtype=float))
        out = self.periodic.rail_response(x, xi)
        if self.sleepers.size == 0:
            return out
        xf, xif = x.ravel(), xi.ravel()
        force = self.support_corrections(xif)  # (nf, n, K, 3)
        h_xs = self.periodic.rail_response_tensor(xf[:, None], self._positions[None, :])
        correction = np.einsum("fnjab,fnjb->fna", h_xs, force)
        return out + correction.reshape(out.shape)

    @single_threaded
    def sleeper_response(self, sleeper: ArrayLike, xi: ArrayLike) -> Complex:
        """Sleeper ``(x, z, alpha)`` of sleeper number ``k`` for a unit force at ``xi``, m/N.

        A defective sleeper follows the rail with its own transfer of eq. (15).
        """
        k, xi = np.broadcast_arrays(np.asarray(sleeper), np.asarray(xi, dtype=float))
        if np.any(k != np.round(k)):
            raise ValueError("sleeper numbers must be integers")
        k = np.round(k).astype(np.int64)
        q = self.rail_response(k.astype(float) * self.track.sleeper.spacing, xi)
        transfer = np.broadcast_to(
            self.periodic.T.reshape((self.omega.size,) + (1,) * k.ndim + (3, 3)),
            (self.omega.size,) + k.shape + (3, 3),
        ).copy()
        for j, kj in enumerate(self.sleepers):
            transfer[:, k == kj] = self.T_defect[:, j, None]
        return np.einsum("f...ij,f...j->f...i", transfer, q)


class SleeperForceResponses:
    """Periodic-track responses to a vertical force on a sleeper: the time-domain sources.

    A defect that changes only the ballast's vertical spring and damper
    (``voided``, ``gap``, ``ballast.*_z``) acts between sleeper j and the ground,
    one vertical force ``R_j`` per sleeper. These are the periodic track's
    responses to it: by reciprocity (the 6 x 6 support matrix is symmetric) a
    force ``R`` on the sleeper loads the rail at ``s_j`` with ``T^T e_z R``, and
    the sleeper itself moves by ``T q + (K_ss^-1)_z R``.

    Parameters
    ----------
    track : Track
        The regular track (its pad must have a vertical stiffness or damping).
    frequency_hz : array_like, shape (nf,)
        Frequencies, Hz, in [0, cut-off).
    sleepers : array_like of int, shape (K,)
        Sleeper numbers carrying the forces.
    """

    def __init__(self, track: Track, frequency_hz: ArrayLike, sleepers: ArrayLike) -> None:
        self.periodic = PeriodicTrack(track, frequency_hz)
        self.sleepers = np.atleast_1d(np.asarray(sleepers, dtype=np.int64))
        self._positions = self.sleepers * track.sleeper.spacing
        omega = self.periodic.omega
        pad = track.pad.stiffness_z + 1j * omega * track.pad.damping_z
        if np.any(pad == 0.0):
            raise DefectError("sleeper forces need a pad with vertical stiffness or damping")
        # The pad couples the rail's w only to the sleeper's z, so the w column of
        # T = -K_ss^-1 K_sr is K_ss^-1 e_z times the pad's vertical impedance.
        self._compliance = self.periodic.T[:, :, 1] / pad[:, None]  # (nf, 3): K_ss^-1 e_z
        self._load = self.periodic.T[:, 1, :]  # (nf, 3): T^T e_z, the force on the rail

    @single_threaded
    def rail(self, x: ArrayLike) -> Complex:
        """Rail ``w`` at ``x`` per unit force on each sleeper: (nf,) + x.shape + (K,), m/N."""
        x = np.asarray(x, dtype=float)
        h = self.periodic.rail_response_tensor(x.ravel()[:, None], self._positions[None, :])
        out = np.einsum("fnkb,fb->fnk", h[..., 1, :], self._load)
        return out.reshape((out.shape[0],) + x.shape + (self.sleepers.size,))

    @single_threaded
    def sleeper(self) -> Complex:
        """Sleeper ``z_i`` per unit force on sleeper ``j``: (nf, K, K), m/N (symmetric)."""
        s = self._positions
        h = self.periodic.rail_response_tensor(s[:, None], s[None, :])  # (nf, K, K, 3, 3)
        q = np.einsum("fijab,fb->fija", h, self._load)
        out = np.einsum("fa,fija->fij", self._load, q)  # (T q)_z = T[z, :] q
        out += np.eye(self.sleepers.size) * self._compliance[:, 1, None, None]
        return out


def sleeper_force_green_functions(
    track: Track,
    x: ArrayLike,
    sleepers: ArrayLike,
    t: ArrayLike,
    *,
    fmax_hz: float = impulse.DEFAULT_FMAX_HZ,
    df_hz: float = impulse.DEFAULT_DF_HZ,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Real Green functions for unit impulses on the ``sleepers``, eq. (12), m/(N s).

    Returns the rail ``w`` at ``x`` (shape (nt,) + x.shape + (K,)) and the
    sleepers' ``z_i`` per impulse on sleeper ``j`` (shape (nt, K, K)): the kernels a
    time-domain stepper convolves the correction forces with (the contact point's
    rows to the sleepers are these by reciprocity).
    """
    f = impulse.frequency_grid(fmax_hz, df_hz)
    responses = SleeperForceResponses(track, f, sleepers)
    rail = impulse.inverse_fourier_cosine(f, responses.rail(x).real, t)
    return rail, impulse.inverse_fourier_cosine(f, responses.sleeper().real, t)


def make_track(
    track: Track,
    frequency_hz: ArrayLike,
    defects: Sequence[Defect] = (),
    n_sleepers: int | None = None,
) -> PeriodicTrack | DefectiveTrack | FiniteTrack:
    """Return the solver for a track with ``defects``: exact infinite or finite (eq. 24)."""
    if n_sleepers is not None:
        return finite_track(track, frequency_hz, n_sleepers, defects)
    if not defects:
        return PeriodicTrack(track, frequency_hz)
    return DefectiveTrack(track, frequency_hz, defects)


def receptance(
    track: Track,
    frequency_hz: ArrayLike,
    x: ArrayLike,
    xi: ArrayLike,
    defects: Sequence[Defect] = (),
    n_sleepers: int | None = None,
) -> Complex:
    """Vertical rail receptance ``w(x) / F(xi)`` of the track with ``defects``, m/N.

    Shape ``(nf,) + broadcast(x, xi).shape``; see :func:`track.receptance`.
    """
    return make_track(track, frequency_hz, defects, n_sleepers).rail_response(x, xi)[..., 1]


def sleeper_receptance(
    track: Track,
    frequency_hz: ArrayLike,
    xi: ArrayLike,
    sleeper: ArrayLike = 0,
    defects: Sequence[Defect] = (),
    n_sleepers: int | None = None,
) -> Complex:
    """Vertical receptance of sleeper number ``sleeper`` for a force at ``xi``, m/N."""
    solver = make_track(track, frequency_hz, defects, n_sleepers)
    return solver.sleeper_response(sleeper, xi)[..., 1]


def real_green_function(
    track: Track,
    x: ArrayLike,
    xi: ArrayLike,
    t: ArrayLike,
    defects: Sequence[Defect] = (),
    *,
    sleeper: bool = False,
    fmax_hz: float = impulse.DEFAULT_FMAX_HZ,
    df_hz: float = impulse.DEFAULT_DF_HZ,
) -> npt.NDArray[np.float64]:
    """Real Green function of the track with ``defects``, eq. (12) (or (13)), m/(N s).

    The same band-limited cosine transform as :func:`impulse.real_green_function`,
    of the defective track's receptance; with no defects it is that function.
    """
    if not defects:
        return impulse.real_green_function(
            track, x, xi, t, sleeper=sleeper, fmax_hz=fmax_hz, df_hz=df_hz
        )
    f = impulse.frequency_grid(fmax_hz, df_hz)
    solver = DefectiveTrack(track, f, defects)
    if sleeper:
        d = track.sleeper.spacing
        k = np.asarray(x, dtype=float) / d
        if np.any(np.abs(k - np.round(k)) > 1e-9):
            raise ValueError(f"a sleeper response needs x at a sleeper (a multiple of {d} m)")
        alpha = solver.sleeper_response(np.round(k).astype(int), xi)[..., 1]
    else:
        alpha = solver.rail_response(x, xi)[..., 1]
    return impulse.inverse_fourier_cosine(f, alpha.real, t)
