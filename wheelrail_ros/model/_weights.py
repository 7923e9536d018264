"""Weight rows of the steppers in their representations (numpy only; see :mod:`._history`).

:class:`WeightRows` holds a matrix (or a stack of matrices) of convolution weights
as ``"exact"`` (float64), ``"mixed"`` (float32 tail) or ``"shaped16"`` (16-bit with
error feedback); :mod:`._history` sums them. Kept apart from the compiled sums so
that building rows imports no numba when the compiled-ahead kernels
(:mod:`._aot`) are there.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

Real = npt.NDArray[np.float64]

REPRESENTATIONS = ("shaped16", "exact", "mixed", "decimated")
SHAPED16_MAX_DT = 40e-6
"""The largest step (s) at which the steppers default to ``"shaped16"`` (default_weights)."""
# The float64 head of "shaped16": the lags of the row's peak, where the force's second
# differences at an impact meet the largest weights.
SHAPED16_HEAD_S = 3.2e-3
# Largest |integer| the rounding aims at: error feedback adds at most 1.5 units
# to a weight, so 32000 leaves room below the int16 limit 32767.
SHAPED16_RANGE = 32000.0


def default_weights(
    dt: float, fmax_hz: float | None = None, n_lags: int | None = None,
    otherwise: str | None = None,
) -> str:  # fmt: skip
    """Return the default representation of the steppers' weights for the step ``dt`` (s).

    Given the band ``fmax_hz`` and the row length ``n_lags`` (a stepper that sums
    ``"decimated"`` rows: the one-wheel :class:`~.stepper.Stepper`), ``"decimated"``
    wherever it applies (:mod:`._decimation`: dt <= 1 / (6.8 fmax), 51 us at the
    default band). Otherwise ``otherwise`` if given (the speed rows take
    ``"mixed"``), else ``"shaped16"`` up to :data:`SHAPED16_MAX_DT`, else
    ``"exact"``. The rounding error of ``"shaped16"``
    grows about as dt squared: the contact force against the exact weights over a
    1.5 mm x 120 mm wheel flat that lifts the wheel off (UIC60, 24 m/s, memory 0.1 s)
    is 2.1e-7 at 25 us, 7.8e-7 at 40 us, 9.7e-7 at 50 us and 4.9e-6 at 100 us
    (3.5e-8 to 7.0e-7 over a 12 um / 60 mm corrugation). At a coarser step the rows
    are short and exact weights cost little.
    """
    if fmax_hz is not None and n_lags is not None:
        from . import _decimation as dec

        d = dec.decimation_factor(dt, fmax_hz)
        if dec.layout(n_lags, shaped16_head(dt, n_lags), d) is not None:
            return "decimated"
    if otherwise is not None:
        return otherwise
    return "shaped16" if dt <= SHAPED16_MAX_DT * (1.0 + 1e-9) else "exact"


@dataclasses.dataclass(frozen=True)
class WeightRows:
    """A stack of convolution-weight rows (rows x ``n_lags``) in one representation.

    Lag ``m`` of row ``r``, with ``s = split[r]`` and ``e = n_lags - last.shape[1]``:

    - ``m < s``: ``head[r, m]`` (float64; ``head`` is at least ``max(split)`` wide);
    - ``s <= m < e``: ``scale[r] * body[r, m]`` (int16 times a power of two, exact)
      when ``body`` has columns, else ``tail[r, m]`` (float32); both are indexed by
      the lag itself (``n_lags`` columns, those below ``s`` unused);
    - ``m >= e``: ``last[r, m - e]`` (float64).

    ``"exact"``: ``split = n_lags``, no body, tail or last columns. ``"decimated"``
    (:mod:`._decimation`): ``tail`` holds the coefficients on the grid of
    ``decimation`` steps from ``first``, ``kernel`` interpolates them, ``head`` and
    ``last`` hold the exact weights less the interpolated ones; ``lags`` is
    ``n_lags``.
    """

    representation: str
    head: Real
    body: npt.NDArray[np.int16]
    scale: Real
    tail: npt.NDArray[np.float32]
    last: Real
    split: npt.NDArray[np.int64]
    kernel: Real = dataclasses.field(default_factory=lambda: np.zeros(0))
    decimation: int = 1
    first: int = 0
    lags: int = 0

    @property
    def n_rows(self) -> int:
        """Rows (positions, or positions x matrices in a stack)."""
        return self.head.shape[0]

    @property
    def n_lags(self) -> int:
        """Lags per row."""
        if self.decimation > 1:
            return self.lags
        if self.last.shape[1]:
            return self.body.shape[1]
        return max(self.head.shape[1], self.body.shape[1], self.tail.shape[1])

    @property
    def arrays(self) -> tuple:
        """``(head, body, scale, tail, last, split)``: the arguments of :func:`history_range`."""
        return self.head, self.body, self.scale, self.tail, self.last, self.split

    def row(self, r: int) -> Real:
        """Row ``r``'s represented weights as float64 (every lag, exactly)."""
        if self.decimation > 1:
            return self._decimated(slice(r, r + 1))[0]
        n, s = self.n_lags, int(self.split[r])
        e = n - self.last.shape[1]
        w = np.empty(n)
        w[:s] = self.head[r, :s]
        if self.body.shape[1]:
            w[s:e] = self.body[r, s:e] * self.scale[r]  # exact: scale is a power of two
        elif self.tail.shape[1]:
            w[s:e] = self.tail[r, s:e]
        w[e:] = self.last[r]
        return w

    def weights(self) -> Real:
        """Every row's represented weights as float64 (rows x lags), exactly."""
        if self.decimation > 1:
            return self._decimated(slice(None))
        splits = np.unique(self.split)
        if splits.size != 1:
            return np.stack([self.row(r) for r in range(self.n_rows)])
        n, s = self.n_lags, int(splits[0])
        e = n - self.last.shape[1]
        w = np.empty((self.n_rows, n))
        w[:, :s] = self.head[:, :s]
        if self.body.shape[1]:
            w[:, s:e] = self.body[:, s:e] * self.scale[:, None]  # exact: powers of two
        elif self.tail.shape[1]:
            w[:, s:e] = self.tail[:, s:e]
        w[:, e:] = self.last
        return w

    def row_sums(self) -> Real:
        """Sum of each row's represented weights."""
        if self.decimation > 1:
            # sum_m w~[m] = sum(h) sum_k c_k: every coefficient's kernel lies inside the row.
            total = self.kernel.sum() * self.tail.sum(axis=1, dtype=np.float64)
            return total + self.head.sum(axis=1) + self.last.sum(axis=1)
        splits = np.unique(self.split)
        if splits.size != 1:
            return np.array([self.row(r).sum() for r in range(self.n_rows)])
        n, s = self.n_lags, int(splits[0])
        e = n - self.last.shape[1]
        total = self.head[:, :s].sum(axis=1) + self.last.sum(axis=1)
        if self.body.shape[1]:
            total += self.scale * self.body[:, s:e].sum(axis=1, dtype=np.int64)
        elif self.tail.shape[1]:
            total += self.tail[:, s:e].sum(axis=1, dtype=np.float64)
        return total

    @property
    def nbytes(self) -> int:
        """Bytes held."""
        return sum(a.nbytes for a in self.arrays) + self.kernel.nbytes

    def row_bytes(self, r: int = 0) -> int:
        """Bytes a full-range history sum of row ``r`` reads."""
        if self.decimation > 1:
            return self.head[r].nbytes + self.tail[r].nbytes + self.last[r].nbytes
        n, s = self.n_lags, int(self.split[r])
        e = n - self.last.shape[1]
        item = 2 if self.body.shape[1] else 4
        return 8 * s + item * (e - s) + 8 * (n - e)


    def _decimated(self, rows: slice) -> Real:
        from ._decimation import represented

        return represented(self.head[rows], self.tail[rows], self.last[rows], self.kernel,
                           self.decimation, self.first, self.lags)  # fmt: skip


