"""The report's bookkeeping: quantities, figures, Green matrices, runs, timings.

:class:`Report` is what every stage of the report (:mod:`.frequency`,
:mod:`.time_domain`) receives: it records a number against its entry in
:data:`.cases.QUANTITIES`, opens and saves figures, loads each Green matrix once
from the cache (and lets it go when the stages that use it are done) and runs
simulations, logging every setting for the markdown.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..model import excitation as ex
from ..model import green_matrix as gm
from ..model import simulation as sim
from ..model.parameters import preset
from . import cases as c

Real = npt.NDArray[np.float64]
Progress = Callable[[str, float], None]
FigureCallback = Callable[[Path], None]


@dataclasses.dataclass
class Quantity:
    """One reported number (SI in ``ours``/``paper``; ``scale`` converts for display)."""

    key: str
    label: str
    figure: str
    kind: str  # "quoted", "held_back" or "ours"
    ours: float
    unit: str
    paper: float | None = None
    display_unit: str = ""
    scale: float = 1.0
    note: str = ""
    digits: int = 4

    @property
    def relative_difference(self) -> float | None:
        """``(ours - paper) / paper``, or None without a (nonzero) paper value."""
        if self.paper is None or self.paper == 0.0:
            return None
        return (self.ours - self.paper) / self.paper

    def as_json(self) -> dict[str, Any]:
        """Return the ``validation.json`` entry."""
        return {
            "label": self.label,
            "figure": self.figure,
            "kind": self.kind,
            "paper": self.paper,
            "ours": self.ours,
            "unit": self.unit,
            "relative_difference": self.relative_difference,
            "note": self.note,
        }


# --------------------------------------------------------------------------- helpers


def refine(f: Real, y: Real, k: int) -> tuple[float, float]:
    """Vertex of the parabola through samples k-1, k, k+1 of log y; (f_k, y_k) if degenerate."""
    if k <= 0 or k >= f.size - 1:
        return float(f[k]), float(y[k])
    v = np.log(y[k - 1 : k + 2])
    h = f[k] - f[k - 1]
    denom = v[0] - 2.0 * v[1] + v[2]
    if denom == 0.0 or abs(f[k + 1] - f[k] - h) > 1e-9 * h:
        return float(f[k]), float(y[k])
    s = 0.5 * (v[0] - v[2]) / denom
    s = max(-1.0, min(1.0, s))
    return float(f[k] + s * h), float(np.exp(v[1] - 0.25 * (v[0] - v[2]) * s))


def extremum(f: Real, y: Real, lo: float, hi: float, kind: str) -> tuple[float, float]:
    """Return the largest local maximum (``"max"``) or smallest local minimum of y in [lo, hi]."""
    inner = np.arange(1, f.size - 1)
    if kind == "max":
        is_ext = (y[1:-1] > y[:-2]) & (y[1:-1] > y[2:])
    else:
        is_ext = (y[1:-1] < y[:-2]) & (y[1:-1] < y[2:])
    idx = inner[is_ext & (f[1:-1] >= lo) & (f[1:-1] <= hi)]
    if idx.size == 0:
        raise ArithmeticError(f"no local {kind} of the curve in {lo:g}..{hi:g} Hz")
    k = int(idx[np.argmax(y[idx])] if kind == "max" else idx[np.argmin(y[idx])])
    return refine(f, y, k)


def harmonics(freq: Real, amp: Real, fundamental: float, fmax: float) -> tuple[Real, Real]:
    """Return the spectrum at the multiples of ``fundamental`` up to ``fmax`` (nearest bins)."""
    df = freq[1] - freq[0]
    k = np.arange(1, int(fmax / fundamental + 1e-9) + 1)
    bins = np.rint(k * fundamental / df).astype(int)
    bins = bins[bins < freq.size]
    return freq[bins], amp[bins]


def amp_at(freq: Real, amp: Real, f0: float) -> float:
    """Return the spectrum amplitude at the bin nearest to ``f0``."""
    return float(amp[int(np.argmin(np.abs(freq - f0)))])


PLOT_BUCKETS = 2000
"""A plotted line of more samples keeps each of this many buckets' min and max (below)."""


