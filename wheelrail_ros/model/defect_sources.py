"""Local support defects in the time domain: the correction forces as sources of the stepper.

A defective sleeper's support force differs from the regular one; the difference,
the *correction force*, is applied to the periodic track as an extra load, so the
periodic Green functions stay the backbone (``docs/defects.md``, "Time domain").
Per defect sleeper j there are two elementary points, the rail above it (at
``s_j = k_j d``) and the sleeper, and up to two sources:

* **ballast** (``ballast.stiffness_z``, ``ballast.damping_z``, ``voided``, ``gap``):
  a vertical force ``R`` on the sleeper (between it and the ground), law receiver
  the sleeper's ``z``; linear ``R = -(dk z + dc z')`` with ``dk, dc`` the changes of
  the ballast's spring and damper, or the gap law (below);
* **pad** (``pad.stiffness_z``, ``pad.damping_z``): a force pair, ``+R`` on the rail
  and ``-R`` on the sleeper, law receiver the pad's compression ``w - z``,
  ``R = -(dk u + dc u')``.

Per step the stepper convolves (eq. (40), the same weights as the wheels):

* wheel <- source: the sleeper (and rail) at ``s_j`` per impulse on the rail at the
  wheel, by reciprocity the rail at the wheel per impulse at ``s_j``: the Green
  table at the wheel's present position;
* receiver <- wheel: the table at the wheel's past positions;
* receiver <- source: constant in time, the periodic track's responses between the
  defect sleepers (:func:`elementary_green`, from
  :meth:`~wheelrail_ros.model.track.PeriodicTrack.rail_response_tensor` by the
  Filon transform of the table).

The rates ``z'`` are BDF2 on the step grid (second order, like the convolution,
and L-stable: a stiff damper does not ring). A **gap** ``G`` (a hanging sleeper)
has the regular ballast's force removed and the gap ballast's
``F = [k_g (z - G) + c_g z']_+`` for ``z > G`` put back; a closing damper makes F
jump, where the sleeper is held at ``z = G`` (the set-valued law). Its active set
(open, closed, held) is iterated each step with the wheels' contact solve.

**Zone of influence.** A wheel and a defect sleeper farther apart than ``zone``
(default :data:`DEFAULT_ZONE`, m) do not interact: their rows are dropped. The
truncation error is the zone table of ``docs/defects.md``; the defect sleepers
always interact with each other.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from . import cache
from ._defect_kernel import (
    GAP_CLOSED,
    GAP_OPEN,
    LAW_GAP,
    LAW_LINEAR,
    _defect_history,
    _gap_update,
    _law_coefficients,
    _solve_multi,
)
from .defects import Defect, DefectError, check, defects_hash, sleeper_number
from .green_table import filon_transform
from .impulse import frequency_grid
from .parameters import Track

Real = npt.NDArray[np.float64]

#: Default zone of influence, m: wheel-sleeper interactions beyond it are dropped.
DEFAULT_ZONE = 6.0
#: Overrides the time domain represents (vertical support only).
TIME_DOMAIN_KEYS = ("ballast.stiffness_z", "ballast.damping_z", "pad.stiffness_z", "pad.damping_z")
ROWS_FORMAT = "wheelrail_ros/defect-rows"
ROWS_VERSION = 1
KIND_BALLAST, KIND_PAD = 0, 1


class DefectRowsError(ValueError):
    """A cached file of defect rows is unreadable or was made for other defects."""


def check_time_domain(track: Track, defects: Sequence[Defect]) -> tuple[Defect, ...]:
    """Validate ``defects`` for the stepper: vertical overrides and gaps only.

    Longitudinal and rotational overrides (and the sleeper's mass, which moves it
    along the rail too) need the rail's ``(u, theta)`` Green functions, which the
    Green table does not hold; they are refused by name.
    """
    out = check(track, defects, linear=False)
    for dft in out:
        for key, _ in dft.overrides:
            if key not in TIME_DOMAIN_KEYS:
                raise DefectError(
                    f"support defect at {dft.sleeper_x:g} m: {key} is not supported in the "
                    "time domain (the stepper's Green table holds vertical responses only); "
                    f"supported: {', '.join(TIME_DOMAIN_KEYS)}, voided, gap=G (the "
                    "receptance and green commands take every key)"
                )
    return out


@dataclasses.dataclass(frozen=True)
class SourceLaws:
    """The sources of a defect set: sleeper index, kind, law kind and law parameters."""

    sleeper: npt.NDArray[np.int64]
    kind: npt.NDArray[np.int64]
    law_kind: npt.NDArray[np.int64]
    law: Real

    @property
    def size(self) -> int:
        """The number of sources S."""
        return int(self.sleeper.size)


def source_laws(track: Track, defects: Sequence[Defect]) -> SourceLaws:
    """Return the sources of ``defects`` (checked) and their laws; none for a change of 0."""
    sleeper, kind, law_kind, law = [], [], [], []
    pad, bal = track.pad, track.ballast
    for j, dft in enumerate(check_time_domain(track, defects)):
        o = dict(dft.overrides)
        kb = o.get("ballast.stiffness_z", bal.stiffness_z)
        cb = o.get("ballast.damping_z", bal.damping_z)
        kp = o.get("pad.stiffness_z", pad.stiffness_z)
        cp = o.get("pad.damping_z", pad.damping_z)
        if "pad.stiffness_z" in o or "pad.damping_z" in o:
            sleeper.append(j)
            kind.append(KIND_PAD)
            law_kind.append(LAW_LINEAR)
            law.append([kp - pad.stiffness_z, cp - pad.damping_z, 0, 0, 0, 0, 0])
        if dft.gap is not None:
            sleeper.append(j)
            kind.append(KIND_BALLAST)
            law_kind.append(LAW_GAP)
            law.append([0, 0, bal.stiffness_z, bal.damping_z, kb, cb, dft.gap])
        elif "ballast.stiffness_z" in o or "ballast.damping_z" in o:
            sleeper.append(j)
            kind.append(KIND_BALLAST)
            law_kind.append(LAW_LINEAR)
            law.append([kb - bal.stiffness_z, cb - bal.damping_z, 0, 0, 0, 0, 0])
    return SourceLaws(
        np.array(sleeper, dtype=np.int64),
        np.array(kind, dtype=np.int64),
        np.array(law_kind, dtype=np.int64),
        np.array(law, dtype=float).reshape(-1, 7),
    )


def elementary_green(
    track: Track, sleepers: npt.ArrayLike, fmax_hz: float, df_hz: float, dt: float, n_lags: int
) -> Real:
    """Real Green functions between the elementary points of the defect sleepers, m/(N s).

    ``g[e, e', m]``: the displacement of point e per unit vertical impulse at point
    e', ``m dt`` earlier (eq. (12)); ``e = 2 j`` is the rail above sleeper
    ``sleepers[j]``, ``e = 2 j + 1`` the sleeper. A force on a sleeper loads the rail
    with ``T^T e_z`` (the support's transfer, eq. (15)), and the sleeper itself moves
    by ``(K_ss^-1)_zz`` more. Same band-limited Filon transform as the Green table.
    """
    from .track import PeriodicTrack

    f = frequency_grid(fmax_hz, df_hz)
    solver = PeriodicTrack(track, f)
    k = np.atleast_1d(np.asarray(sleepers, dtype=np.int64))
    s = k * track.sleeper.spacing
    h = solver.rail_response_tensor(s[:, None], s[None, :])  # (nf, K, K, 3, 3)
    tz = solver.T[:, 1, :]  # (nf, 3): the sleeper's z per rail (u, w, theta)
    pad = track.pad.stiffness_z + 1j * solver.omega * track.pad.damping_z
    # The pad couples w only to the sleeper's z: (K_ss^-1)_zz = T_zw / pad.
    own = solver.T[:, 1, 1] / pad
    nk = k.size
    g = np.empty((f.size, nk, 2, nk, 2), dtype=complex)
    g[:, :, 0, :, 0] = h[..., 1, 1]
    g[:, :, 1, :, 0] = np.einsum("fa,fija->fij", tz, h[..., :, 1])
    g[:, :, 0, :, 1] = np.einsum("fijb,fb->fij", h[..., 1, :], tz)
    g[:, :, 1, :, 1] = np.einsum("fa,fijab,fb->fij", tz, h, tz) + np.eye(nk) * own[:, None, None]
    values = np.moveaxis(g.reshape(f.size, 2 * nk, 2 * nk).real, 0, -1)
    return filon_transform(f, np.ascontiguousarray(values), dt, n_lags)


def source_rows(elementary: Real, laws: SourceLaws) -> Real:
    """Rows ``[e, s, m]``: elementary point e per unit impulse of source s (its combination)."""
    out = np.empty((elementary.shape[0], laws.size, elementary.shape[2]))
    for s, (j, kind) in enumerate(zip(laws.sleeper, laws.kind, strict=True)):
        out[:, s] = elementary[:, 2 * j + 1]
        if kind == KIND_PAD:
            out[:, s] = elementary[:, 2 * j] - elementary[:, 2 * j + 1]
    return out


def sleeper_tables(
    track: Track, fmax_hz: float, df_hz: float, dt: float, n_lags: int, nodes: int, bays: int
) -> tuple[Real, Real]:
    """Return the rail and the sleeper at a sleeper per impulse q bays behind, m/(N s).

    ``rail[q - 1, m, b]`` is ``g_w(0, xi0_b - q d, m dt)`` and ``sleeper[q - 1, m,
    b]`` the sleeper at 0 for the same impulse (q = 1 .. ``bays``, ``xi0_b`` the
    Chebyshev-Lobatto nodes of the bay; the Green table's layout and transform).
    A sleeper is a node of every bay and the track is symmetric about it, so these
    1-D tables serve every row between a wheel and a defect sleeper (loads ahead
    mirror onto loads behind; the rail at x per impulse at the sleeper is, by
    reciprocity, the rail at the sleeper per impulse at x): 1/nodes of a Green
    table of the same reach.
    """
    from .bay_pair import bay_pair_response
    from .green_table import lobatto
    from .track import PeriodicTrack

    f = frequency_grid(fmax_hz, df_hz)
    solver = PeriodicTrack(track, f)
    x = lobatto(nodes, track.sleeper.spacing)
    q = np.arange(1, bays + 1)
    out = []
    for sleeper in (False, True):
        alpha = bay_pair_response(solver, [0.0], x, q, sleeper=sleeper)[:, :, 0]  # (nf, Q, n)
        g = filon_transform(f, np.ascontiguousarray(np.moveaxis(alpha.real, 0, -1)), dt, n_lags)
        out.append(np.ascontiguousarray(np.moveaxis(g, -1, 1)))  # (Q, N_t, n)
    return out[0], out[1]


@dataclasses.dataclass(frozen=True)
class DefectRows:
    """The defect-dependent data of the stepper: 1-D tables and the constant rows."""

    rail: Real
    sleeper: Real
    elementary: Real


def _rows_meta(
    track: Track, defects: Sequence[Defect], settings: tuple[float, float, float, int, int],
    bays: int,
) -> dict:  # fmt: skip
    dt, fmax_hz, df_hz, n_lags, nodes = settings
    return {
        "format": ROWS_FORMAT,
        "version": ROWS_VERSION,
        "defects_sha256": defects_hash(track, defects),
        "support_defects": [dft.as_dict() for dft in check(track, defects, linear=False)],
        "dt": float(dt),
        "n_lags": int(n_lags),
        "fmax_hz": float(fmax_hz),
        "df_hz": float(df_hz),
        "nodes": int(nodes),
        "bays": int(bays),
    }


def defect_rows(
    track: Track,
    defects: Sequence[Defect],
    settings: tuple[float, float, float, int, int],
    zone: float,
    cache_dir: str | Path | None = None,
) -> tuple[DefectRows, Path | None]:
    """Return the :class:`DefectRows` of ``defects`` for ``(dt, fmax, df, n_lags, nodes)``.

    Through the cache (``defect-rows-<hash>.npz``) unless ``cache_dir`` is False;
    the entry is stamped with :func:`~wheelrail_ros.model.defects.defects_hash` (the
    track and its defects), the settings and the zone's bays, so a file made for
    another defect set, or for the periodic track, is never used.
    """
    import hashlib
    import json

    dt, fmax_hz, df_hz, n_lags, nodes = settings
    d = track.sleeper.spacing
    bays = max(1, math.ceil(zone / d - 1e-9)) + 1
    checked = check_time_domain(track, defects)
    sleepers = [sleeper_number(dft, d) for dft in checked]

    def compute() -> DefectRows:
        rail, sleeper = sleeper_tables(track, fmax_hz, df_hz, dt, n_lags, nodes, bays)
        return DefectRows(rail, sleeper, elementary_green(track, sleepers, fmax_hz, df_hz, dt,
                                                          n_lags))  # fmt: skip

    if cache_dir is False:
        return compute(), None
    meta = _rows_meta(track, checked, settings, bays)
    key = hashlib.sha256(json.dumps(meta, sort_keys=True).encode()).hexdigest()[:20]
    path = cache.entry_path(f"defect-rows-{key}.npz", cache_dir)

    def load(p: Path) -> DefectRows:
        try:
            with np.load(p, allow_pickle=False) as npz:
                if json.loads(str(npz["metadata_json"])) != meta:
                    raise DefectRowsError(f"{p} was made for other defects or settings")
                return DefectRows(npz["rail"], npz["sleeper"], npz["elementary"])
        except (OSError, ValueError, KeyError, EOFError) as exc:
            raise DefectRowsError(f"{p} is unreadable: {exc}") from None

    def save(rows: DefectRows, p: Path) -> None:
        with cache.atomic_write(p) as fh:
            np.savez(fh, metadata_json=np.array(json.dumps(meta, sort_keys=True)),
                     **dataclasses.asdict(rows))  # fmt: skip

    rows, _ = cache.load_or_compute(
        path, load=load, compute=compute, save=save, load_errors=(DefectRowsError,),
        what="defect rows",
    )  # fmt: skip
    return rows, path


class DefectSources:
    """The defect sleepers of one stepper: constant rows, laws, state and kernel arguments.

    Parameters
    ----------
    track : Track
        The regular (periodic) track of the Green matrix.
    defects : sequence of Defect
        The support defects (vertical overrides, ``voided``, ``gap``).
    settings : tuple
        ``(dt, fmax_hz, df_hz, n_lags, nodes)`` of the stepper's Green matrix.
    zone : float
        Zone of influence, m: a wheel and a defect sleeper farther apart do not
        interact (:data:`DEFAULT_ZONE`).
    cache_dir : str, Path, None or False
        Where :func:`defect_rows` caches (None: the default cache; False: no cache).
    """

    def __init__(
        self,
        track: Track,
        defects: Sequence[Defect],
        settings: tuple[float, float, float, int, int],
        *,
        zone: float = DEFAULT_ZONE,
        cache_dir: str | Path | None | bool = None,
    ) -> None:
        if not (isinstance(zone, (int, float)) and math.isfinite(zone) and zone > 0.0):
            raise DefectError(f"the zone of influence must be a distance > 0 m, got {zone!r}")
        self.track = track
        self.defects = check_time_domain(track, defects)
        if not self.defects:
            raise DefectError("DefectSources needs at least one support defect")
        self.dt, fmax_hz, df_hz, self.n_lags, nodes = settings
        self.zone = float(zone)
        self.laws = source_laws(track, self.defects)
        d = track.sleeper.spacing
        self.sleepers = np.array([sleeper_number(x, d) for x in self.defects], dtype=np.int64)
        self.positions = self.sleepers * d
        rows, self.cache_path = defect_rows(track, self.defects, settings, zone, cache_dir)
        self.rail_table = rows.rail
        self.sleeper_table = rows.sleeper
        self.elementary = rows.elementary
        self.const_g = np.ascontiguousarray(source_rows(rows.elementary, self.laws))
        from .green_table import _bary_weights, lobatto

        self.nodes = lobatto(int(nodes), d)
        self.node_weights = _bary_weights(int(nodes))
        self.hash = defects_hash(track, self.defects)
        self.n_wheels = 0

    @property
    def n_sources(self) -> int:
        """S, the correction forces (one per ballast change or gap, one per pad change)."""
        return self.laws.size

    @property
    def n_points(self) -> int:
        """2 K: the rail above and the sleeper of each defect sleeper."""
        return 2 * self.sleepers.size

    @property
    def nbytes(self) -> int:
        """Memory of the constant data and the state, bytes."""
        arrays = (self.rail_table, self.sleeper_table, self.elementary, self.const_g)
        state = sum(a.nbytes for a in getattr(self, "_state", ()))
        return int(sum(a.nbytes for a in arrays) + state)

    def summary(self) -> dict:
        """Plain data for a run's JSON."""
        return {
            "support_defects": [dft.spec() for dft in self.defects],
            "defects_hash": self.hash,
            "defect_zone_m": self.zone,
            "defect_sources": int(self.n_sources),
        }

    # -- state ---------------------------------------------------------------------------
    def bind(self, n_wheels: int) -> None:
        """Allocate the state for ``n_wheels`` wheels (the stepper calls this once)."""
        n, ns, ne, nt = int(n_wheels), self.n_sources, self.n_points, self.n_lags
        self.n_wheels = n
        self.xbuf = np.zeros((n, 2 * nt))
        self.rbuf = np.zeros((max(ns, 1), 2 * nt))[:ns]
        self.ubuf = np.zeros((ns, 2))
        self.gstate = np.zeros(ns, dtype=np.int64)
        self.dmat = np.zeros((n, ns))
        self.emat = np.zeros((ne, n))
        self.fmat = np.zeros((ne, ns))
        self.hvec = np.zeros(ne)
        self.row = np.zeros(nt)
        self.lwork = np.zeros(self.nodes.size)
        self.rnew = np.zeros(ns)
        self.unew = np.zeros(ns)
        self.work = np.zeros((2 + 4 * ns + n, max(ns, 1 + n)))
        self.last = np.zeros(ne + ns)
        self._state = (self.xbuf, self.rbuf, self.ubuf, self.gstate, self.last)

    def kernel_args(self) -> tuple:
        """Return the arrays the stepper's kernel hands to the hooks of ``_defect_kernel``."""
        return (
            self.xbuf, self.rbuf, self.ubuf, self.gstate, self.dt, self.zone,
            self.rail_table, self.sleeper_table, self.nodes, self.node_weights,
            float(self.track.sleeper.spacing), self.positions.astype(float), self.laws.sleeper,
            self.laws.kind, self.laws.law_kind, self.laws.law, self.const_g, self.dmat,
            self.emat, self.fmat, self.hvec, self.row, self.lwork, self.rnew, self.unew,
            self.work,
        )  # fmt: skip

    def save_state(self) -> tuple:
        """Return a copy of the dynamic state."""
        return tuple(a.copy() for a in self._state)

    def restore_state(self, state: tuple) -> None:
        """Return to a state from :meth:`save_state`."""
        for a, b in zip(self._state, state, strict=True):
            a[...] = b

    def reset(self, start: Real, step_length: float, loads: Real | None) -> Real:
        """Set the state at t = 0; returns the extra rail deflection under each wheel, m.

        ``start``: the wheels' contact positions at t = 0 (they moved ``step_length``
        per step before, for the past positions). ``loads``: None at rest, else the
        wheels' P0 over the whole memory (a preloaded start), whose static correction
        forces are solved here with the static laws (``z' = 0``; a gap is closed where
        the static sleeper reaches it).
        """
        nt = self.n_lags
        # xbuf[i, k]: wheel i's position k + 1 steps before the first step's.
        past = start[:, None] - step_length * np.arange(nt)[None, :]
        self.xbuf[:] = np.concatenate([past, past], axis=1)
        self.rbuf[:] = 0.0
        self.ubuf[:] = 0.0
        self.gstate[:] = GAP_OPEN
        self.last[:] = 0.0
        n = self.n_wheels
        if loads is None or self.n_sources == 0:
            return np.zeros(n)
        # Static rows: the wheels' constant history over the memory, unit source histories.
        pbuf = np.repeat(np.asarray(loads, dtype=float), 2 * nt)
        past = start[:, None] - step_length * (1 + np.arange(nt))[None, :]
        xbuf = np.concatenate([past, past], axis=1)  # the positions before t = 0
        u_p = self._static(start, xbuf, pbuf, None)[1]
        ns = self.n_sources
        d_tot = np.empty((n, ns))
        f_tot = np.empty((self.n_points, ns))
        for s in range(ns):
            b, h = self._static(start, xbuf, np.zeros_like(pbuf), s)
            d_tot[:, s] = b
            f_tot[:, s] = h
        r0, u0 = self._static_laws(u_p, f_tot)
        self.rbuf[:] = r0[:, None]
        self.ubuf[:] = u0[:, None]
        self.last[: self.n_points] = u_p + f_tot @ r0
        self.last[self.n_points :] = r0
        return d_tot @ r0

    def _static(
        self, start: Real, xbuf: Real, pbuf: Real, source: int | None
    ) -> tuple[Real, Real]:
        """Total static weights: (wheels' b incl. lag 0, receivers' h incl. lag 0)."""
        rbuf = np.zeros_like(self.rbuf)
        if source is not None:
            rbuf[source] = 1.0
        b = np.zeros(self.n_wheels)
        _defect_history(
            np.asarray(start, dtype=float), xbuf, pbuf, rbuf, 0, self.dt, self.zone,
            self.rail_table, self.sleeper_table, self.nodes, self.node_weights,
            float(self.track.sleeper.spacing), self.positions.astype(float), self.laws.sleeper,
            self.laws.kind, self.const_g, b, self.dmat, self.emat, self.fmat, self.hvec,
            self.row, self.lwork,
        )  # fmt: skip
        if source is None:
            loads = pbuf[:: 2 * self.n_lags]
            return b, self.hvec + self.emat @ loads
        return b + self.dmat[:, source], self.hvec + self.fmat[:, source]

    def _receivers(self, y: Real) -> Real:
        """Law receivers from elementary displacements (z, or w - z for a pad)."""
        j = self.laws.sleeper
        u = y[2 * j + 1].copy()
        pad = self.laws.kind == KIND_PAD
        u[pad] = y[2 * j[pad]] - y[2 * j[pad] + 1]
        return u

    def _static_laws(self, y_p: Real, f_tot: Real) -> tuple[Real, Real]:
        """Solve the static correction forces and law receivers, with the gaps' active set."""
        ns = self.n_sources
        u_p = self._receivers(y_p)
        fp = np.array([self._receivers(f_tot[:, s]) for s in range(ns)]).T  # (S, S)
        for _ in range(4 * ns + 4):
            mmat = np.empty((ns, ns))
            rhs = np.empty((ns, 1))
            for s in range(ns):
                alpha, kappa, rho = _law_coefficients(
                    self.laws.law_kind[s], self.laws.law[s], self.gstate[s], 0.0, 0.0, 0.0, 1.0
                )
                mmat[s] = kappa * fp[s]
                mmat[s, s] += alpha
                rhs[s, 0] = rho - kappa * u_p[s]
            if not _solve_multi(mmat, rhs):
                raise DefectError("the static state of the defective track is singular")
            r0 = rhs[:, 0].copy()
            u0 = u_p + fp @ r0
            changed = False
            for s in range(ns):
                if self.laws.law_kind[s] == LAW_GAP:
                    new = _gap_update(self.laws.law[s], self.gstate[s], u0[s], r0[s], 0, 0, 0.0,
                                      1.0)  # fmt: skip
                    changed |= new != self.gstate[s]
                    self.gstate[s] = new
            if not changed:
                return r0, u0
        raise DefectError("the static state of the gap defects does not settle")

    # -- outputs -------------------------------------------------------------------------
    def outputs(self, out: Real) -> dict[str, Real]:
        """Per-step outputs from the kernel's rows ``out`` (n_steps, 2 K + S)."""
        ne = self.n_points
        return {
            "defect_rail_displacement": out[:, 0:ne:2],
            "defect_sleeper_displacement": out[:, 1:ne:2],
            "defect_force": out[:, ne:],
        }


def no_defects() -> tuple:
    """Return kernel arguments for a track without defects (empty arrays of the right types)."""
    z1, z2, z3 = np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0, 0))
    i1 = np.zeros(0, dtype=np.int64)
    return (z2, z2, z2, i1, 1.0, 0.0, z3, z3, z1, z1, 1.0, z1, i1, i1, i1, z2, z3, z2, z2, z2,
            z1, z1, z1, z1, z1, z2)  # fmt: skip


__all__ = [
    "DEFAULT_ZONE",
    "GAP_CLOSED",
    "LAW_LINEAR",
    "DefectSources",
    "check_time_domain",
    "defect_rows",
    "elementary_green",
    "no_defects",
    "sleeper_tables",
    "source_laws",
]