def _no_columns(n_rows: int) -> dict:
    return {
        "body": np.zeros((n_rows, 0), np.int16),
        "scale": np.ones(n_rows),
        "tail": np.zeros((n_rows, 0), np.float32),
        "last": np.zeros((n_rows, 0)),
    }


def _checked(weights: Real) -> Real:
    w = np.ascontiguousarray(weights, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] < 1:
        raise ValueError(f"weight rows must be a 2-D array with lags, got shape {w.shape}")
    return w


def exact_rows(weights: Real) -> WeightRows:
    """Every weight a float64."""
    w = _checked(weights)
    split = np.full(w.shape[0], w.shape[1], dtype=np.int64)
    return WeightRows(representation="exact", head=w, split=split, **_no_columns(w.shape[0]))


def mixed_rows(weights: Real, split: int) -> WeightRows:
    """Lags below ``split`` (at least 1) in float64, the rest rounded to float32."""
    w = _checked(weights)
    n_rows, n_lags = w.shape
    split = min(n_lags, max(1, int(split)))
    cols = _no_columns(n_rows)
    if split < n_lags:
        cols["tail"] = w.astype(np.float32)
    return WeightRows(
        representation="mixed", head=np.ascontiguousarray(w[:, :split]),
        split=np.full(n_rows, split, dtype=np.int64), **cols,
    )  # fmt: skip