def envelope_indices(y: Real, buckets: int = PLOT_BUCKETS) -> npt.NDArray[np.int64]:
    """Return the indices of the first, the last and each bucket's extreme samples.

    A figure is 576 pixels wide at the report's 90 dpi, so a line of 30 000 samples
    draws the same through its per-bucket extremes (in their order) as through
    every sample, at a tenth of the drawing cost; the numbers are not touched.
    """
    n = y.size
    width = -(-n // buckets)
    padded = np.concatenate([y, np.full(width * buckets - n, y[-1])]).reshape(buckets, width)
    base = np.arange(buckets) * width
    keep = np.concatenate(
        [[0, n - 1], base + padded.argmin(axis=1), base + padded.argmax(axis=1)]
    )
    return np.unique(np.minimum(keep, n - 1))


def envelope(line: Any, buckets: int = PLOT_BUCKETS) -> None:
    """Thin a long plotted line (x increasing, finite, no markers) to its envelope."""
    x, y = (np.asarray(v, dtype=float) for v in line.get_data())
    if (
        y.size <= 2 * buckets
        or x.shape != y.shape
        or line.get_marker() not in ("None", None, "", " ")
        or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)))
        or np.any(np.diff(x) <= 0.0)
    ):
        return
    keep = envelope_indices(y, buckets)
    line.set_data(x[keep], y[keep])


