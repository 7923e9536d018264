"""Real Green functions (impulse responses) of the track, eqs. (12)-(13).

``g(x, xi, t) = (2/pi) int_0^Omega Re alpha(x, xi, omega) cos(omega t) d omega``,
the response at ``x`` and time ``t`` to a unit downward impulse at ``xi`` and
time 0, m/(N s), band-limited to ``Omega = 2 pi fmax``. The integral is taken
exactly for a cubic-spline interpolant of ``Re alpha`` on a uniform frequency
grid (a Filon-type rule, as the paper does): sampling ``cos(omega t)`` at the
grid step would need a step far below 1/t to resolve t = 0.1 s, while the
spline only needs to follow the receptance.

Because the real Green function is causal, the sine transform of the
imaginary part, ``-(2/pi) int Im alpha sin(omega t) d omega``, gives the same
``g`` for t > 0; half their difference is the response before the impulse
(:func:`acausal_part`), a check of the whole chain.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import numpy.typing as npt

from .parameters import Track

ArrayLike = npt.ArrayLike
Real = npt.NDArray[np.float64]

DEFAULT_FMAX_HZ = 2872.0  # the paper's integration limit, section 3.2
DEFAULT_DF_HZ = 2.0


def frequency_grid(fmax_hz: float = DEFAULT_FMAX_HZ, df_hz: float = DEFAULT_DF_HZ) -> Real:
    """Uniform grid ``0, df, ..., fmax`` in Hz; ``fmax`` must be a multiple of ``df``."""
    if not (math.isfinite(fmax_hz) and math.isfinite(df_hz)) or fmax_hz <= 0 or df_hz <= 0:
        raise ValueError(f"fmax ({fmax_hz!r} Hz) and df ({df_hz!r} Hz) must be finite and > 0")
    n = fmax_hz / df_hz
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise ValueError(f"fmax {fmax_hz} Hz must be a whole multiple of df {df_hz} Hz")
    if round(n) < 4:
        raise ValueError(f"the frequency grid needs at least 4 steps, got fmax/df = {n:g}")
    return np.arange(round(n) + 1) * df_hz


def _moments(theta: Real) -> npt.NDArray[np.complex128]:
    """``phi_m(theta) = int_0^1 u^m exp(j theta u) du`` for m = 0..3, shape (4,) + theta.shape."""
    theta = np.asarray(theta, dtype=float)
    out = np.empty((4,) + theta.shape, dtype=complex)
    small = np.abs(theta) < 1.0
    # Series for small theta: the integration-by-parts recursion divides by theta.
    ts = 1j * theta[small]
    for m in range(4):
        term = np.ones_like(ts)
        acc = term / (m + 1)
        for n in range(1, 30):
            term = term * ts / n
            acc = acc + term / (m + n + 1)
        out[m][small] = acc
    tl = theta[~small]
    e = np.exp(1j * tl)
    prev = (e - 1.0) / (1j * tl)
    out[0][~small] = prev
    for m in range(1, 4):
        prev = (e - m * prev) / (1j * tl)
        out[m][~small] = prev
    return out


def filon_weights(
    frequency_hz: Real, t: ArrayLike
) -> tuple[npt.NDArray[np.complex128], npt.NDArray[np.complex128]]:
    """Weights of ``int_0^Omega s(omega) exp(j omega t) d omega`` for a cubic spline s.

    With knot values ``f`` and knot second derivatives ``M`` (per unit
    angular frequency squared) of the spline on the uniform grid, the integral
    is ``Wf @ f + Wm @ M`` exactly.

    Returns
    -------
    Wf, Wm : ndarray, shape (nt, nf), complex
    """
    omega = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    h = omega[1] - omega[0]
    phi = _moments(t * h)  # (4, nt)
    a0 = h * (phi[0] - phi[1])
    a1 = h * phi[1]
    b0 = h**3 / 6.0 * (-2.0 * phi[1] + 3.0 * phi[2] - phi[3])
    b1 = h**3 / 6.0 * (phi[3] - phi[1])
    e = np.exp(1j * t[:, None] * omega[None, :])  # exp(j t omega_i) at every knot
    wf = np.zeros((t.size, omega.size), dtype=complex)
    wm = np.zeros_like(wf)
    # Interval i contributes to knots i (a0, b0) and i + 1 (a1, b1).
    wf[:, :-1] += e[:, :-1] * a0[:, None]
    wf[:, 1:] += e[:, :-1] * a1[:, None]
    wm[:, :-1] += e[:, :-1] * b0[:, None]
    wm[:, 1:] += e[:, :-1] * b1[:, None]
    return wf, wm


def filon_matrix(frequency_hz: Real, dt: float, n_lags: int, first: int = 0) -> Real:
    """Return the cosine Filon rule of :func:`inverse_fourier_cosine` at ``t_m = m dt``.

    ``inverse_fourier_cosine(f, values, t)[m] == filon_matrix(f, dt, n_lags)[m] @ values``
    (to round-off): the knot weights ``Re Wf`` plus the curvature weights ``Re Wm``
    folded through the spline's linear map ``M = A^-1 (6/h^2) D f`` (zero slope at 0,
    not-a-knot at the top), one solve with ``A^T`` per lag. The transform of many
    receptances is then a single matrix product. When ``N = 1 / (df dt)`` is a whole
    number the phases ``omega_k t_m = 2 pi (k m mod N) / N`` are reduced exactly.

    ``first`` > 0 gives the rows of lags ``first .. n_lags - 1`` only (a block).

    Returns
    -------
    ndarray, shape (n_lags - first, nf)
        Weights in rad/s: ``values`` in m/N give m/(N s).
    """
    from ._aot_green import kernel

    omega = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    n = omega.size
    h = omega[1] - omega[0]
    lags = np.arange(first, n_lags)
    t = lags * dt
    phi = _moments(t * h)
    a0, a1 = h * (phi[0] - phi[1]), h * phi[1]
    b0 = h**3 / 6.0 * (-2.0 * phi[1] + 3.0 * phi[2] - phi[3])
    b1 = h**3 / 6.0 * (phi[3] - phi[1])
    coef = np.stack([a0.real, a0.imag, a1.real, a1.imag, b0.real, b0.imag, b1.real, b1.imag], 1)
    n_fft = 1.0 / ((frequency_hz[1] - frequency_hz[0]) * dt)
    whole = abs(n_fft - round(n_fft)) <= 1e-9 * n_fft and round(n_fft) <= 1 << 22
    n_fft = round(n_fft) if whole else 0
    angle = 2.0 * np.pi * np.arange(max(n_fft, 1)) / max(n_fft, 1)
    sub, upper, inv_diag, z = _spline_system(n)
    out = np.empty((t.size, n))
    kernel("filon_rows")(omega, t, lags, np.ascontiguousarray(coef), n_fft, np.cos(angle),
                         np.sin(angle), sub, upper, inv_diag, z, 6.0 / h**2, out)  # fmt: skip
    return out


@functools.lru_cache(maxsize=4)  # one per grid size; filon_matrix runs per block of lags
def _spline_system(n: int) -> tuple[Real, Real, Real, Real]:
    """Factors of ``A^T`` for the knot second derivatives ``A M = (6/h^2) D f``.

    Rows of A: ``2 M_0 + M_1`` (zero slope at 0), ``M_{i-1} + 4 M_i + M_{i+1}``,
    and not-a-knot at the top, ``M_{n-3} - 2 M_{n-2} + M_{n-1} = 0``. ``A^T`` is a
    tridiagonal T plus the corner ``(n-3, n-1)``; returns T's Thomas factors
    (sub-diagonal, reduced super-diagonal, inverse pivots) and ``z = T^-1 e_{n-3}``.
    """
    sub = np.ones(n)  # T[i, i-1] = A[i-1, i]
    sub[0] = 0.0
    diag = np.full(n, 4.0)
    diag[0], diag[-1] = 2.0, 1.0
    sup = np.ones(n)  # T[i, i+1] = A[i+1, i]
    sup[n - 2], sup[n - 1] = -2.0, 0.0
    upper = np.empty(n)
    inv_diag = np.empty(n)
    pivot = diag[0]
    for i in range(n):
        if i:
            pivot = diag[i] - sub[i] * upper[i - 1]
        inv_diag[i] = 1.0 / pivot
        upper[i] = sup[i] * inv_diag[i]
    z = np.zeros(n)
    z[n - 3] = 1.0
    z[0] *= inv_diag[0]
    for i in range(1, n):
        z[i] = (z[i] - sub[i] * z[i - 1]) * inv_diag[i]
    for i in range(n - 2, -1, -1):
        z[i] -= upper[i] * z[i + 1]
    for a in (sub, upper, inv_diag, z):
        a.flags.writeable = False  # shared by every call (cached)
    return sub, upper, inv_diag, z


def _second_derivatives(omega: Real, values: Real, even: bool) -> Real:
    """Knot second derivatives of the interpolating cubic spline along axis 0.

    ``even``: the function is even in omega (Re alpha), so its slope is zero at
    0; else odd (Im alpha), so its curvature is zero at 0. Not-a-knot at the top.
    """
    import scipy.interpolate  # here: importing it costs more than a short simulation

    zero = np.zeros(values.shape[1:])
    start = (1, zero) if even else (2, zero)
    spline = scipy.interpolate.CubicSpline(omega, values, axis=0, bc_type=(start, "not-a-knot"))
    c = spline.c  # (4, nint, ...): c0 s^3 + c1 s^2 + c2 s + c3
    h = omega[1] - omega[0]
    m = np.empty_like(values)
    m[:-1] = 2.0 * c[1]
    m[-1] = 6.0 * c[0, -1] * h + 2.0 * c[1, -1]
    return m


def inverse_fourier_cosine(
    frequency_hz: Real,
    values: ArrayLike,
    t: ArrayLike,
    weights: tuple[npt.NDArray[np.complex128], npt.NDArray[np.complex128]] | None = None,
) -> Real:
    """``(2/pi) int_0^Omega s(omega) cos(omega t) d omega`` for the spline s through ``values``.

    Parameters
    ----------
    frequency_hz : ndarray, shape (nf,)
        Uniform grid starting at 0 Hz (see :func:`frequency_grid`).
    values : array_like, shape (nf, ...)
        Samples of an even function of omega (``Re alpha``), m/N.
    t : array_like, shape (nt,)
        Times, s.
    weights : tuple, optional
        :func:`filon_weights` for this grid and ``t``, to reuse.

    Returns
    -------
    ndarray, shape (nt, ...), m/(N s)
    """
    omega = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    values = np.asarray(values, dtype=float)
    wf, wm = filon_weights(frequency_hz, t) if weights is None else weights
    m = _second_derivatives(omega, values, even=True)
    flat = (values.reshape(values.shape[0], -1), m.reshape(m.shape[0], -1))
    out = (2.0 / np.pi) * (wf.real @ flat[0] + wm.real @ flat[1])
    return out.reshape((out.shape[0],) + values.shape[1:])


def inverse_fourier_sine(frequency_hz: Real, values: ArrayLike, t: ArrayLike) -> Real:
    """``-(2/pi) int_0^Omega s(omega) sin(omega t) d omega`` for the spline s through ``values``.

    ``values`` are samples of an odd function of omega (``Im alpha``).
    """
    omega = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    values = np.asarray(values, dtype=float)
    wf, wm = filon_weights(frequency_hz, t)
    m = _second_derivatives(omega, values, even=False)
    flat = (values.reshape(values.shape[0], -1), m.reshape(m.shape[0], -1))
    out = -(2.0 / np.pi) * (wf.imag @ flat[0] + wm.imag @ flat[1])
    return out.reshape((out.shape[0],) + values.shape[1:])


def _receptance_samples(
    track: Track, frequency_hz: Real, x: ArrayLike, xi: ArrayLike, sleeper: bool
) -> npt.NDArray[np.complex128]:
    from .track import PeriodicTrack  # here: scipy.linalg is slow to import

    solver = PeriodicTrack(track, frequency_hz)
    if sleeper:
        d = track.sleeper.spacing
        k = np.asarray(x, dtype=float) / d
        if np.any(np.abs(k - np.round(k)) > 1e-9):
            raise ValueError(f"a sleeper response needs x at a sleeper (a multiple of {d} m)")
        return solver.sleeper_response(np.round(k).astype(int), xi)[..., 1]
    return solver.rail_response(x, xi)[..., 1]


def real_green_function(
    track: Track,
    x: ArrayLike,
    xi: ArrayLike,
    t: ArrayLike,
    *,
    sleeper: bool = False,
    fmax_hz: float = DEFAULT_FMAX_HZ,
    df_hz: float = DEFAULT_DF_HZ,
) -> Real:
    """Real Green function of the rail (or a sleeper), eq. (12) (or (13)), m/(N s).

    Parameters
    ----------
    track : Track
        Track parameters.
    x, xi : array_like
        Response and impulse positions, m (broadcast together). With
        ``sleeper=True``, ``x`` is the position of the sleeper (a multiple of d).
    t : array_like, shape (nt,)
        Times after the impulse, s.
    sleeper : bool
        The sleeper's vertical response instead of the rail's.
    fmax_hz, df_hz : float
        Band limit and frequency step of the integral. The rail's drive-point
        response of a Timoshenko beam jumps at t = 0+, so its peak grows with
        the band limit; always state it.

    Returns
    -------
    ndarray, shape (nt,) + broadcast(x, xi).shape
    """
    f = frequency_grid(fmax_hz, df_hz)
    alpha = _receptance_samples(track, f, x, xi, sleeper)
    return inverse_fourier_cosine(f, alpha.real, t)


def acausal_part(
    track: Track,
    x: ArrayLike,
    xi: ArrayLike,
    t: ArrayLike,
    *,
    sleeper: bool = False,
    fmax_hz: float = DEFAULT_FMAX_HZ,
    df_hz: float = DEFAULT_DF_HZ,
) -> Real:
    """Return the response at ``-t`` (before the impulse) implied by the receptance.

    Half the difference of the cosine transform of Re alpha and the sine
    transform of Im alpha; zero for an exactly causal, fully resolved g.
    """
    f = frequency_grid(fmax_hz, df_hz)
    alpha = _receptance_samples(track, f, x, xi, sleeper)
    return 0.5 * (inverse_fourier_cosine(f, alpha.real, t) - inverse_fourier_sine(f, alpha.imag, t))