def shape_rows(
    weights: Real, head: int, scale: Real, body: npt.NDArray[np.int16], last: Real
) -> None:
    n_rows, n_lags = weights.shape
    e1 = np.zeros(n_rows)  # rounding error of the previous lag, per row
    e2 = np.zeros(n_rows)  # and of the one before
    inverse = 1.0 / scale  # exact: powers of two
    for m in range(head, n_lags - 2):
        for r in range(n_rows):
            v = weights[r, m] + 2.0 * e1[r] - e2[r]
            q = np.rint(v * inverse[r])
            body[r, m] = np.int16(q)
            e2[r] = e1[r]
            e1[r] = v - q * scale[r]
    # The last two lags continue the feedback in float64: every rounding error
    # then multiplies a full second difference of the force history.
    for r in range(n_rows):
        last[r, 0] = weights[r, n_lags - 2] + 2.0 * e1[r] - e2[r]
        last[r, 1] = weights[r, n_lags - 1] - e1[r]


def weight_row(g: Real, dt: float, w: Real) -> None:
    """One row of :func:`~.stepper.convolution_weights` into ``w``, the same operations.

    Compiled (numba or ahead of time), it fills a row without temporaries; bit for
    bit the numpy form (``test/test_stepper.py``).
    """
    n = g.size
    w[0] = dt * ((2.0 * g[0] + g[1]) / 6.0)
    for m in range(1, n - 1):
        w[m] = dt * ((g[m - 1] + 4.0 * g[m] + g[m + 1]) / 6.0)
    w[n - 1] = dt * ((2.0 * g[n - 1] + g[n - 2]) / 6.0)


def make_weights(weight_row_compiled):  # noqa: ANN001, ANN201
    """:func:`~.stepper.convolution_weights` as a loop of compiled :func:`weight_row` calls."""

    def weights(green, dt, w):  # noqa: ANN001, ANN202
        for r in range(green.shape[0]):
            weight_row_compiled(green[r], dt, w[r])

    return weights


def exact_from_green(green: Real, dt: float) -> WeightRows:
    """``exact_rows(convolution_weights(green, dt))`` in one compiled pass (no temporaries)."""
    g = np.asarray(green)
    if g.ndim != 2 or g.shape[1] < 2 or g.dtype != np.float64 or not g.flags.c_contiguous:
        from .stepper import convolution_weights

        return exact_rows(convolution_weights(g, dt))
    w = np.empty(g.shape)
    _compiled("conv_weights" if g.flags.writeable else "conv_weights_ro")(g, float(dt), w)
    return exact_rows(w)


def make_shape_green(shape_rows_compiled, weight_row_compiled):  # noqa: ANN001, ANN201
    """:func:`shape_rows` fused with :func:`~.stepper.convolution_weights`, for a compiler.

    ``shape_green(green, dt, head, scale, first, body, last)`` fills a ``"shaped16"``
    representation straight from the Green matrix rows, a block of rows at a time
    (no full-size temporaries); bit for bit what ``shaped16_rows(convolution_weights
    (green, dt), head)`` gives. ``shape_rows_compiled`` and ``weight_row_compiled``
    are the compiled :func:`shape_rows` and :func:`weight_row` it calls.
    """

    def shape_green(green, dt, head, scale, first, body, last):  # noqa: ANN001, ANN202
        n_rows, n_lags = green.shape
        block = 16
        w = np.empty((block, n_lags))
        for r0 in range(0, n_rows, block):
            nb = min(block, n_rows - r0)
            for i in range(nb):
                weight_row_compiled(green[r0 + i], dt, w[i])
                peak = 0.0
                for m in range(head, n_lags - 2):
                    peak = max(peak, abs(w[i, m]))
                x = (peak if peak > 0.0 else 1.0) / 32000.0
                mantissa, exponent = math.frexp(x)
                scale[r0 + i] = math.ldexp(1.0, exponent - 1 if mantissa == 0.5 else exponent)
                for m in range(head):
                    first[r0 + i, m] = w[i, m]
            shape_rows_compiled(
                w[:nb], head, scale[r0 : r0 + nb], body[r0 : r0 + nb], last[r0 : r0 + nb]
            )

    return shape_green