@contextmanager
def timer(timings: dict[str, float], name: str) -> Iterator[None]:
    """Add the wall time of the block to ``timings[name]``."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0


class Stages:
    """Maps the work of named stages (with estimated weights) onto one 0..1 progress."""

    def __init__(self, weights: dict[str, float], progress: Progress | None) -> None:
        self.weights = weights
        self.total = sum(weights.values())
        self.done = 0.0
        self.progress = progress or (lambda stage, fraction: None)

    @contextmanager
    def stage(self, name: str) -> Iterator[Callable[[float], None]]:
        """Run a stage; the yielded function reports its own fraction done."""
        w = self.weights[name]
        base = self.done

        def sub(fraction: float) -> None:
            f = min(1.0, max(0.0, float(fraction)))
            self.progress(name, (base + w * f) / self.total)

        sub(0.0)
        yield sub
        self.done = base + w
        self.progress(name, self.done / self.total)


# --------------------------------------------------------------------------- the report


class Report:
    """The state of one report run, shared by its stages."""

    def __init__(
        self,
        out_dir: Path,
        quick: bool,
        progress: Progress | None,
        on_figure: FigureCallback | None,
    ) -> None:
        self.out = out_dir
        self.quick = quick
        self.on_figure = on_figure
        self.q: dict[str, Quantity] = {}
        self.figures: list[Path] = []
        self.captions: dict[str, str] = {}
        self.settings: list[tuple[str, str]] = []
        self.timings: dict[str, float] = {}
        self.models = {c.REGULAR: preset(c.REGULAR), c.INHIBITIVE: preset(c.INHIBITIVE)}
        self.track = self.models[c.REGULAR].track
        self.d = self.track.sleeper.spacing
        self._matrices: dict[tuple[float, str], gm.GreenMatrix] = {}
        self._paths: dict[tuple[float, str], Path | None] = {}
        self.matrix_rows: list[list[str]] = []
        self.run_rows: list[list[str]] = []
        weights = dict(c.QUICK_STAGES)
        if not quick:
            weights.update(c.FULL_STAGES)
        self.stages = Stages(weights, progress)

    # -- numbers ----------------------------------------------------------------------------
    def add(
        self,
        entry: str,
        ours: float,
        /,
        *,
        paper: float | None = None,
        kind: str | None = None,
        **fields: Any,
    ) -> None:
        """Record ``ours`` under ``entry``, a key of :data:`.cases.QUANTITIES`.

        ``fields`` fill the ``{...}`` of its key, label, figure and note; ``paper``
        and ``kind`` replace the entry's when the case supplies them.
        """
        spec = c.QUANTITIES[entry]
        key = (spec.key or entry).format(**fields)
        if key in self.q:
            raise KeyError(f"duplicate quantity {key!r}")
        paper = spec.paper if paper is None else paper
        fields.setdefault("paper", paper)
        self.q[key] = Quantity(
            key,
            spec.label.format(**fields),
            spec.figure.format(**fields),
            spec.kind if kind is None else kind,
            float(ours),
            spec.unit,
            None if paper is None else float(paper),
            spec.display_unit or spec.unit,
            spec.scale,
            spec.note.format(**fields),
            spec.digits,
        )

    # -- figures ----------------------------------------------------------------------------
    def figure(
        self,
        name: str,
        nrows: int = 1,
        ncols: int = 1,
        size: tuple[float, float] = (6.4, 4.2),
        caption: str | None = None,
        **kw: Any,
    ) -> tuple[Any, Any]:
        """Open the figure ``name`` (its caption from :data:`.cases.CAPTIONS`)."""
        from matplotlib.figure import Figure  # lazy: ~0.3 s to import

        fig = Figure(figsize=size, layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
        fig._report_name = name  # type: ignore[attr-defined]
        self.captions[name] = c.CAPTIONS[name] if caption is None else caption
        return fig, axes

    def save(self, fig: Any) -> None:
        """Write the figure into the output directory and tell the caller."""
        name = fig._report_name
        path = self.out / name
        with timer(self.timings, "of which: plots"):
            for ax in fig.axes:
                ax.grid(True, which="major", alpha=0.3)
                ax.tick_params(labelsize=8)
                for line in ax.get_lines():
                    envelope(line)
            fig.savefig(path, dpi=c.DPI)
        self.figures.append(path)
        if self.on_figure is not None:
            self.on_figure(path)

    # -- Green matrices and runs ------------------------------------------------------------
    def matrix_settings(self, speed: float) -> gm.GreenMatrixSettings:
        """Return the settings of the report's Green matrix at ``speed``."""
        dt, memory = c.MATRIX_STEP[speed]
        return gm.GreenMatrixSettings(
            speed=speed, dt=dt, memory=memory, fmax_hz=c.FMAX_HZ, df_hz=c.DF_HZ, nodes=c.NODES
        )

    def prepare_matrix(
        self, speed: float, pad: str, progress: Callable[[float], None] | None = None
    ) -> None:
        """Make sure the matrix is in the cache (computing it if needed), without keeping it."""
        key = (speed, pad)
        if key in self._paths:
            return
        settings = self.matrix_settings(speed)
        cb = None if progress is None else (lambda stage, fr: progress(fr))
        t0 = time.perf_counter()
        with timer(self.timings, "of which: Green matrices"):
            green, path = gm.cached_green_matrix(self.models[pad].track, settings, progress=cb)
        self._paths[key] = path
        self._add_matrix_row(pad, settings, green, time.perf_counter() - t0)
        if path is None:  # no cache: keep it, it cannot be reloaded
            self._matrices[key] = green

    def matrix(self, speed: float, pad: str) -> gm.GreenMatrix:
        """Return the Green matrix of ``(speed, pad)``, held until :meth:`release`."""
        key = (speed, pad)
        if key not in self._matrices:
            self.prepare_matrix(speed, pad)
        if key not in self._matrices:
            with timer(self.timings, "of which: Green matrices"):
                green, _ = gm.cached_green_matrix(
                    self.models[pad].track, self.matrix_settings(speed)
                )
            self._matrices[key] = green
        return self._matrices[key]

    def release(self, *keys: tuple[float, str]) -> None:
        """Let the Green matrices go (reloaded from the cache if needed again)."""
        for key in keys or tuple(self._matrices):
            if self._paths.get(key) is not None:
                self._matrices.pop(key, None)

    def _add_matrix_row(
        self, pad: str, s: gm.GreenMatrixSettings, green: gm.GreenMatrix, seconds: float
    ) -> None:
        n_g, n_t = green.rail.shape
        self.matrix_rows.append(
            [
                pad,
                f"{s.speed:g}",
                f"{s.dt * 1e6:.6g}",
                f"{s.memory:g}",
                f"{n_g} x {n_t}",
                f"{s.fmax_hz:g}",
                f"{s.df_hz:g}",
                f"{s.nodes}",
                f"{seconds:.1f}",
            ]
        )

    def run(
        self,
        green: gm.GreenMatrix,
        pad: str,
        hertz: float,
        duration: float,
        excitation: ex.Excitation | None,
        label: str,
        *,
        initial: str = "preloaded",
        sleeper: bool = False,
    ) -> sim.SimulationResult:
        """Simulate one case on ``green`` and log its settings."""
        model = self.models[pad]
        contact = dataclasses.replace(model.contact, hertz_constant=hertz)
        with timer(self.timings, "of which: simulations"):
            res = sim.simulate(
                green, model.wheel, contact, duration, excitation, initial=initial, sleeper=sleeper
            )
        s = res.summary()
        w = s["window_s"]
        self.run_rows.append(
            [
                label,
                pad,
                f"{green.settings.speed:g}",
                "elastic" if hertz == c.HERTZ_ELASTIC else "rigid",
                initial,
                f"{duration:g}",
                f"{w[0]:.4g}-{w[1]:.4g} ({s['bays']} bays)",
                "smooth" if excitation is None else sim.describe(excitation),
            ]
        )
        return res
