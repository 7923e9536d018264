"""Local support defects as unknowns of the one stepper: a row provider that wraps another.

:class:`DefectRows` wraps a wheel row provider (:class:`~.green_rows.PeriodicRows`
or a varying-speed one) and adds S unknowns: the correction forces of the defect
sleepers (:mod:`~.defect_sources`), with their laws
(:class:`~.coupled_contact.SourceLaw`, from :func:`~.defect_sources.source_laws`).
The stepper (:class:`~.vehicle_stepper.VehicleStepper`) sums the terms and solves
every unknown together; nothing in it knows about defects.

Terms per step (one full-range slot of the inner provider):

* wheel <-> wheel: the inner provider's, unchanged;
* defect <-> defect: constant rows (the periodic track between the defect sleepers);
* wheel <-> defect: rows evaluated per step from 1-D tables while the wheel is in
  the zone of influence (:mod:`~._defect_kernel`); no terms outside it.

Example
-------
::

    from wheelrail_ros.model import defects, defect_rows, green_matrix, parameters, vehicle_green
    from wheelrail_ros.model.vehicle_stepper import VehicleStepper
    model = parameters.preset("uic60")
    green, _ = green_matrix.cached_green_matrix(model.track)
    rows = defect_rows.DefectRows.for_green(vehicle_green.single_wheel(green),
                                            model.track, [defects.Defect.voided(0.0)])
    s = VehicleStepper(rows, model.wheel, model.contact, start=-6.0, laws=rows.laws)
    out = s.advance(20000)
    z = rows.receivers(out)["sleeper_displacement"]      # (n, S), m, downward
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ._defect_kernel import _dynamic_rows
from .defect_sources import (
    DEFAULT_ZONE,
    KIND_BALLAST,
    DefectData,
    check_time_domain,
    defect_data,
    source_laws,
    source_rows,
)
from .defects import Defect, DefectError, defects_hash, sleeper_number
from .green_rows import PeriodicRows, static_rows
from .green_table import _bary_weights, lobatto
from .parameters import Track
from .stepper import convolution_weights

Real = npt.NDArray[np.float64]
#: Largest zone of influence accepted, m.
MAX_ZONE_M = 60.0


class DefectRows:
    """A row provider: an inner wheel provider plus the defect sleepers' correction forces.

    Parameters
    ----------
    inner : row provider
        The wheels' rows (duck-typed, :mod:`~.green_rows`): :class:`~.green_rows.
        PeriodicRows` or a varying-speed :class:`~.speed_rows.SpeedRows`. Its term slots
        must cover every lag once (one full-range slot, or lag blocks); a defect row
        takes one term per slot.
    track : Track
        The periodic track of the inner provider's matrices.
    defects : sequence of Defect
        Vertical support defects (``voided``, ``gap=G``, ``ballast.*_z``, ``pad.*_z``).
    settings : tuple
        ``(dt, fmax_hz, df_hz, n_lags, nodes)`` of the inner provider's matrices.
    zone : float
        Zone of influence, m (:data:`~.defect_sources.DEFAULT_ZONE`): a wheel and a
        defect sleeper farther apart do not interact.
    cache_dir : str, Path, None or False
        For :func:`~.defect_sources.defect_data` (False: no cache).
    max_chunk : int
        Steps per :meth:`terms` call (the per-step rows of a chunk are held at once).
    data : DefectData, optional
        The defect data already at hand (from a file, :func:`load_defective_green`).
    """

    def __init__(
        self,
        inner: Any,
        track: Track,
        defects: Sequence[Defect],
        settings: tuple[float, float, float, int, int],
        *,
        zone: float = DEFAULT_ZONE,
        cache_dir: str | Path | None | bool = None,
        max_chunk: int = 256,
        data: DefectData | None = None,
    ) -> None:
        if isinstance(zone, bool) or not (
            isinstance(zone, (int, float)) and math.isfinite(zone) and zone > 0.0
        ):
            raise DefectError(f"the zone of influence must be a distance > 0 m, got {zone!r}")
        if zone > MAX_ZONE_M:
            raise DefectError(
                f"the zone of influence {zone:g} m is beyond {MAX_ZONE_M:g} m (its tables grow "
                "with it; at 9.6 m the truncation error is already 1e-4 of a void's effect)"
            )
        dt, _, _, n_lags, nodes = settings
        if int(inner.n_lags) != int(n_lags) or not math.isclose(inner.dt, dt, rel_tol=1e-12):
            raise ValueError("the defect rows were made for another dt or memory than the rows")
        self.slots = _full_range_slots(np.asarray(inner.lo), np.asarray(inner.hi), int(n_lags))
        self.inner = inner
        self.track = track
        self.defects = check_time_domain(track, defects)
        if not self.defects:
            raise DefectError("DefectRows needs at least one support defect")
        self.sources = source_laws(track, self.defects)
        self.laws = self.sources.laws
        self.zone = float(zone)
        d = track.sleeper.spacing
        self.sleepers = np.array([sleeper_number(x, d) for x in self.defects], dtype=np.int64)
        self.sleeper_positions = self.sleepers * d
        self.cache_path = None
        if data is None:
            data, self.cache_path = defect_data(track, self.defects, settings, zone, cache_dir)
        self.data = data
        self.rail_table, self.sleeper_table = data.rail, data.sleeper
        ns = self.sources.size
        const = source_rows(data.elementary, self.sources)  # (S, S, N_t) g rows
        self._const = convolution_weights(const.reshape(ns * ns, -1), dt) if ns else np.zeros(
            (0, int(n_lags))
        )  # fmt: skip
        self.nodes = lobatto(int(nodes), d)
        self.node_weights = _bary_weights(int(nodes))
        self.hash = defects_hash(track, self.defects)
        # The provider interface (green_rows.py), the inner's plus S unknowns.
        self.offsets = tuple(inner.offsets)
        self.n_wheels = len(self.offsets)
        self.n_unknowns = int(inner.n_unknowns) + ns
        self.n_lags = int(n_lags)
        self.dt = float(inner.dt)
        self.speed_range = tuple(inner.speed_range)
        self.max_chunk = max(1, min(int(max_chunk), int(inner.max_chunk)))
        self.weights = static_rows(inner)  # the inner provider's static stack
        self.lo, self.hi = inner.lo, inner.hi
        self.green = getattr(inner, "green", None)
        self._d64: Real | None = None
        self.precision = getattr(inner, "precision", "double")

    @classmethod
    def for_green(
        cls, green: Any, track: Track, defects: Sequence[Defect], **kwargs: Any
    ) -> DefectRows:
        """Wrap :class:`~.green_rows.PeriodicRows` of a :class:`~.vehicle_green.VehicleGreen`."""
        s = green.settings
        inner = PeriodicRows(green, kwargs.pop("precision", "double"))
        settings = (s.dt, s.fmax_hz, s.df_hz, green.shape[1], s.nodes)
        return cls(inner, track, defects, settings, **kwargs)

    @property
    def n_sources(self) -> int:
        """S, the defect unknowns."""
        return self.sources.size

    @property
    def nbytes(self) -> int:
        """Memory of the defect data (tables and constant rows), bytes."""
        return int(self.rail_table.nbytes + self.sleeper_table.nbytes + self._const.nbytes)

    def summary(self) -> dict[str, Any]:
        """Plain data for a run's JSON."""
        return {
            "support_defects": [dft.spec() for dft in self.defects],
            "track_sha256_with_defects": self.hash,
            "defect_zone_m": self.zone,
            "defect_unknowns": int(self.n_sources),
        }

    # -- the provider interface ------------------------------------------------------------
    def terms(self, xs: Real, first: int) -> tuple[npt.NDArray[np.int64], Real, Real]:
        """Return the inner provider's terms plus the defect pairs (:mod:`~.green_rows`)."""
        t_in, c_in, d_in = self.inner.terms(xs, first)
        k, n, _, n_slots = t_in.shape
        u, ns, nt = self.n_unknowns, self.n_sources, self.n_lags
        t_row = np.full((k, u, u, n_slots), -1, dtype=np.int64)
        t_coef = np.zeros((k, u, u, n_slots))
        t_row[:, :n, :n] = t_in
        t_coef[:, :n, :n] = c_in
        base = self.weights.n_rows + d_in.shape[0]
        if ns:
            const = base + np.arange(ns * ns).reshape(ns, ns)
            for slot in self.slots:
                t_row[:, n:, n:, slot] = const[None]
                t_coef[:, n:, n:, slot] = 1.0
        # One buffer, kept between calls: the inner rows, the constant rows, then this
        # chunk's rows, written in place (no copy of the chunk's rows).
        fixed = d_in.shape[0] + ns * ns
        need = fixed + 2 * k * n * ns
        if self._d64 is None or self._d64.shape[0] < need:
            self._d64 = np.empty((need, nt))
        d64 = self._d64
        d64[: d_in.shape[0]] = d_in
        d64[d_in.shape[0] : fixed] = self._const
        xs = np.ascontiguousarray(xs, dtype=float)
        nn = self.nodes.size
        count = _dynamic_rows(
            xs, nt, np.asarray(self.offsets, dtype=float), self.sleeper_positions.astype(float),
            self.sources.sleeper, self.sources.kind, self.rail_table, self.sleeper_table,
            self.nodes, self.node_weights, float(self.track.sleeper.spacing), self.zone,
            self.dt, base + ns * ns, t_row, t_coef, self.slots, d64[fixed:],
            np.empty((n, xs.size, 2, nn)), np.empty((n, xs.size, 2)), np.empty(nt),
        )  # fmt: skip
        if count < 0:
            raise ValueError(
                f"a wheel came within the zone of influence ({self.zone:g} m) of a defect "
                "sleeper beyond the defect tables' reach; this is a bug, please report it"
            )
        return t_row, t_coef, d64[: fixed + count]

    def __getattr__(self, name: str) -> Any:
        # Anything else a caller asks of a provider (its table, speed grid...) is the inner's.
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    # -- states and outputs ---------------------------------------------------------------
    def preload(self, stepper: Any, sums: Real, loads: Real) -> Real:
        """Set the defect unknowns of a preloaded ``stepper`` to their static state.

        ``sums``: the total weights of every pair at t = 0 (U x U); ``loads``: the
        wheels' P0. Fills the unknowns' force histories, forces, receivers and the
        laws' previous deflections; returns the forces of all U unknowns.
        """
        from .stepper import _F_P, _F_S, _F_W

        n, n_lags = self.n_wheels, self.n_lags
        extra = static_state(self.laws, sums, loads, n)
        every = np.concatenate([np.asarray(loads, dtype=float), extra])
        w_u = sums[n:] @ every
        stepper._buf[n * 2 * n_lags :] = np.repeat(extra, 2 * n_lags)  # noqa: SLF001
        state = stepper._fstate  # noqa: SLF001
        state[n:, _F_P], state[n:, _F_W] = extra, w_u
        # The laws' deflections (-(w + known)) one and two steps back: at rest.
        state[n:, _F_S] = state[n:, _F_S + 1] = -w_u
        return every

    def receivers(self, out: dict[str, Real]) -> dict[str, Real]:
        """Defect outputs from :meth:`VehicleStepper.advance`'s dict (downward, SI).

        ``correction_force`` (n, S): R per source (downward on the sleeper, or on the
        rail for a pad), N; ``sleeper_displacement`` (n, S): the sleeper's z for a
        ballast source, NaN for a pad; ``pad_compression`` (n, S): w - z for a pad,
        NaN for a ballast source.
        """
        n = self.n_wheels
        force = -out["source_force"][:, n:]
        recv = -out["receiver_displacement"][:, n:]
        ballast = self.sources.kind == KIND_BALLAST
        return {
            "correction_force": force,
            "sleeper_displacement": np.where(ballast[None], recv, np.nan),
            "pad_compression": np.where(ballast[None], np.nan, recv),
        }


def _full_range_slots(lo: npt.NDArray[np.int64], hi: npt.NDArray[np.int64], n_lags: int
                      ) -> npt.NDArray[np.int64]:  # fmt: skip
    """Term slots that cover every lag once: a full-range slot, or one slot per lag block.

    (A provider may have several slots per block, e.g. interpolation terms; the kernel
    skips empty slots, so one per block carries a full row.)
    """
    full = np.flatnonzero((lo == 0) & (hi == n_lags))
    if full.size:
        return full[:1].astype(np.int64)
    first: dict[tuple[int, int], int] = {}
    for slot, key in enumerate(zip(lo.tolist(), hi.tolist(), strict=True)):
        first.setdefault(key, slot)
    ranges = sorted(first)
    tiles = ranges and ranges[0][0] == 0 and ranges[-1][1] == n_lags and all(
        a[1] == b[0] for a, b in zip(ranges[:-1], ranges[1:], strict=True)
    )  # fmt: skip
    if not tiles:
        raise ValueError("the inner row provider's term slots do not cover every lag once")
    return np.array([first[r] for r in ranges], dtype=np.int64)


def static_state(laws: Sequence[Any], sums: Real, loads: Real, n_wheels: int) -> Real:
    """Solve the static forces of the unknowns past the wheels under static ``loads``.

    ``sums[u, s]``: the total weights (the static compliance) from source s to
    receiver u; the laws are taken without their rates, a gap's side by an active
    set. Returns the S forces (the stepper's sign).
    """
    n, ns = n_wheels, len(laws)
    if ns == 0:
        return np.zeros(0)
    s_dw, s_dd = sums[n:, :n], sums[n:, n:]
    w_p = s_dw @ np.asarray(loads, dtype=float)
    closed = np.zeros(ns, dtype=bool)
    for _ in range(2 * ns + 2):
        k = np.array([law.stiffness + (law.gap_stiffness if c else 0.0)
                      for law, c in zip(laws, closed, strict=True)])  # fmt: skip
        p_ref = np.array([law.p_ref + law.stiffness * law.w_ref
                          - (law.gap_stiffness * law.gap if c else 0.0)
                          for law, c in zip(laws, closed, strict=True)])  # fmt: skip
        # P = p_ref - k w with w = w_p + S_dd P
        force = np.linalg.solve(np.eye(ns) + k[:, None] * s_dd, p_ref - k * w_p)
        w = w_p + s_dd @ force
        now = np.array([w[q] < -law.gap for q, law in enumerate(laws)])
        if np.array_equal(now, closed):
            return force
        closed = now
    raise DefectError("the static state of the gap defects does not settle")


# --------------------------------------------------------------------------- files

DEFECTIVE_FORMAT = "wheelrail_ros/defective-green-matrix"
DEFECTIVE_VERSION = 1


def save_defective_green(path: str | Path, green: Any, rows: DefectRows) -> None:
    """Write the Green matrix with the defect data of ``rows`` into one checked file.

    Format ``wheelrail_ros/defective-green-matrix`` v1 (.npz, no pickle): the periodic
    Green matrix (its metadata nested) and the defects' 1-D tables and constant rows,
    with the defects, their hash (:func:`~.defects.defects_hash`) and the zone in the
    metadata; SHA-256 of the metadata and of the arrays.
    """
    import json

    from . import cache
    from .green_matrix import _content_hash, _sha256

    meta = _defective_meta(green, rows)
    text = json.dumps(meta, sort_keys=True)
    arrays = {
        "rail": green.rail, "sleeper": green.sleeper, "defect_rail": rows.data.rail,
        "defect_sleeper": rows.data.sleeper, "defect_elementary": rows.data.elementary,
    }  # fmt: skip
    with cache.atomic_write(Path(path)) as fh:
        np.savez(fh, metadata_json=np.array(text), metadata_sha256=np.array(_sha256(text.encode())),
                 content_sha256=np.array(_content_hash(arrays)), **arrays)  # fmt: skip


def _defective_meta(green: Any, rows: DefectRows) -> dict[str, Any]:
    return {
        "format": DEFECTIVE_FORMAT,
        "version": DEFECTIVE_VERSION,
        "green_matrix": green.metadata(),
        "support_defects": [dft.as_dict() for dft in rows.defects],
        "support_defects_spec": [dft.spec() for dft in rows.defects],
        "track_sha256_with_defects": rows.hash,
        "defect_zone_m": rows.zone,
    }


def load_defective_green(
    path: str | Path, track: Track, defects: Sequence[Defect], zone: float = DEFAULT_ZONE
) -> tuple[Any, DefectData]:
    """Load a file of :func:`save_defective_green` made for exactly ``track`` and ``defects``.

    Returns ``(GreenMatrix, DefectData)``. A periodic Green matrix file, a file made
    for other defects, another zone or another track is refused, naming the file and
    what differs (:class:`~.green_matrix.GreenMatrixFileError`).
    """
    import json

    from . import matrix_file
    from .green_matrix import (
        FORMAT_NAME,
        GreenMatrix,
        GreenMatrixFileError,
        load_green_matrix,
        read_checked_npz,
    )

    path = Path(path)
    where = f"Green matrix file {path}"
    try:
        meta, arrays = read_checked_npz(
            path, what="defective Green matrix file", format_name=DEFECTIVE_FORMAT,
            version=DEFECTIVE_VERSION,
            arrays=("rail", "sleeper", "defect_rail", "defect_sleeper", "defect_elementary"),
            recompute="wheelrail precompute --support-defect ...",
        )  # fmt: skip
    except GreenMatrixFileError as exc:
        periodic = f"format {FORMAT_NAME!r}" in str(exc) or matrix_file.is_v2(path)
        if not periodic and "missing" in str(exc):
            try:  # a periodic Green matrix file lacks the defect arrays
                load_green_matrix(path)
                periodic = True
            except GreenMatrixFileError:
                pass
        if periodic:
            raise GreenMatrixFileError(
                f"{where} is a Green matrix of the periodic track; a track with support "
                "defects needs a file from `wheelrail precompute --support-defect ... -o FILE`"
            ) from None
        raise
    specs = ", ".join(dft.spec() for dft in check_time_domain(track, defects))
    if meta.get("track_sha256_with_defects") != defects_hash(track, defects):
        raise GreenMatrixFileError(
            f"{where} was made for the support defects "
            f"{', '.join(meta.get('support_defects_spec', [])) or '(none)'} of its track, not "
            f"for {specs} on this one (--track and --support-defect must match the file's)"
        )
    if not math.isclose(float(meta.get("defect_zone_m", math.nan)), zone, rel_tol=1e-12):
        raise GreenMatrixFileError(
            f"{where} was made for a zone of influence of {meta.get('defect_zone_m')!r} m, "
            f"not {zone:g} m"
        )
    inner = dict(meta["green_matrix"])
    from .green_matrix import GreenMatrixSettings, _metadata

    try:
        settings = GreenMatrixSettings(**inner["settings"])
    except (TypeError, ValueError) as exc:
        raise GreenMatrixFileError(f"{where}: invalid settings inside: {exc}") from None
    if json.dumps(_metadata(track, settings, arrays["rail"].shape), sort_keys=True) != json.dumps(
        inner, sort_keys=True
    ):
        raise GreenMatrixFileError(f"{where}: its matrix was made for another track or shape")
    green = GreenMatrix(track, settings, arrays["rail"], arrays["sleeper"])
    data = DefectData(arrays["defect_rail"], arrays["defect_sleeper"], arrays["defect_elementary"])
    return green, data
