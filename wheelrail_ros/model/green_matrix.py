"""The track Green matrix of section 4, eqs. (31)-(34), and its file format.

For a wheel moving at speed V, sampled every dt, and a memory T, the rail's
Green matrix has ``N_g = d / (V dt)`` rows, one per contact position
``x_i = i V dt`` in a sleeper bay (x_0 = 0 above a sleeper), and
``N_t = T / dt + 1`` columns, one per lag ``t_j = j dt``:

    rail[i, j] = g_w(x_i, x_i - V t_j, t_j)    m/(N s)

the rail displacement at the contact point at time t per unit impulse the
wheel gave the rail ``t_j`` earlier, ``V t_j`` behind (eq. (31)). Periodicity,
eqs. (27) and (34), makes row ``i`` serve every contact position
``x_i + k d``. The sleeper matrix is the same for the vertical displacement of
the sleeper nearest the contact point (sleeper 0 for x_i < d/2, else 1).

How it is computed. The entries are samples of the track's speed-independent
real Green functions, tabulated at Chebyshev-Lobatto node pairs of each bay pair
(:mod:`wheelrail_ros.model.green_table`: the exact periodic receptance, its
Filon transform to every lag, barycentric interpolation to the rows). The
matrix of a speed is assembled from the table; :func:`cached_green_matrix`
caches the table too, so another speed or memory on the same track and dt costs
only the assembly. The paper instead samples every 0.02 m and interpolates by
splines.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import cache, matrix_file
from .green_table import GreenTable, compute_green_table, green_table
from .impulse import (
    DEFAULT_DF_HZ,
    DEFAULT_FMAX_HZ,
)
from .parameters import ParameterError, Track, parameter_hash, to_dict

FORMAT_NAME = "wheelrail_ros/green-matrix"
FORMAT_VERSION = 2
READ_VERSIONS = (1, 2)
"""Versions :func:`load_green_matrix` reads: 1 (``.npz``) and 2 (mapped, :mod:`.matrix_file`)."""
FILE_SUFFIX = ".wrgm"
Real = npt.NDArray[np.float64]
Progress = Callable[[str, float], None]


GreenMatrixFileError = matrix_file.MatrixFileError
"""A Green matrix file that cannot be used: unreadable, corrupt, foreign or stale."""


def _check_whole(name: str, value: float, what: str) -> int:
    n = round(value)
    if n < 1 or abs(value - n) > 1e-6:
        raise ParameterError(f"{name}: {what} must be a whole number, got {value:.9g}")
    return int(n)


@dataclasses.dataclass(frozen=True)
class GreenMatrixSettings:
    """What a Green matrix is computed for, besides the track.

    Attributes
    ----------
    speed : float
        Wheel speed V, m/s.
    dt : float
        Time step, s. ``d / (V dt)`` must be a whole number (the rows of one bay).
    memory : float
        Memory T, s: lags 0 .. T are kept (eq. (33)). ``T / dt`` must be whole.
    fmax_hz : float
        Band limit of the inverse Fourier integral, Hz (the paper: 2872 Hz).
    df_hz : float
        Frequency step of the inverse Fourier integral, Hz.
    nodes : int
        Chebyshev-Lobatto nodes per bay for the spatial interpolation.
    """

    speed: float = 24.0
    dt: float = 25e-6
    memory: float = 0.1
    fmax_hz: float = DEFAULT_FMAX_HZ
    df_hz: float = DEFAULT_DF_HZ
    nodes: int = 16

    def __post_init__(self) -> None:
        for name in ("speed", "dt", "memory", "fmax_hz", "df_hz"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value) or value <= 0.0:
                raise ParameterError(f"{name} must be finite and > 0, got {value!r}")
            object.__setattr__(self, name, float(value))
        if int(self.nodes) != self.nodes or self.nodes < 4:
            raise ParameterError(f"nodes must be an integer >= 4, got {self.nodes!r}")
        object.__setattr__(self, "nodes", int(self.nodes))
        if self.fmax_hz >= 0.5 / self.dt:
            raise ParameterError(
                f"fmax_hz {self.fmax_hz:g} Hz must be below the Nyquist frequency "
                f"{0.5 / self.dt:g} Hz of dt = {self.dt:g} s"
            )
        _check_whole("memory", self.memory / self.dt, "memory / dt")

    def shape(self, spacing: float) -> tuple[int, int]:
        """``(N_g, N_t)`` for sleeper bay ``spacing`` (m); refuses a non-whole N_g."""
        n_g = _check_whole(
            "speed, dt", spacing / (self.speed * self.dt), "the sleeper bay d / (V dt)"
        )
        return n_g, round(self.memory / self.dt) + 1


@dataclasses.dataclass(frozen=True)
class GreenMatrix:
    """The track Green matrix and the sleeper matrix, with what they were made for.

    Attributes
    ----------
    track : Track
        The track parameters.
    settings : GreenMatrixSettings
        Speed, time step, memory and numerical settings.
    rail : ndarray, shape (N_g, N_t)
        ``g_w(x_i, x_i - V t_j, t_j)``, m/(N s).
    sleeper : ndarray, shape (N_g, N_t)
        The nearest sleeper's vertical displacement per impulse, m/(N s).
    """

    track: Track
    settings: GreenMatrixSettings
    rail: Real
    sleeper: Real

    @property
    def n_positions(self) -> int:
        """N_g, the contact positions of one sleeper bay."""
        return self.rail.shape[0]

    @property
    def n_lags(self) -> int:
        """N_t, the lags 0 .. T."""
        return self.rail.shape[1]

    @property
    def positions(self) -> Real:
        """Contact positions ``x_i`` in the bay, m (x = 0 above a sleeper)."""
        return np.arange(self.n_positions) * self.settings.speed * self.settings.dt

    @property
    def lags(self) -> Real:
        """Lags ``t_j``, s."""
        return np.arange(self.n_lags) * self.settings.dt

    def metadata(self) -> dict[str, Any]:
        """Everything the matrix depends on, as stored in the file."""
        return _metadata(self.track, self.settings, self.rail.shape)

    def save(self, path: str | Path, version: int = FORMAT_VERSION) -> None:
        """Write the matrix to ``path`` atomically, in format v2 (mapped on load; no pickle).

        ``version=1`` writes the previous ``.npz`` format, for tools that still need it.
        """
        if version == 1:
            _save_v1(path, self.track, self.settings, {"rail": self.rail, "sleeper": self.sleeper})
            return
        if version != FORMAT_VERSION:
            raise ValueError(f"version must be 1 or {FORMAT_VERSION}, got {version!r}")
        matrix_file.write_v2(path, self.metadata(), {"rail": self.rail, "sleeper": self.sleeper})


def _save_v1(path: str | Path, track: Track, settings: GreenMatrixSettings, arrays: dict) -> None:
    meta = _metadata(track, settings, arrays["rail"].shape) | {"version": 1}
    del meta["settings_sha256"]
    meta_json = json.dumps(meta, sort_keys=True)
    with cache.atomic_write(path) as fh:
        np.savez(
            fh,
            metadata_json=np.array(meta_json),
            metadata_sha256=np.array(_sha256(meta_json.encode())),
            content_sha256=np.array(_content_hash(arrays)),
            **arrays,
        )


_sha256 = matrix_file.sha256_hex
_content_hash = matrix_file.v1_content_hash  # the v1 files' content hash
read_checked_npz = matrix_file.read_checked_npz


def _identity(track: Track, settings: GreenMatrixSettings, shape: tuple[int, int]) -> dict:
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "track": to_dict(track),
        "track_sha256": parameter_hash(track),
        "settings": dataclasses.asdict(settings),
        "shape": list(shape),
        "units": {"rail": "m/(N s)", "sleeper": "m/(N s)", "speed": "m/s", "dt": "s"},
    }


_IDENTITY_KEYS = ("format", "version", "track", "track_sha256", "settings", "shape", "units")


def _metadata(track: Track, settings: GreenMatrixSettings, shape: tuple[int, int]) -> dict:
    meta = _identity(track, settings, shape)
    meta["settings_sha256"] = _sha256(json.dumps(meta, sort_keys=True).encode())
    return meta


def settings_hash(track: Track, settings: GreenMatrixSettings) -> str:
    """SHA-256 of the track parameters and settings: the identity of a matrix."""
    shape = settings.shape(track.sleeper.spacing)
    return _metadata(track, settings, shape)["settings_sha256"]


def read_matrix_file(
    path: str | Path, what: str, recompute: str, verify: str = "once",
    v1: tuple[str, int, tuple[str, ...] | None] = (FORMAT_NAME, 1, ("rail", "sleeper")),
) -> tuple[dict[str, Any], dict[str, Real]]:  # fmt: skip
    """Read a Green matrix file of either version: (metadata, arrays), checked.

    v2 is mapped (:func:`~wheelrail_ros.model.matrix_file.read_v2`); a v1 ``.npz``
    is read by :func:`~wheelrail_ros.model.matrix_file.read_checked_npz` with the
    format name, version and arrays of ``v1``.
    """
    path = Path(path)
    if matrix_file.is_v2(path):
        return matrix_file.read_v2(path, what=what, format_name=FORMAT_NAME,
                                   versions=(FORMAT_VERSION,), recompute=recompute,
                                   verify=verify)  # fmt: skip
    name, version, arrays = v1
    return matrix_file.read_checked_npz(path, what=what, format_name=name, version=version,
                                        arrays=arrays, recompute=recompute)  # fmt: skip


def load_green_matrix(
    path: str | Path,
    track: Track | None = None,
    settings: GreenMatrixSettings | None = None,
    verify: str = "once",
) -> GreenMatrix:
    """Load and check a Green matrix file (format v2, mapped; or v1).

    Parameters
    ----------
    path : str or Path
        A file written by :meth:`GreenMatrix.save`.
    track, settings : optional
        When given, the file must have been computed for exactly these; a
        file made for other values is refused as stale, naming what differs.
    verify : {"once", "always"}
        v2: verify the content checksum once per file and record it, or on
        every load (:mod:`~wheelrail_ros.model.matrix_file`). v1 files are
        always verified (they are read whole).

    Returns
    -------
    GreenMatrix
        For v2 the arrays are read-only views of the mapped file.

    Raises
    ------
    GreenMatrixFileError
        Missing, truncated, corrupt, foreign, of another format version,
        tampered with, or stale; the message names the file and the reason.
    """
    path = Path(path)
    meta, arrays = read_matrix_file(path, "Green matrix file", "wheelrail precompute", verify)
    where = f"Green matrix file {path}"
    if not {"rail", "sleeper"} <= set(arrays):
        raise GreenMatrixFileError(f"{where}: not a Green matrix (missing rail or sleeper)")
    file_track, file_settings = checked_parameters(meta, where)
    shape = tuple(meta["shape"])
    if arrays["rail"].shape != shape or arrays["sleeper"].shape != shape:
        raise GreenMatrixFileError(f"{where}: matrix shape does not match its metadata")
    check_wanted(where, file_track, file_settings, track, settings)
    return GreenMatrix(file_track, file_settings, arrays["rail"], arrays["sleeper"])


def checked_parameters(meta: dict[str, Any], where: str) -> tuple[Track, GreenMatrixSettings]:
    """Return the track and settings of a file's metadata, checked against hashes and shape.

    Raises :class:`GreenMatrixFileError` (naming ``where``) for invalid parameters,
    a track or (v2) parameter hash that does not match, or a shape that does not
    follow from the settings (an edited setting with its hash recomputed).
    """
    from .parameters import from_dict  # local: keeps the import graph one-way

    try:
        file_track = from_dict({**meta["track"], "wheel": _DUMMY_WHEEL, "contact": _DUMMY_CONTACT})
        file_settings = GreenMatrixSettings(**meta["settings"])
        shape = tuple(int(n) for n in meta.get("shape", ()))
    except (ParameterError, TypeError, KeyError, ValueError) as exc:
        raise GreenMatrixFileError(f"{where}: invalid parameters inside: {exc}") from None
    file_track = file_track.track
    if parameter_hash(file_track) != meta.get("track_sha256"):
        raise GreenMatrixFileError(f"{where}: track parameters do not match their hash")
    try:
        expected = file_settings.shape(file_track.sleeper.spacing)
    except ParameterError as exc:
        raise GreenMatrixFileError(f"{where}: invalid settings inside: {exc}") from None
    if meta.get("version", 1) >= 2 and meta.get("settings_sha256") != _sha256(
        json.dumps({k: meta.get(k) for k in _IDENTITY_KEYS}, sort_keys=True).encode()
    ):
        raise GreenMatrixFileError(f"{where}: parameters do not match their hash (modified?)")
    if shape != expected:
        raise GreenMatrixFileError(
            f"{where}: matrix shape {' x '.join(map(str, shape))} does not match its settings "
            f"(N_g x N_t = {expected[0]} x {expected[1]} for d = "
            f"{file_track.sleeper.spacing:g} m, V = {file_settings.speed:g} m/s, "
            f"dt = {file_settings.dt:g} s, T = {file_settings.memory:g} s)"
        )
    return file_track, file_settings


def check_wanted(
    where: str, file_track: Track, file_settings: GreenMatrixSettings,
    track: Track | None, settings: GreenMatrixSettings | None,
) -> None:  # fmt: skip
    """Refuse, as stale, a file made for another track or settings than those wanted."""
    if track is not None and parameter_hash(track) != parameter_hash(file_track):
        raise GreenMatrixFileError(
            f"{where}: stale, computed for other track parameters ({_diff(file_track, track)})"
        )
    if settings is not None and settings != file_settings:
        differ = [
            f"{f.name} {getattr(file_settings, f.name)!r} in the file, "
            f"{getattr(settings, f.name)!r} wanted"
            for f in dataclasses.fields(settings)
            if getattr(settings, f.name) != getattr(file_settings, f.name)
        ]
        raise GreenMatrixFileError(f"{where}: stale, computed for {'; '.join(differ)}")


_DUMMY_WHEEL = {"mass": 1.0, "static_load": 0.0}
_DUMMY_CONTACT = {"hertz_constant": 1.0}


def _diff(a: Track, b: Track) -> str:
    da, db = to_dict(a), to_dict(b)
    out = [
        f"{s}.{k} {da[s][k]!r} in the file, {db[s][k]!r} wanted"
        for s in da
        for k in da[s]
        if da[s][k] != db[s][k]
    ]
    return "; ".join(out) or "parameter hash differs"


def compute_green_matrix(
    track: Track,
    settings: GreenMatrixSettings | None = None,
    progress: Progress | None = None,
    table: GreenTable | None = None,
    out: tuple[Real, Real] | None = None,
) -> GreenMatrix:
    """Compute the rail and sleeper Green matrices of section 4.

    Parameters
    ----------
    track : Track
        Track parameters.
    settings : GreenMatrixSettings, optional
        Speed, dt, memory and numerical settings (default: the paper's 24 m/s,
        25 us, 0.1 s, band limit 2872 Hz).
    progress : callable, optional
        Called as ``progress(stage, fraction)`` as the work goes on.
    table : GreenTable, optional
        The track's Green-function table for these dt, band and nodes, with a
        memory and reach at least the matrix's (else it is computed).
    out : (ndarray, ndarray), optional
        Where to write the rail and sleeper matrices (C-contiguous float64 of shape
        ``(N_g, N_t)``, e.g. the arrays of a file being written in place).

    Returns
    -------
    GreenMatrix
    """
    settings = settings or GreenMatrixSettings()
    report = progress or (lambda stage, fraction: None)
    d = track.sleeper.spacing
    n_g, n_t = settings.shape(d)
    s = settings
    if table is None:
        # The table's stages take the first 80 % of the progress, in order.
        share = {"receptance": (0.0, 0.4), "time transform": (0.4, 0.4)}

        def inner(stage: str, fraction: float) -> None:
            lo, width = share.get(stage, (0.0, 0.0))
            report(stage, lo + width * fraction)

        table = compute_green_table(
            track, s.dt, s.memory, s.fmax_hz, s.df_hz, s.nodes, s.speed * s.memory, inner
        )
    elif (table.dt, table.fmax_hz, table.df_hz, table.nodes) != (s.dt, s.fmax_hz, s.df_hz, s.nodes):
        raise ValueError("the Green table was made for another dt, band limit or nodes")
    if parameter_hash(table.track) != parameter_hash(track):
        raise ValueError("the Green table was made for another track")
    if table.n_lags < n_t:
        raise ValueError(f"the Green table's memory {table.memory:g} s is below {s.memory:g} s")
    positions = np.arange(n_g) * (s.speed * s.dt)
    report("rail", 0.8)
    rail_out, sleeper_out = (None, None) if out is None else out
    rail = table.rail_matrix(positions, 0.0, s.speed, n_t, out=rail_out)
    report("sleeper", 0.9)
    sleeper = table.sleeper_matrix(positions, 0.0, s.speed, n_t, out=sleeper_out)
    report("done", 1.0)
    return GreenMatrix(track, settings, rail, sleeper)


def default_cache_dir() -> Path:
    """Where computed Green matrices are kept.

    ``$WHEELRAIL_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/wheelrail_ros``,
    else ``~/.cache/wheelrail_ros`` (:func:`wheelrail_ros.model.cache.cache_dir`).
    """
    return cache.cache_dir()


def cached_green_matrix(
    track: Track,
    settings: GreenMatrixSettings | None = None,
    cache_dir: str | Path | None = None,
    progress: Progress | None = None,
) -> tuple[GreenMatrix, Path]:
    """Load the Green matrix for ``track`` and ``settings`` from the cache, or compute it.

    The file name carries :func:`settings_hash`, so different tracks or
    settings never collide. A missing matrix is assembled from the track's
    cached Green-function table
    (:func:`~wheelrail_ros.model.green_table.green_table`), so a new speed on a
    track already computed costs only the assembly. Through
    :mod:`wheelrail_ros.model.cache`: an unusable cache directory is refused
    before computing (naming ``WHEELRAIL_CACHE_DIR``), concurrent processes
    compute one entry once under a file lock, a hit is logged with its file and
    a file that fails its checks is recomputed with the reason logged.

    Returns
    -------
    (GreenMatrix, Path)
        The matrix and its file. Computed or loaded, its arrays are read-only views
        of the mapped file (a miss assembles the matrix straight into it).

    Raises
    ------
    wheelrail_ros.model.cache.CacheDirError
        The cache directory cannot be created or written.
    """
    settings = settings or GreenMatrixSettings()
    path = cache.entry_path(f"green-{settings_hash(track, settings)[:20]}{FILE_SUFFIX}", cache_dir)

    def compute() -> GreenMatrix:
        # The speed-independent table is cached too: another speed on this track is cheap.
        s = settings
        table = green_table(
            track, s.dt, s.memory, s.fmax_hz, s.df_hz, s.nodes, s.speed * s.memory,
            path.parent, progress,
        )  # fmt: skip
        # Assembled straight into the mapped file (no copy, no second 2 x N_g x N_t in
        # memory); the matrix returned is the file's read-only contents, as a load gives.
        shape = s.shape(track.sleeper.spacing)
        specs = {"rail": (shape, np.float64), "sleeper": (shape, np.float64)}
        with matrix_file.create_v2(path, _metadata(track, s, shape), specs) as arrays:
            return compute_green_matrix(track, settings, progress, table=table,
                                        out=(arrays["rail"], arrays["sleeper"]))  # fmt: skip

    matrix, _ = cache.load_or_compute(
        path,
        load=lambda p: load_green_matrix(p, track, settings),
        compute=compute,
        save=lambda m, p: None,  # compute wrote the file
        load_errors=(GreenMatrixFileError,),
        what="green matrix",
    )
    return matrix, path