def shaped16_from_green(green: Real, dt: float) -> WeightRows:
    """``weight_rows(convolution_weights(green, dt), "shaped16", dt)``, without temporaries."""
    g = np.asarray(green)
    n_rows, n_lags = g.shape
    head = shaped16_head(dt, n_lags)
    if n_lags < head + 3 or not (g.dtype == np.float64 and g.flags.c_contiguous):
        from .stepper import convolution_weights

        return weight_rows(convolution_weights(g, dt), "shaped16", dt)
    if not np.all(np.isfinite(g)):
        raise ValueError("shaped16: the weights are not all finite")
    scale = np.empty(n_rows)
    first = np.empty((n_rows, head))
    body = np.zeros((n_rows, n_lags), dtype=np.int16)
    last = np.empty((n_rows, 2))
    name = "shape_green" if g.flags.writeable else "shape_green_ro"
    _compiled(name)(g, float(dt), head, scale, first, body, last)
    return WeightRows(
        representation="shaped16", head=first, body=body, scale=scale,
        tail=np.zeros((n_rows, 0), np.float32), last=last,
        split=np.full(n_rows, head, dtype=np.int64),
    )  # fmt: skip


def shaped16_head(dt: float, n_lags: int) -> int:
    """Lags kept in float64 at the start of a ``"shaped16"`` row: those below 3.2 ms."""
    return max(1, round(SHAPED16_HEAD_S / dt))


def shaped16_rows(weights: Real, head: int) -> WeightRows:
    """Represent exact weight rows as ``"shaped16"``.

    Lags ``0 .. head - 1`` and the last two stay float64. For the lags between,
    per row, ``scale`` is the smallest power of two with ``max |w| / scale <=
    32000``; lag by lag, ascending, the weight plus the error feedback ``2 e_{m-1}
    - e_{m-2}`` (``e = 0`` before the first) is rounded to the nearest integer
    multiple of ``scale`` (``numpy.rint``: ties to even), and ``e_m`` is what the
    rounding left (``v - q scale``). The last two lags hold ``w + 2 e_k - e_{k-1}``
    and ``w - e_k`` (``k`` the last rounded lag), so that
    ``sum_m (w_hat - w)[m] P_{n-m} = -sum_m e_m (P_{n-m-1} - 2 P_{n-m} + P_{n-m+1})``.
    Rows of fewer than ``head + 3`` lags stay exact.
    """
    w = _checked(weights)
    if not np.all(np.isfinite(w)):
        raise ValueError("shaped16: the weights are not all finite")
    n_rows, n_lags = w.shape
    head = max(1, int(head))
    if n_lags < head + 3:
        return dataclasses.replace(exact_rows(w), representation="shaped16")
    peak = np.abs(w[:, head:-2]).max(axis=1)
    # The smallest power of two 2^e with peak / 2^e <= 32000, exactly (no logarithm).
    mantissa, exponent = np.frexp(np.where(peak > 0.0, peak, 1.0) / SHAPED16_RANGE)
    scale = np.ldexp(1.0, np.where(mantissa == 0.5, exponent - 1, exponent))
    body = np.zeros((n_rows, n_lags), dtype=np.int16)
    last = np.empty((n_rows, 2))
    _compiled("shape_rows")(w, head, scale, body, last)
    return WeightRows(
        representation="shaped16", head=np.ascontiguousarray(w[:, :head]), body=body,
        scale=scale, tail=np.zeros((n_rows, 0), np.float32), last=last,
        split=np.full(n_rows, head, dtype=np.int64),
    )  # fmt: skip


def decimated_rows(
    weights: Real, dt: float, fmax_hz: float, *, from_green: bool = False
) -> WeightRows | None:
    """Represent weight rows (or, ``from_green``, Green rows) as ``"decimated"``.

    See :mod:`._decimation`; None when the scheme does not apply (``D < 2``: the step
    does not oversample the band ``fmax_hz`` enough, or the rows are too short).
    """
    from . import _decimation as dec

    g = np.asarray(weights)
    if g.ndim != 2 or g.shape[1] < 1:
        raise ValueError(f"weight rows must be a 2-D array with lags, got shape {g.shape}")
    n_rows, n_lags = g.shape
    d = dec.decimation_factor(dt, fmax_hz)
    head = shaped16_head(dt, n_lags)
    fit = dec.layout(n_lags, head, d)
    if fit is None:
        return None
    if not np.all(np.isfinite(g)):
        raise ValueError("decimated: the weights are not all finite")
    if g.dtype != np.float64 or not g.flags.c_contiguous:
        g = np.ascontiguousarray(g, dtype=np.float64)
    first, n_coef = fit
    h = dec.interpolation_kernel(d)
    out_head = np.empty((n_rows, head))
    coef = np.empty((n_rows, n_coef), dtype=np.float32)
    last = np.empty((n_rows, h.size))
    name = "decimate_green" if g.flags.writeable else "decimate_green_ro"
    _compiled(name)(g, float(dt), bool(from_green), h, d, first, dec.RIDGE, out_head, coef, last)
    return WeightRows(
        representation="decimated", head=out_head, body=np.zeros((n_rows, 0), np.int16),
        scale=np.ones(n_rows), tail=coef, last=last,
        split=np.full(n_rows, head, dtype=np.int64), kernel=h, decimation=d, first=first,
        lags=n_lags,
    )  # fmt: skip


