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

Per step the stepper convolves (eq. (40), the same weights as the wheels;
:class:`~.defect_rows.DefectRows` provides the rows):

* wheel <- source: the sleeper (and rail) at ``s_j`` per impulse on the rail at the
  wheel, by reciprocity the rail at the wheel per impulse at ``s_j``: the 1-D
  tables (:func:`sleeper_tables`) at the wheel's present position;
* receiver <- wheel: the same tables at the wheel's past positions;
* receiver <- source: constant in time, the periodic track's responses between the
  defect sleepers (:func:`elementary_green`, from
  :meth:`~wheelrail_ros.model.track.PeriodicTrack.rail_response_tensor` by the
  Filon transform of the Green table).

All of them are Green functions of the *periodic* track, which decay within the
usual memory; the long ringing of a voided sleeper comes out of the feedback
through the correction forces and is not truncated by the memory.

The laws are :class:`~.coupled_contact.SourceLaw` (BDF2 rates on the step grid,
second order as the convolutions). A **gap** ``G`` (a hanging sleeper) removes the
regular ballast's force and puts the gap ballast's ``[k_g (z - G) + c_g z']_+`` back
while ``z > G`` (it pushes and never pulls).

**Zone of influence.** A wheel and a defect sleeper farther apart than ``zone``
(default :data:`DEFAULT_ZONE`, m) do not interact: their rows are dropped. The
truncation error is measured in ``docs/defects.md``; the defect sleepers always
interact with each other.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from . import cache
from .coupled_contact import SourceLaw
from .defects import Defect, DefectError, check, defects_hash, sleeper_number
from .green_table import filon_transform
from .impulse import frequency_grid
from .parameters import Track

Real = npt.NDArray[np.float64]

#: Default zone of influence, m: wheel-sleeper interactions beyond it are dropped.
DEFAULT_ZONE = 9.0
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
class DefectSourceSet:
    """The sources of a defect set: per source its sleeper (index), kind and law.

    Every source is stored *upward* (its force and its receiver negated: ``R' = -R``
    on the sleeper, receiver ``-z``, or ``-(w - z)`` for a pad), so that the
    stepper's :class:`~.coupled_contact.SourceLaw` switches the gap where the
    sleeper meets the ballast (``-z < -G``). A linear law reads the same either way.
    """

    sleeper: npt.NDArray[np.int64]
    kind: npt.NDArray[np.int64]
    laws: tuple[SourceLaw, ...]

    @property
    def size(self) -> int:
        """The number of sources S."""
        return int(self.sleeper.size)


def source_laws(track: Track, defects: Sequence[Defect]) -> DefectSourceSet:
    """Return the sources of ``defects`` (checked for the time domain) and their laws.

    Ballast: ``R = -(dk z + dc z')`` with the changes of the ballast's spring and
    damper; a gap G removes the regular ballast (``k_r z + c_r z'``) and puts the gap
    ballast's ``[k_g (z - G) + c_g z']_+`` back while ``z > G`` (``k_g, c_g`` the
    overridden or regular ballast below it). Pad: ``R = -(dk u + dc u')`` on the
    compression ``u = w - z``. Rates are the stepper's backward differences.
    """
    sleeper, kind, laws = [], [], []
    pad, bal = track.pad, track.ballast
    for j, dft in enumerate(check_time_domain(track, defects)):
        o = dict(dft.overrides)
        kb = o.get("ballast.stiffness_z", bal.stiffness_z)
        cb = o.get("ballast.damping_z", bal.damping_z)
        if "pad.stiffness_z" in o or "pad.damping_z" in o:
            sleeper.append(j)
            kind.append(KIND_PAD)
            laws.append(SourceLaw(
                stiffness=o.get("pad.stiffness_z", pad.stiffness_z) - pad.stiffness_z,
                damping=o.get("pad.damping_z", pad.damping_z) - pad.damping_z,
            ))  # fmt: skip
        if dft.gap is not None:
            sleeper.append(j)
            kind.append(KIND_BALLAST)
            laws.append(SourceLaw(
                stiffness=-bal.stiffness_z, damping=-bal.damping_z, gap=dft.gap,
                gap_stiffness=kb, gap_damping=cb,
            ))  # fmt: skip
        elif "ballast.stiffness_z" in o or "ballast.damping_z" in o:
            sleeper.append(j)
            kind.append(KIND_BALLAST)
            laws.append(SourceLaw(stiffness=kb - bal.stiffness_z, damping=cb - bal.damping_z))
    return DefectSourceSet(
        np.array(sleeper, dtype=np.int64), np.array(kind, dtype=np.int64), tuple(laws)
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


def source_rows(elementary: Real, sources: DefectSourceSet) -> Real:
    """Rows ``[s, t, m]``: source s's receiver per unit impulse of source t, m/(N s).

    The receiver and the load are the same combination of elementary points (the
    sleeper; the rail minus the sleeper for a pad); upward for both, so the sign stays.
    """
    ns = sources.size
    combo = np.zeros((ns, elementary.shape[0]))
    for s, (j, kind) in enumerate(zip(sources.sleeper, sources.kind, strict=True)):
        combo[s, 2 * j + 1] = -1.0 if kind == KIND_PAD else 1.0
        if kind == KIND_PAD:
            combo[s, 2 * j] = 1.0
    return np.einsum("se,efm,tf->stm", combo, elementary, combo)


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
class DefectData:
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


def defect_data(
    track: Track,
    defects: Sequence[Defect],
    settings: tuple[float, float, float, int, int],
    zone: float,
    cache_dir: str | Path | None = None,
) -> tuple[DefectData, Path | None]:
    """Return the :class:`DefectData` of ``defects`` for ``(dt, fmax, df, n_lags, nodes)``.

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

    def compute() -> DefectData:
        rail, sleeper = sleeper_tables(track, fmax_hz, df_hz, dt, n_lags, nodes, bays)
        return DefectData(rail, sleeper, elementary_green(track, sleepers, fmax_hz, df_hz, dt,
                                                          n_lags))  # fmt: skip

    if cache_dir is False:
        return compute(), None
    meta = _rows_meta(track, checked, settings, bays)
    key = hashlib.sha256(json.dumps(meta, sort_keys=True).encode()).hexdigest()[:20]
    path = cache.entry_path(f"defect-rows-{key}.npz", cache_dir)

    def load(p: Path) -> DefectData:
        try:
            with np.load(p, allow_pickle=False) as npz:
                if json.loads(str(npz["metadata_json"])) != meta:
                    raise DefectRowsError(f"{p} was made for other defects or settings")
                return DefectData(npz["rail"], npz["sleeper"], npz["elementary"])
        except (OSError, ValueError, KeyError, EOFError) as exc:
            raise DefectRowsError(f"{p} is unreadable: {exc}") from None

    def save(rows: DefectData, p: Path) -> None:
        with cache.atomic_write(p) as fh:
            np.savez(fh, metadata_json=np.array(json.dumps(meta, sort_keys=True)),
                     **dataclasses.asdict(rows))  # fmt: skip

    rows, _ = cache.load_or_compute(
        path, load=load, compute=compute, save=save, load_errors=(DefectRowsError,),
        what="defect rows",
    )  # fmt: skip
    return rows, path