def rows_from_green(
    green: Real, weights: str, dt: float, split: int = 1, fmax_hz: float | None = None
) -> WeightRows:
    """Return the weight rows of a Green matrix in ``weights``, compiled straight from it.

    ``split``: the float64 head of ``"mixed"``; ``fmax_hz``: the band, for ``"decimated"``
    (refused by name where the step does not oversample it enough).
    """
    if weights == "decimated":
        rows = decimated_rows(green, dt, fmax_hz or 0.0, from_green=True)
        if rows is None:
            raise ValueError(
                f'weights="decimated" needs a step that oversamples the band and a memory of a '
                f"few ms: dt <= 1 / (6.8 fmax) = {1e6 / (6.8 * (fmax_hz or 0.0) or 1.0):.3g} us "
                f"for fmax {fmax_hz!r} Hz; got dt = {dt * 1e6:.3g} us, {np.shape(green)[1]} lags"
            )
        return rows
    if weights == "shaped16":
        return shaped16_from_green(green, dt)
    if weights == "exact":
        return exact_from_green(green, dt)
    from .stepper import convolution_weights

    return weight_rows(convolution_weights(np.asarray(green), dt), weights, dt, split)


def weight_rows(weights: Real, representation: str, dt: float, split: int = 1) -> WeightRows:
    """Weight rows in ``representation``; ``split``: the float64 head of ``"mixed"``."""
    if representation == "exact":
        return exact_rows(weights)
    if representation == "mixed":
        return mixed_rows(weights, split)
    if representation == "shaped16":
        return shaped16_rows(weights, shaped16_head(dt, np.shape(weights)[1]))
    if representation == "decimated":
        raise ValueError('"decimated" rows need the band: decimated_rows(weights, dt, fmax_hz)')
    raise ValueError(
        f"weights must be one of {', '.join(REPRESENTATIONS)}, got {representation!r}"
    )


def stack_rows(parts: list[WeightRows] | tuple[WeightRows, ...]) -> WeightRows:
    """One stack of the rows of ``parts`` (same lags and representation), in order."""
    kinds = {p.representation for p in parts}
    lags = {p.n_lags for p in parts}
    if len(kinds) != 1 or len(lags) != 1:
        raise ValueError(f"stack_rows needs one representation and lag count, got {kinds}, {lags}")
    width = max(p.head.shape[1] for p in parts)
    head = np.zeros((sum(p.n_rows for p in parts), width))
    at = 0
    for p in parts:
        head[at : at + p.n_rows, : p.head.shape[1]] = p.head
        at += p.n_rows

    def cat(name: str) -> np.ndarray:
        arrays = [getattr(p, name) for p in parts]
        cols = max(a.shape[1] for a in arrays) if arrays[0].ndim == 2 else None
        if cols is not None and any(a.shape[1] != cols for a in arrays):
            arrays = [a if a.shape[1] == cols else np.zeros((a.shape[0], cols), a.dtype)
                      for a in arrays]  # fmt: skip
        return np.ascontiguousarray(np.concatenate(arrays))

    kind = kinds.pop()
    extra = {}
    if kind == "decimated":
        p0 = parts[0]
        if any(p.decimation != p0.decimation or p.first != p0.first or p.tail.shape[1]
               != p0.tail.shape[1] or not np.array_equal(p.kernel, p0.kernel) for p in parts):
            raise ValueError("stack_rows: the decimated parts have different grids")  # fmt: skip
        extra = {"kernel": p0.kernel, "decimation": p0.decimation, "first": p0.first,
                 "lags": p0.lags}  # fmt: skip
    return WeightRows(
        representation=kind, head=head, body=cat("body"), scale=cat("scale"),
        tail=cat("tail"), last=cat("last"), split=cat("split"), **extra,
    )  # fmt: skip


def _compiled(name: str):  # noqa: ANN202
    """Return the compiled ``name``: ahead of time if built (:mod:`._aot`), else numba's JIT."""
    from . import _aot

    module = _aot.load()
    if module is not None:
        return getattr(module, name)
    from . import _history

    return getattr(_history, "_" + name.removesuffix("_ro"))
